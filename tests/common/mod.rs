//! Helpers for the multi-process tests: free ports, bounded waits, children killed on drop.

#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh folder under the target dir for one test's results.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// Kills the child when dropped, so a failing test leaves no orphans.
pub struct Guard(pub Option<Child>);

impl Guard {
    pub fn spawn(cmd: &mut Command) -> Guard {
        Guard(Some(cmd.spawn().expect("spawn")))
    }

    pub fn pid(&self) -> u32 {
        self.0.as_ref().map_or(0, Child::id)
    }

    /// Waits at most `limit`; kills and panics past it.
    pub fn wait(&mut self, limit: Duration) -> std::process::ExitStatus {
        let child = self.0.as_mut().expect("child");
        let t0 = Instant::now();
        loop {
            if let Some(s) = child.try_wait().unwrap() {
                return s;
            }
            if t0.elapsed() > limit {
                let _ = child.kill();
                panic!("process {} did not finish within {limit:?}", child.id());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn kill(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut()
            && c.try_wait().ok().flatten().is_none()
        {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Runs the launcher to completion (bounded).
pub fn launcher(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("launcher {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

pub fn metrics(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("metrics.json")).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    serde_json::from_str(&text).unwrap()
}

/// The metrics without what legitimately differs between runs: wall times, startup, memory, pids,
/// mode and transport.
pub fn comparable(mut v: serde_json::Value) -> serde_json::Value {
    if let Some(m) = v.as_object_mut() {
        for k in ["wall_time_s", "startup_s", "world_peak_rss_mb", "agents", "mode", "local_solve_ms", "planner_cpu"] {
            m.remove(k);
        }
        if let Some(setup) = m.get_mut("setup").and_then(serde_json::Value::as_object_mut) {
            setup.remove("transport");
        }
    }
    v
}

/// The short three-UAV mission (head-on plus a crossing) for quick checks.
pub const SHORT: &str = include_str!("../../configs/crossing.toml");

pub fn short_config(dir: &Path) -> PathBuf {
    let p = dir.join("short.toml");
    std::fs::write(&p, SHORT).unwrap();
    p
}

/// Reads world-sim's `--progress` lines until simulated time reaches `t` (bounded); the rest of
/// its standard output is the caller's to drain.
pub fn wait_for_time(world: &mut Guard, t: f64) -> BufReader<ChildStdout> {
    let stdout = world.0.as_mut().unwrap().stdout.take().unwrap();
    let mut reader = BufReader::new(stdout);
    let t0 = Instant::now();
    let mut line = String::new();
    loop {
        line.clear();
        assert!(reader.read_line(&mut line).unwrap() > 0, "world-sim ended before t = {t}");
        let p: results::Progress = serde_json::from_str(&line).unwrap();
        if p.t >= t {
            return reader;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "no progress to t = {t}");
    }
}

/// Drains what world-sim still prints (so that it never blocks on a full pipe), then waits for
/// it to end (bounded).
pub fn finish(world: &mut Guard, mut reader: BufReader<ChildStdout>, limit: Duration) -> std::process::ExitStatus {
    let drain = std::thread::spawn(move || {
        let mut rest = String::new();
        let _ = std::io::Read::read_to_string(&mut reader, &mut rest);
    });
    let status = world.wait(limit);
    let _ = drain.join();
    status
}

/// The five agents of urban for mission `id`, each with `extra` arguments (`{u}` is the UAV's
/// id) and its log in `dir/agent-<u>.log`.
pub fn urban_agents(id: &str, dir: &Path, extra: &[&str]) -> Vec<Guard> {
    (1..=5)
        .map(|u| {
            let args: Vec<String> = extra.iter().map(|a| a.replace("{u}", &u.to_string())).collect();
            Guard::spawn(
                Command::new(env!("CARGO_BIN_EXE_agent"))
                    .args(["--id", &u.to_string(), "configs/urban.toml", "--mission-id", id])
                    .args(&args)
                    .current_dir(root())
                    .stdout(Stdio::null())
                    .stderr(std::fs::File::create(dir.join(format!("agent-{u}.log"))).unwrap()),
            )
        })
        .collect()
}

/// world-sim flying urban in lockstep for mission `id` into `out`, with `--progress` on its piped
/// standard output, the Zenoh arguments `zenoh`, and its log in `dir/world-sim.log`.
pub fn urban_world(id: &str, out: &Path, dir: &Path, zenoh: &[&str]) -> Guard {
    Guard::spawn(
        Command::new(env!("CARGO_BIN_EXE_world-sim"))
            .args([
                "configs/urban.toml",
                "--uavs",
                "5",
                "--mission-id",
                id,
                "--out",
                out.to_str().unwrap(),
                "--progress",
            ])
            .args(zenoh)
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(dir.join("world-sim.log")).unwrap()),
    )
}
