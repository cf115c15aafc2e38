//! docker-compose.yml's commands, run outside containers (no Docker engine here): the urban mission flies.

mod common;

use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;

/// (service, command) pairs from the compose file: plain `command:` lines and folded `>` blocks.
fn commands(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut service = String::new();
    let lines: Vec<&str> = text.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        if l.starts_with("  ") && !l.starts_with("   ") && l.trim_end().ends_with(':') {
            service = l.trim().trim_end_matches(':').to_string();
        }
        if let Some(rest) = l.trim_start().strip_prefix("command:") {
            let rest = rest.trim();
            if rest == ">" {
                let indent = l.len() - l.trim_start().len();
                let mut parts = Vec::new();
                i += 1;
                while i < lines.len()
                    && lines[i].len() - lines[i].trim_start().len() > indent
                    && !lines[i].trim().is_empty()
                {
                    parts.push(lines[i].trim());
                    i += 1;
                }
                out.push((service.clone(), parts.join(" ")));
                continue;
            }
            out.push((service.clone(), rest.to_string()));
        }
        i += 1;
    }
    out
}

#[test]
fn the_compose_commands_fly_the_urban_mission() {
    let text = std::fs::read_to_string(root().join("docker-compose.yml")).unwrap();
    let cmds = commands(&text);
    assert_eq!(cmds.len(), 6, "world-sim and five agents: {cmds:?}");
    let dir = scratch("compose");
    let port = free_port();
    let local = |c: &str| {
        c.replace("/configs/", "configs/")
            .replace("/runs/compose", dir.join("compose").to_str().unwrap())
            .replace("tcp/0.0.0.0:7447", &format!("tcp/127.0.0.1:{port}"))
            .replace("tcp/world-sim:7447", &format!("tcp/127.0.0.1:{port}"))
    };
    let bin = |name: &str| match name {
        "world-sim" => env!("CARGO_BIN_EXE_world-sim"),
        "agent" => env!("CARGO_BIN_EXE_agent"),
        other => panic!("unexpected program {other}"),
    };
    let mut children = Vec::new();
    for (service, cmd) in &cmds {
        let cmd = local(cmd);
        let mut words = cmd.split_whitespace();
        let program = words.next().unwrap();
        let args: Vec<&str> = words.collect();
        let log = std::fs::File::create(dir.join(format!("{service}.log"))).unwrap();
        children.push(Guard::spawn(
            Command::new(bin(program))
                .args(&args)
                .current_dir(root())
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(log),
        ));
    }
    for (c, (service, _)) in children.iter_mut().zip(&cmds) {
        let status = c.wait(Duration::from_secs(240));
        assert!(
            status.success(),
            "{service}: {}",
            std::fs::read_to_string(dir.join(format!("{service}.log"))).unwrap()
        );
    }
    let m = metrics(&dir.join("compose"));
    assert_eq!(m["collisions"]["uav_uav"], 0);
    assert_eq!(m["agents"].as_array().unwrap().len(), 5);
}
