//! docker-compose.yml's commands, run outside containers (no Docker engine here): the urban mission flies.

mod common;

use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;

/// One service of the compose file: its name, its profile (its own `profiles:` or its anchor's,
/// through `<<: *anchor`) and its command.
#[derive(Debug)]
struct Service {
    name: String,
    profile: String,
    command: String,
}

/// The services of the compose file: plain `command:` lines and folded `>` blocks.
fn services(text: &str) -> Vec<Service> {
    let mut out = Vec::new();
    let mut anchors: std::collections::BTreeMap<String, String> = std::collections::BTreeMap::new();
    let (mut anchor, mut service, mut profile) = (None::<String>, String::new(), String::new());
    let lines: Vec<&str> = text.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        if !l.starts_with(' ') && l.contains(": &") {
            anchor = l.split('&').nth(1).map(str::to_string);
        } else if !l.starts_with(' ') && !l.trim().is_empty() && !l.starts_with('#') {
            anchor = None;
        }
        if l.starts_with("  ") && !l.starts_with("   ") && l.trim_end().ends_with(':') {
            service = l.trim().trim_end_matches(':').to_string();
            profile = String::new();
        }
        let t = l.trim_start();
        if let Some(p) = t.strip_prefix("profiles:") {
            let p = p.trim().trim_matches(['[', ']']).to_string();
            match &anchor {
                Some(a) => {
                    anchors.insert(a.clone(), p);
                }
                None => profile = p,
            }
        }
        if let Some(a) = t.strip_prefix("<<: *") {
            profile = anchors.get(a.trim()).cloned().unwrap_or_default();
        }
        if let Some(rest) = t.strip_prefix("command:") {
            let rest = rest.trim();
            let command = if rest == ">" {
                let indent = l.len() - l.trim_start().len();
                let mut parts = Vec::new();
                while i + 1 < lines.len()
                    && lines[i + 1].len() - lines[i + 1].trim_start().len() > indent
                    && !lines[i + 1].trim().is_empty()
                {
                    i += 1;
                    parts.push(lines[i].trim());
                }
                parts.join(" ")
            } else {
                rest.to_string()
            };
            out.push(Service { name: service.clone(), profile: profile.clone(), command });
        }
        i += 1;
    }
    out
}

fn bin(name: &str) -> &'static str {
    match name {
        "world-sim" => env!("CARGO_BIN_EXE_world-sim"),
        "agent" => env!("CARGO_BIN_EXE_agent"),
        "launcher" => env!("CARGO_BIN_EXE_launcher"),
        other => panic!("unexpected program {other}"),
    }
}

/// Starts each command (with `local` applied) as its program, logging to `dir/<service>.log`.
fn start(dir: &std::path::Path, cmds: &[&Service], local: impl Fn(&str) -> String) -> Vec<Guard> {
    let mut children = Vec::new();
    for s in cmds {
        let cmd = local(&s.command);
        let mut words = cmd.split_whitespace();
        let program = words.next().unwrap();
        let args: Vec<&str> = words.collect();
        let log = std::fs::File::create(dir.join(format!("{}.log", s.name))).unwrap();
        children.push(Guard::spawn(
            Command::new(bin(program))
                .args(&args)
                .current_dir(root())
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(log),
        ));
    }
    children
}

/// A MAVLink profile's command on this machine: world-sim's first vehicle port at `base`, and the
/// three agents (services `<agents>-1` to `-3`) on 127.0.0.1, each listening on its vehicle's port.
fn on_loopback(command: String, agents: &str, base: u16) -> String {
    let mut c = command.replace("--mavlink 14540", &format!("--mavlink {base}"));
    for i in 0..3u16 {
        c = c
            .replace(&format!("{agents}-{}", i + 1), "127.0.0.1")
            .replace(&format!("0.0.0.0:{}", 14540 + i), &format!("127.0.0.1:{}", base + i));
    }
    c
}

#[test]
fn the_compose_commands_fly_the_urban_mission() {
    let text = std::fs::read_to_string(root().join("docker-compose.yml")).unwrap();
    let all = services(&text);
    // The default profile (.env): world-sim and five agents.
    let env = std::fs::read_to_string(root().join(".env")).unwrap();
    assert!(env.lines().any(|l| l == "COMPOSE_PROFILES=sim"), "{env}");
    let cmds: Vec<&Service> = all.iter().filter(|s| s.profile == "sim").collect();
    assert_eq!(cmds.len(), 6, "world-sim and five agents: {all:?}");
    let dir = scratch("compose");
    let port = free_port();
    let local = |c: &str| {
        c.replace("/configs/", "configs/")
            .replace("/runs/compose", dir.join("compose").to_str().unwrap())
            .replace("tcp/0.0.0.0:7447", &format!("tcp/127.0.0.1:{port}"))
            .replace("tcp/world-sim:7447", &format!("tcp/127.0.0.1:{port}"))
    };
    let mut children = start(&dir, &cmds, local);
    for (c, s) in children.iter_mut().zip(&cmds) {
        let status = c.wait(Duration::from_secs(240));
        assert!(
            status.success(),
            "{}: {}",
            s.name,
            std::fs::read_to_string(dir.join(format!("{}.log", s.name))).unwrap()
        );
    }
    let m = metrics(&dir.join("compose"));
    assert_eq!(m["collisions"]["uav_uav"], 0);
    assert_eq!(m["agents"].as_array().unwrap().len(), 5);
}

#[test]
fn the_compose_mavlink_profile_flies_the_crossing_over_mavlink() {
    let text = std::fs::read_to_string(root().join("docker-compose.yml")).unwrap();
    let all = services(&text);
    let cmds: Vec<&Service> = all.iter().filter(|s| s.profile == "mavlink").collect();
    let names: Vec<&str> = cmds.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["router", "mav-agent-1", "mav-agent-2", "mav-agent-3", "mav-world"], "{all:?}");
    let dir = scratch("compose-mavlink");
    let port = free_port();
    let base = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port().min(60000);
    let epoch = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64() + 6.0;
    let local = |c: &str| {
        let c = c
            .replace("/configs/", "configs/")
            .replace("/runs/compose-mavlink", dir.join("run").to_str().unwrap())
            .replace("tcp/0.0.0.0:7447", &format!("tcp/127.0.0.1:{port}"))
            .replace("tcp/router:7447", &format!("tcp/127.0.0.1:{port}"))
            .replace("${EPOCH:-}", &format!("{epoch:.6}"));
        on_loopback(c, "mav-agent", base)
    };
    let mut children = start(&dir, &cmds, local);
    let log = |name: &str| std::fs::read_to_string(dir.join(format!("{name}.log"))).unwrap_or_default();
    // world-sim first (it ends the flight), then the agents; the router runs until killed.
    let world = children.len() - 1;
    let status = children[world].wait(Duration::from_secs(90));
    assert!(status.success(), "{}", log("mav-world"));
    for (c, s) in children.iter_mut().zip(&cmds).skip(1).take(3) {
        assert!(c.wait(Duration::from_secs(30)).success(), "{}", log(&s.name));
    }
    children[0].kill();
    let m = app::store::read_metrics(&dir.join("run").join("metrics.json")).unwrap();
    assert_eq!(m.collisions.total(), 0);
    assert_eq!(m.setup.vehicles, results::Vehicles::Mavlink);
}

#[test]
fn the_compose_sites_profile_flies_the_crossing_through_two_routers_linked_in_tls() {
    let text = std::fs::read_to_string(root().join("docker-compose.yml")).unwrap();
    let all = services(&text);
    let cmds: Vec<&Service> = all.iter().filter(|s| s.profile == "sites").collect();
    let names: Vec<&str> = cmds.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        ["certs", "router-a", "router-b", "site-agent-1", "site-agent-2", "site-agent-3", "site-world"],
        "{all:?}"
    );
    let dir = scratch("compose-sites");
    let certs = dir.join("certs");
    // Both sites on this machine: their routers on ports of their own (`IDS@HOST:PORT`).
    let (a, b) = (free_port(), free_port());
    let base = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port().min(60000);
    let epoch = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64() + 8.0;
    let local = |c: &str| {
        let c = c
            .replace("/configs/", "configs/")
            .replace("/runs/compose-sites", dir.join("run").to_str().unwrap())
            .replace("/certs", certs.to_str().unwrap())
            .replace("1-2@router-a", &format!("1-2@127.0.0.1:{a}"))
            .replace("3@router-b", &format!("3@127.0.0.1:{b}"))
            .replace("${EPOCH:-}", &format!("{epoch:.6}"));
        on_loopback(c, "site-agent", base)
    };
    let log = |name: &str| std::fs::read_to_string(dir.join(format!("{name}.log"))).unwrap_or_default();
    // The certificates first: every other service depends on them.
    let mut made = start(&dir, &cmds[..1], local);
    assert!(made[0].wait(Duration::from_secs(60)).success(), "{}", log("certs"));
    for (id, port) in [(1, a), (2, a), (3, b)] {
        let c = std::fs::read_to_string(certs.join(format!("agent-{id}.json5"))).unwrap();
        assert!(c.contains(&format!("tls/127.0.0.1:{port}")), "agent {id} connects to its site's router: {c}");
    }
    let mut children = start(&dir, &cmds[1..], local);
    // world-sim ends the flight, then the agents; the routers run until killed.
    let world = children.len() - 1;
    let status = children[world].wait(Duration::from_secs(90));
    assert!(status.success(), "{}", log("site-world"));
    for (c, s) in children.iter_mut().zip(&cmds[1..]).skip(2).take(3) {
        assert!(c.wait(Duration::from_secs(30)).success(), "{}", log(&s.name));
    }
    children[0].kill();
    children[1].kill();
    let m = app::store::read_metrics(&dir.join("run").join("metrics.json")).unwrap();
    assert_eq!(m.collisions.total(), 0);
    assert_eq!(m.setup.vehicles, results::Vehicles::Mavlink);
    // Agent 3 (site b) and agents 1, 2 (site a) hear each other: through the routers' link.
    for id in 1..=3 {
        let l = log(&format!("site-agent-{id}"));
        assert!(l.contains("(TLS)"), "{l}");
        let heard = l.split(" heard from neighbours").next().and_then(|s| s.rsplit(", ").next());
        assert!(heard.and_then(|h| h.parse::<u64>().ok()).is_some_and(|h| h > 20), "agent {id}: {l}");
    }
}
