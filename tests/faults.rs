//! Faults: a killed agent is noticed and its vehicle holds; garbage is counted and its warnings
//! rate-limited, nothing crashes.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

fn world_sim(cfg: &str, out: &std::path::Path, port: u16, id: &str, extra: &[&str]) -> Guard {
    let log = std::fs::File::create(out.with_extension("log")).unwrap();
    Guard::spawn(
        Command::new(env!("CARGO_BIN_EXE_world-sim"))
            .args([cfg, "--uavs", "3", "--mission-id", id, "--out", out.to_str().unwrap(), "--progress"])
            .args(["-l", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting", "--step-timeout", "5"])
            .args(extra)
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(log),
    )
}

fn agent(cfg: &str, uav: u32, port: u16, id: &str) -> Guard {
    agent_with(cfg, uav, port, id, &[], Stdio::null())
}

fn agent_with(cfg: &str, uav: u32, port: u16, id: &str, extra: &[&str], stderr: Stdio) -> Guard {
    Guard::spawn(
        Command::new(env!("CARGO_BIN_EXE_agent"))
            .args(["--id", &uav.to_string(), cfg, "--mission-id", id])
            .args(["-e", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting"])
            .args(extra)
            .current_dir(root())
            .stdout(Stdio::null())
            .stderr(stderr),
    )
}

/// The short mission flown by world-sim and three agents on a fresh port, in real time at 4x so
/// that there is a mid-mission to break things in.
struct Flight {
    out: std::path::PathBuf,
    cfg: String,
    port: u16,
    id: String,
    world: Guard,
    agents: Vec<Guard>,
}

fn fly(name: &str) -> Flight {
    let dir = scratch(name);
    let cfg = short_config(&dir);
    let cfg = cfg.to_str().unwrap();
    let port = free_port();
    let id = format!("{name}{port}");
    let out = dir.join("run");
    let world = world_sim(cfg, &out, port, &id, &["--clock", "realtime", "--speed", "4"]);
    let agents = (1..=3).map(|u| agent(cfg, u, port, &id)).collect();
    Flight { out, cfg: cfg.to_string(), port, id, world, agents }
}

#[test]
fn a_killed_agent_is_noticed_and_its_vehicle_holds() {
    let Flight { out, mut world, mut agents, .. } = fly("kill");
    let reader = wait_for_time(&mut world, 6.0);
    agents[2].kill();
    let status = finish(&mut world, reader, Duration::from_secs(60));
    assert_eq!(status.code(), Some(1), "an agent failed: the mission is not a success");
    let log = std::fs::read_to_string(out.with_extension("log")).unwrap();
    assert!(log.contains("agent 3 is gone"), "{log}");
    let m = metrics(&out);
    assert_eq!(m["sim_time_s"].as_f64(), Some(22.0), "the others flew on to the end");
    assert_eq!(m["collisions"]["uav_uav"], 0, "{m}");
    // Reported with when it went, and its body kept the others away.
    assert_eq!(m["failed_agents"].as_array().map(Vec::len), Some(1), "{m}");
    assert_eq!(m["failed_agents"][0]["uav"], 3, "{m}");
    assert!(m["min_separation_m"].as_f64().is_some_and(|d| d >= 1.5), "{m}");
    for a in &mut agents[..2] {
        assert_eq!(a.wait(Duration::from_secs(20)).code(), Some(0));
    }
}

#[test]
fn garbage_is_counted_its_warnings_are_rate_limited_and_nothing_crashes() {
    let Flight { out, port, id, mut world, mut agents, .. } = fly("garbage");
    let _reader = wait_for_time(&mut world, 3.0);
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build().unwrap();
    rt.block_on(async {
        let mut c = zenoh::Config::default();
        c.insert_json5("mode", r#""client""#).unwrap();
        c.insert_json5("connect/endpoints", &format!(r#"["tcp/127.0.0.1:{port}"]"#)).unwrap();
        c.insert_json5("scouting/multicast/enabled", "false").unwrap();
        let s = zenoh::open(c).await.unwrap();
        for payload in [b"not postcard".to_vec(), vec![], vec![1, 0, 255, 255, 255], vec![0xff; 64]] {
            s.put(format!("tauswarm/{id}/sense/2"), payload.clone()).await.unwrap();
            s.put(format!("tauswarm/{id}/done/1"), payload).await.unwrap();
        }
        // A flood on one key: logged at the 1st, 10th and 100th, counted every time.
        for _ in 0..146 {
            s.put(format!("tauswarm/{id}/done/3"), b"flood".to_vec()).await.unwrap();
        }
        // A valid message from another mission must not leak in.
        s.put("tauswarm/other-mission/plan/1", b"x".to_vec()).await.unwrap();
        let _ = s.close().await;
    });
    let status = world.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(0), "{}", std::fs::read_to_string(out.with_extension("log")).unwrap());
    let m = metrics(&out);
    let malformed = m["messages"]["malformed"].as_u64().unwrap();
    assert!(malformed >= 4 + 4 + 146, "garbage is counted (world-sim's and agent 2's): {m}");
    let log = std::fs::read_to_string(out.with_extension("log")).unwrap();
    let flood: Vec<&str> = log.lines().filter(|l| l.contains(&format!("key=tauswarm/{id}/done/3"))).collect();
    assert_eq!(flood.len(), 3, "{log}");
    assert!(
        flood[0].contains("count=1") && flood[1].contains("count=10") && flood[2].contains("count=100"),
        "{flood:?}"
    );
    for a in &mut agents {
        assert_eq!(a.wait(Duration::from_secs(20)).code(), Some(0));
    }
}

#[test]
fn ctrl_c_stops_every_child_cleanly_and_keeps_the_results() {
    let dir = scratch("ctrlc");
    let cfg = short_config(&dir);
    let out = dir.join("run");
    let mut launcher = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["--uavs", "3", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--speed", "1"])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first progress line: the mission is flying.
    let stderr = launcher.stderr.take().unwrap();
    let mut reader = BufReader::new(stderr);
    let mut line = String::new();
    let t0 = Instant::now();
    while !line.starts_with("t = ") {
        line.clear();
        assert!(reader.read_line(&mut line).unwrap() > 0, "launcher ended early");
        assert!(t0.elapsed() < Duration::from_secs(30));
    }
    std::thread::sleep(Duration::from_millis(1500));
    let ok = Command::new("kill").args(["-INT", &launcher.id().to_string()]).status().unwrap();
    assert!(ok.success());
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = launcher.try_wait().unwrap() {
            break s;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "launcher did not stop after Ctrl-C");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(1), "interrupted is not a success");
    let m = metrics(&out);
    let t = m["sim_time_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 22.0, "results so far were written: {t}");
    // No orphans: every agent process is gone.
    for a in m["agents"].as_array().unwrap() {
        let pid = a["pid"].as_u64().unwrap().to_string();
        let alive = Command::new("kill").args(["-0", &pid]).stderr(Stdio::null()).status().unwrap().success();
        assert!(!alive, "agent {pid} survived the launcher");
    }
}

#[test]
fn agents_leave_with_an_error_when_the_world_is_gone() {
    let dir = scratch("worldgone");
    let cfg = short_config(&dir);
    let cfg = cfg.to_str().unwrap();
    let port = free_port();
    let id = format!("gone{port}");
    let out = dir.join("run");
    let mut world = world_sim(cfg, &out, port, &id, &["--clock", "realtime", "--speed", "4"]);
    let mut agents: Vec<Guard> =
        (1..=3).map(|u| agent_with(cfg, u, port, &id, &["--world-timeout", "3"], Stdio::piped())).collect();
    let _reader = wait_for_time(&mut world, 12.0);
    world.kill();
    // SIGKILL leaves no time to write anything: what is there was written on the way, at 10 s.
    let partial = app::store::read_metrics(&out.join("metrics.json")).unwrap();
    assert!(partial.sim_time_s >= 10.0 && partial.sim_time_s < 22.0, "{}", partial.sim_time_s);
    assert!(std::fs::read_to_string(out.join("track.csv")).unwrap().lines().count() > 100);
    for a in &mut agents {
        let status = a.wait(Duration::from_secs(20));
        assert_eq!(status.code(), Some(1), "an agent whose world vanished fails");
    }
    let mut err = String::new();
    std::io::Read::read_to_string(agents[0].0.as_mut().unwrap().stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(err.contains("world-sim"), "{err}");
}

#[test]
fn world_sim_can_join_an_existing_router() {
    let dir = scratch("router");
    let cfg = short_config(&dir);
    let cfg = cfg.to_str().unwrap();
    let port = free_port();
    let id = format!("router{port}");
    let out = dir.join("run");
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build().unwrap();
    let _router = rt.block_on(async {
        let mut c = zenoh::Config::default();
        c.insert_json5("mode", r#""router""#).unwrap();
        c.insert_json5("listen/endpoints", &format!(r#"["tcp/127.0.0.1:{port}"]"#)).unwrap();
        c.insert_json5("scouting/multicast/enabled", "false").unwrap();
        zenoh::open(c).await.unwrap()
    });
    let log = std::fs::File::create(dir.join("world.log")).unwrap();
    let mut world = Guard::spawn(
        Command::new(env!("CARGO_BIN_EXE_world-sim"))
            .args([cfg, "--uavs", "3", "--mission-id", &id, "--out", out.to_str().unwrap()])
            .args(["-m", "client", "-e", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting"])
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log),
    );
    let mut agents: Vec<Guard> = (1..=3).map(|u| agent(cfg, u, port, &id)).collect();
    assert!(
        world.wait(Duration::from_secs(120)).success(),
        "{}",
        std::fs::read_to_string(dir.join("world.log")).unwrap()
    );
    for a in &mut agents {
        assert!(a.wait(Duration::from_secs(20)).success());
    }
    assert_eq!(metrics(&out)["collisions"]["uav_uav"], 0);
}

/// UAV 3's arrivals from `t` on are within 5 cm and 5 cm/s of their goals.
fn meets_later_goals(m: &results::Metrics, t: f64) {
    for miss in m.missed_arrivals.iter().filter(|x| x.uav == 3 && x.time_s >= t) {
        assert!(miss.position_error_m < 0.05 && miss.velocity_error_mps < 0.05, "{miss:?}");
    }
}

#[test]
fn a_restarted_agent_rejoins_in_real_time() {
    let Flight { out, cfg, port, id, mut world, mut agents } = fly("rejoin-rt");
    let reader = wait_for_time(&mut world, 6.0);
    agents[2].kill();
    let _back = agent(&cfg, 3, port, &id);
    let status = finish(&mut world, reader, Duration::from_secs(60));
    let log = std::fs::read_to_string(out.with_extension("log")).unwrap();
    assert_eq!(status.code(), Some(0), "the mission is whole again: {log}");
    assert!(log.contains("agent 3 is back"), "{log}");
    let m = app::store::read_metrics(&out.join("metrics.json")).unwrap();
    assert_eq!(m.collisions.total(), 0, "{:?}", m.collisions);
    let f = &m.failed_agents;
    assert!(f.len() == 1 && f[0].uav == 3 && f[0].rejoined_s.is_some_and(|r| r >= f[0].t_s), "{f:?}");
    meets_later_goals(&m, f[0].rejoined_s.unwrap_or(0.0) + 2.0);
}

#[test]
fn a_restarted_agent_rejoins_urban_in_lockstep_and_meets_its_slot() {
    let dir = scratch("rejoin-lockstep");
    let (port, out) = (free_port(), dir.join("run"));
    let id = format!("rejoin{port}");
    let mut world = urban_world(&id, &out, &dir, &["-l", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting"]);
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut agents = urban_agents(&id, &dir, &["-e", &endpoint, "--no-multicast-scouting"]);
    let reader = wait_for_time(&mut world, 30.0);
    agents[2].kill();
    let _back = agent("configs/urban.toml", 3, port, &id);
    let status = finish(&mut world, reader, Duration::from_secs(240));
    let log = std::fs::read_to_string(dir.join("world-sim.log")).unwrap();
    assert_eq!(status.code(), Some(0), "{log}");
    let m = app::store::read_metrics(&out.join("metrics.json")).unwrap();
    assert_eq!(m.collisions.total(), 0, "{:?}", m.collisions);
    assert!(m.min_separation_m.is_some_and(|d| d >= 1.5), "{:?}", m.min_separation_m);
    // Exactly the one failure, and it rejoined (an `all` over no failure would pass unrejoined).
    let f = &m.failed_agents;
    assert!(f.len() == 1 && f[0].uav == 3 && f[0].rejoined_s.is_some_and(|r| r >= f[0].t_s), "{f:?}");
    // The kill seen at once (world-sim waits for no dead agent's step), the agent back before its
    // 48 s waypoint, which it meets exactly (within 1 cm: once, in a loaded CI run, 7 mm off,
    // most likely back later and flown harder there), and its slot in the triangle at 91 s to
    // the millimetre.
    let (lost, back) = (f[0].t_s, f[0].rejoined_s.unwrap_or(f64::NAN));
    assert!((30.0..31.0).contains(&lost), "lost at {lost} s");
    assert!(back < 46.0, "back at {back} s, too late for its 48 s waypoint");
    for (at, within) in [(48.0, 0.01), (91.0, 0.005)] {
        let goal = m.arrivals.iter().find(|a| a.time_s == at && a.uavs.contains(&3)).unwrap();
        assert!(
            goal.max_position_error_m < within && goal.max_velocity_error_mps < within,
            "back at {back} s: {goal:?}"
        );
    }
    meets_later_goals(&m, 91.0);
}

#[test]
fn an_agent_that_loaded_another_mission_is_refused_before_anything_flies() {
    let dir = scratch("othermission");
    let cfg = short_config(&dir);
    let cfg = cfg.to_str().unwrap();
    // The easy mistake on separate machines: an older copy of the file, one value changed.
    let older = dir.join("older.toml");
    let text = std::fs::read_to_string(cfg).unwrap();
    std::fs::write(&older, text.replace("end_time = 22.0", "end_time = 22.0\n\n[params]\nv_max = 5.0")).unwrap();
    let (port, id, out) = (free_port(), format!("othermission{}", free_port()), dir.join("run"));
    let mut world = world_sim(cfg, &out, port, &id, &[]);
    let log_of = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
    let mut agents: Vec<Guard> =
        (1..=2).map(|u| agent_with(cfg, u, port, &id, &[], Stdio::from(log_of(&format!("agent-{u}.log"))))).collect();
    let mut wrong = agent_with(older.to_str().unwrap(), 3, port, &id, &[], Stdio::from(log_of("agent-3.log")));
    assert_eq!(world.wait(Duration::from_secs(60)).code(), Some(2), "refused: a usage error");
    assert_eq!(wrong.wait(Duration::from_secs(30)).code(), Some(2), "the refused agent says so too");
    let world_log = std::fs::read_to_string(out.with_extension("log")).unwrap();
    let agent_log = std::fs::read_to_string(dir.join("agent-3.log")).unwrap();
    for log in [&world_log, &agent_log] {
        assert!(log.contains("agent 3") && log.contains("flies another mission"), "{log}");
        assert!(log.contains("older.toml") && log.contains("the first setting that differs: params.v_max"), "{log}");
        // Both digests, sixteen hex digits each.
        let digests = log.split_whitespace().filter(|w| {
            let w = w.trim_end_matches([';', ',']);
            w.len() == 16 && w.chars().all(|c| c.is_ascii_hexdigit())
        });
        assert_eq!(digests.count(), 2, "{log}");
    }
    assert!(world_log.contains("nothing flew"), "{world_log}");
    assert!(!out.join("metrics.json").exists(), "no results of a mission that did not fly");
    for a in &mut agents {
        // Told the mission is off, or left when world-sim did: either way not flying.
        assert!(a.wait(Duration::from_secs(30)).code().is_some());
    }
}

#[test]
fn a_second_agent_for_a_live_uav_is_refused_and_the_mission_flies_on() {
    let Flight { out, cfg, port, id, mut world, mut agents } = fly("twice");
    let reader = wait_for_time(&mut world, 2.0);
    let log = out.with_file_name("agent-2-again.log");
    let mut again = agent_with(&cfg, 2, port, &id, &[], Stdio::from(std::fs::File::create(&log).unwrap()));
    assert_eq!(again.wait(Duration::from_secs(30)).code(), Some(2));
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("--id 2") && text.contains("already has a live agent"), "{text}");
    let status = finish(&mut world, reader, Duration::from_secs(60));
    assert_eq!(status.code(), Some(0), "{}", std::fs::read_to_string(out.with_extension("log")).unwrap());
    let m = metrics(&out);
    assert_eq!(m["failed_agents"].as_array().map(Vec::len), Some(0), "the first agent 2 flew on: {m}");
    assert_eq!(m["missed_arrivals"].as_array().map(Vec::len), Some(0), "{m}");
    for a in &mut agents {
        assert_eq!(a.wait(Duration::from_secs(20)).code(), Some(0));
    }
}

#[test]
fn a_program_alone_says_what_it_waits_for_and_leaves_nothing_behind() {
    let dir = scratch("alone");
    let port = free_port();
    let out = dir.join("run");
    let world = Command::new(env!("CARGO_BIN_EXE_world-sim"))
        .args(["configs/crossing.toml", "--uavs", "3", "--mission-id", "alone", "--out", out.to_str().unwrap()])
        .args(["-l", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting", "--ready-timeout", "6"])
        .current_dir(root())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&world.stderr);
    assert_eq!(world.status.code(), Some(1), "{err}");
    assert!(err.contains("mission crossing (configs/crossing.toml, digest "), "{err}");
    assert!(err.contains(&format!("listening on tcp/127.0.0.1:{port} (plain TCP), multicast scouting off")), "{err}");
    assert!(err.contains("waiting for the agents of UAVs 1, 2, 3 (0 of 3 ready)"), "{err}");
    assert!(err.contains("not ready within 6 s (mission id alone): nothing flew"), "{err}");
    assert!(!err.contains("plain TCP on every interface"), "loopback only: {err}");
    assert!(!out.exists(), "nothing left behind: {:?}", std::fs::read_dir(&out).map(|d| d.count()));
    let agent = Command::new(env!("CARGO_BIN_EXE_agent"))
        .args(["--id", "2", "configs/crossing.toml", "--mission-id", "alone", "--world-timeout", "6"])
        .args(["-e", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting"])
        .current_dir(root())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&agent.stderr);
    assert_eq!(agent.status.code(), Some(1), "{err}");
    assert!(err.contains("UAV 2 of mission crossing") && err.contains("mission id alone"), "{err}");
    assert!(err.contains(&format!("still no Zenoh router reached at tcp/127.0.0.1:{port} after")), "{err}");
    assert!(err.contains("is world-sim (or the mission's Zenoh router) running there"), "{err}");
    // Zenoh's retries are summarised, and no build path reaches the user.
    assert!(!err.contains(".rs:"), "{err}");
    let zenoh = err.lines().filter(|l| l.contains("warning: Unable to connect")).count();
    assert!(zenoh <= 4, "{zenoh} retry warnings:\n{err}");
}
