//! The multi-process system end to end: real world-sim and agent processes over Zenoh on 127.0.0.1.

mod common;

use std::collections::BTreeSet;
use std::time::Duration;

use common::*;

#[test]
fn a_short_mission_through_the_launcher() {
    let dir = scratch("short");
    let cfg = short_config(&dir);
    let out = dir.join("run");
    let o = launcher(&["--uavs", "3", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()], Duration::from_secs(120));
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let m = metrics(&out);
    assert_eq!(m["mode"], "multi-process");
    assert_eq!(m["collisions"]["uav_uav"], 0);
    let pids: BTreeSet<u64> = m["agents"].as_array().unwrap().iter().map(|a| a["pid"].as_u64().unwrap()).collect();
    assert_eq!(pids.len(), 3, "three distinct agent processes: {m}");
    assert!(out.join("track.csv").exists() && out.join("world-sim.log").exists() && out.join("agent-2.log").exists());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("collisions") && stdout.contains("arrivals"), "{stdout}");
    assert!(stdout.contains("min building distance  none (no buildings)"), "{stdout}");
}

#[test]
fn urban_multi_process_is_safe_exact_and_identical_to_in_process() {
    let dir = scratch("urban");
    let mp = dir.join("mp");
    let ip = dir.join("ip");
    // Watched live by a browser that takes the page's websocket and then never reads: it is
    // dropped, never waited for, and changes nothing.
    let port = free_port();
    let stalled = std::thread::spawn(move || {
        let t0 = std::time::Instant::now();
        while t0.elapsed() < Duration::from_secs(60) {
            if let Ok((ws, _)) = tungstenite::connect(format!("ws://127.0.0.1:{port}/ws")) {
                return Some(ws);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    });
    let view = format!("127.0.0.1:{port}");
    let o = launcher(
        &["--uavs", "5", "configs/urban.toml", "--out", mp.to_str().unwrap(), "--view", &view],
        Duration::from_secs(300),
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stalled.join().unwrap().is_some(), "the browser got the view's websocket");
    let m = metrics(&mp);
    assert_eq!(m["agents"].as_array().unwrap().len(), 5);
    let pids: BTreeSet<u64> = m["agents"].as_array().unwrap().iter().map(|a| a["pid"].as_u64().unwrap()).collect();
    assert_eq!(pids.len(), 5);
    assert_eq!(m["collisions"]["uav_uav"], 0);
    assert_eq!(m["collisions"]["uav_obstacle"], 0);
    let agg = m["arrivals"].as_array().unwrap().iter().find(|a| a["time_s"] == 91.0).unwrap().clone();
    assert!(agg["max_position_error_m"].as_f64().unwrap() < 0.005, "{agg}");
    assert!(agg["max_velocity_error_mps"].as_f64().unwrap() < 0.005, "{agg}");
    assert!(m["min_separation_m"].as_f64().unwrap() >= 1.5, "{}", m["min_separation_m"]);
    assert_eq!(m["unresolved_conflicts"], 0);
    // Each agent put its plans on its cell's key and heard through its cell subscriptions what
    // its radio heard: anything they had not brought was fetched.
    let typed = app::store::read_metrics(&mp.join("metrics.json")).unwrap();
    for a in &typed.agents {
        let k = a.keys;
        assert!(k.put > 0 && k.named > 0 && k.declared >= 9, "UAV {}: {k:?}", a.uav);
        assert!(k.received + k.fetched >= k.named, "UAV {}: {k:?}", a.uav);
    }
    assert_eq!(typed.agents.iter().map(|a| a.keys.put).sum::<u64>(), typed.messages.sent);
    // The transport does not change behaviour.
    let o = launcher(
        &["--uavs", "5", "configs/urban.toml", "--out", ip.to_str().unwrap(), "--in-process"],
        Duration::from_secs(300),
    );
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(comparable(metrics(&mp)), comparable(metrics(&ip)));
    assert_eq!(std::fs::read(mp.join("track.csv")).unwrap(), std::fs::read(ip.join("track.csv")).unwrap());
    // And records the same frames.
    let (a, b) =
        (app::recording::read(&mp.join("run.mcap")).unwrap(), app::recording::read(&ip.join("run.mcap")).unwrap());
    assert_eq!(a.map, b.map);
    assert!(a.frames.len() > 2000);
    assert!(a.frames == b.frames, "the recordings' frames are identical");
    // world-sim draws the same figures the in-process run does.
    for fig in ["tracks", "separation", "uav1", "buildings", "speeds", "tracking_cost"] {
        for ext in ["png", "svg"] {
            let name = format!("plots/{fig}.{ext}");
            let (a, b) = (std::fs::read(mp.join(&name)).unwrap(), std::fs::read(ip.join(&name)).unwrap());
            assert!(a == b && a.len() > 5000, "{name}: {} and {} bytes", a.len(), b.len());
        }
    }
}

#[test]
fn two_lockstep_runs_are_identical() {
    let dir = scratch("twice");
    let cfg = short_config(&dir);
    let (a, b) = (dir.join("a"), dir.join("b"));
    for out in [&a, &b] {
        let o = launcher(
            &["--uavs", "3", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--solver", "pso"],
            Duration::from_secs(120),
        );
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(comparable(metrics(&a)), comparable(metrics(&b)));
    assert_eq!(metrics(&a)["solver"], "pso");
}

#[test]
fn a_config_error_stops_the_launcher_before_any_process_starts() {
    let dir = scratch("badcfg");
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, common::SHORT.replace("end_time = 22.0", "end_time = 22.0\nbogus = 1")).unwrap();
    let out = dir.join("run");
    let o = launcher(&["--uavs", "3", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml:") && err.contains("bogus"), "{err}");
    assert!(!out.exists(), "nothing was started, nothing written");
    let o = launcher(&["--uavs", "9", "configs/urban.toml", "--out", out.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--uavs 9"));
    assert!(!out.exists());
}

#[test]
fn dmpc_multi_process_matches_dmpc_in_process() {
    let dir = scratch("dmpc");
    let cfg = short_config(&dir);
    let (mp, ip) = (dir.join("mp"), dir.join("ip"));
    for (out, extra) in [(&mp, None), (&ip, Some("--in-process"))] {
        let mut args = vec!["--uavs", "3", cfg.to_str().unwrap(), "--planner", "dmpc", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let o = launcher(&args, Duration::from_secs(120));
        assert!(o.status.code().is_some_and(|c| c <= 1), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (a, b) = (metrics(&mp), metrics(&ip));
    assert_eq!(a["planner"], "dmpc");
    assert_eq!(a["agents"].as_array().unwrap().len(), 3);
    assert_eq!(comparable(a), comparable(b));
}

#[test]
fn wind_noise_and_model_error_are_the_same_over_zenoh_as_in_process() {
    let dir = scratch("windy");
    let cfg = short_config(&dir);
    let text = std::fs::read_to_string(&cfg).unwrap()
        + "\n[disturbance]\nwind_mean = [3.0, -1.0, 0.0]\ngust_std = 1.5\nposition_noise_std = 0.1\n\
           velocity_noise_std = 0.1\nobstacle_noise_std = 0.1\nmass_error = 0.05\ninertia_error = 0.05\n";
    std::fs::write(&cfg, text).unwrap();
    let (mp, ip) = (dir.join("mp"), dir.join("ip"));
    for (out, extra) in [(&mp, None), (&ip, Some("--in-process"))] {
        let mut args = vec!["--uavs", "3", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(extra);
        let o = launcher(&args, Duration::from_secs(120));
        assert!(o.status.code().is_some_and(|c| c <= 1), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (a, b) = (metrics(&mp), metrics(&ip));
    assert_eq!(a["mode"], "multi-process");
    assert_eq!(comparable(a), comparable(b));
    let track = |d: &std::path::Path| std::fs::read_to_string(d.join("track.csv")).unwrap();
    assert_eq!(track(&mp), track(&ip), "the same flight, step for step");
}

#[test]
fn a_bad_radio_is_the_same_over_zenoh_as_in_process() {
    // world-sim is the radio: the same seeded losses, delays and bursts as in process, for
    // either planner; and a flag out of range is a usage error naming it.
    let dir = scratch("radio");
    let cfg = short_config(&dir);
    let radio = ["--loss", "0.3", "--delay", "0.2", "--jitter", "0.05", "--burst", "2"];
    for planner in ["taug", "dmpc"] {
        let (mp, ip) = (dir.join(format!("{planner}-mp")), dir.join(format!("{planner}-ip")));
        for (out, extra) in [(&mp, None), (&ip, Some("--in-process"))] {
            let mut args =
                vec!["--uavs", "3", cfg.to_str().unwrap(), "--planner", planner, "--out", out.to_str().unwrap()];
            args.extend(radio);
            args.extend(extra);
            let o = launcher(&args, Duration::from_secs(120));
            assert!(o.status.code().is_some_and(|c| c <= 1), "{}", String::from_utf8_lossy(&o.stderr));
        }
        let (a, b) = (metrics(&mp), metrics(&ip));
        assert!(a["radio"]["lost"].as_u64().unwrap() > 0, "{}", a["radio"]);
        assert_eq!(comparable(a), comparable(b), "{planner}");
        let track = |d: &std::path::Path| std::fs::read_to_string(d.join("track.csv")).unwrap();
        assert_eq!(track(&mp), track(&ip), "{planner}: the same flight, step for step");
    }
    let o = launcher(&["--uavs", "3", cfg.to_str().unwrap(), "--loss", "1.5"], Duration::from_secs(30));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--loss 1.5: must lie in [0, 1)"), "{err}");
}

#[test]
fn the_thread_count_changes_nothing_and_a_generated_mission_is_the_same_over_zenoh() {
    // A generated 50-UAV grid (enough for the physics to go parallel): in process on 1 and 3
    // threads, and as processes, the same metrics.json and track.csv.
    let dir = scratch("threads");
    let cfg = dir.join("grid50.toml");
    let o = launcher(
        &["generate", "grid", "--uavs", "50", "--seed", "5", "--out", cfg.to_str().unwrap()],
        Duration::from_secs(30),
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let runs: Vec<(std::path::PathBuf, Vec<&str>)> = vec![
        (dir.join("one"), vec!["--in-process", "--threads", "1"]),
        (dir.join("three"), vec!["--in-process", "--threads", "3"]),
        (dir.join("mp"), vec!["--threads", "2"]),
    ];
    for (out, extra) in &runs {
        let mut args = vec![cfg.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(extra);
        let o = launcher(&args, Duration::from_secs(600));
        assert_eq!(o.status.code(), Some(0), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let track = |d: &std::path::Path| std::fs::read_to_string(d.join("track.csv")).unwrap();
    let (one, three, mp) = (&runs[0].0, &runs[1].0, &runs[2].0);
    assert_eq!(comparable(metrics(one)), comparable(metrics(three)));
    assert_eq!(track(one), track(three), "1 and 3 threads: the same flight");
    assert_eq!(comparable(metrics(one)), comparable(metrics(mp)));
    assert_eq!(track(one), track(mp), "in process and as 50 agents: the same flight");
    let o = launcher(&[cfg.to_str().unwrap(), "--in-process", "--threads", "0"], Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--threads 0"));
}

#[test]
fn the_launchers_verbosity_reaches_its_children() {
    let dir = scratch("verbosity");
    let cfg = short_config(&dir);
    let (loud, quiet) = (dir.join("loud"), dir.join("quiet"));
    for (out, flag) in [(&loud, "-v"), (&quiet, "-q")] {
        let o = launcher(
            &["--uavs", "3", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), flag],
            Duration::from_secs(120),
        );
        assert_eq!(o.status.code(), Some(0), "{flag}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let log = |d: &std::path::Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    assert!(
        log(&loud, "agent-1.log").contains("agent 1: debug: stepped (uav=1 t=0.000"),
        "{}",
        log(&loud, "agent-1.log")
    );
    assert!(log(&loud, "world-sim.log").contains("world-sim: completed at t = 22.0 s"));
    assert!(!log(&quiet, "agent-1.log").contains("debug:"));
    assert!(!log(&quiet, "world-sim.log").contains("completed at"), "-q keeps only warnings and errors");
}

#[test]
fn agents_that_subscribe_to_no_cell_fetch_what_they_hear_and_fly_the_same() {
    // Every broadcast a Sense names comes from world-sim then, none from a cell key: the flight
    // is the in-process one all the same.
    let dir = scratch("fetch-only");
    let (port, out, ip) = (free_port(), dir.join("mp"), dir.join("ip"));
    let id = format!("fetch{port}");
    let mut world = urban_world(&id, &out, &dir, &["-l", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting"]);
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let _agents = urban_agents(&id, &dir, &["-e", &endpoint, "--no-multicast-scouting", "--no-subscribe"]);
    let reader = wait_for_time(&mut world, 0.0);
    let status = finish(&mut world, reader, Duration::from_secs(240));
    assert_eq!(status.code(), Some(0), "{}", std::fs::read_to_string(dir.join("world-sim.log")).unwrap());
    let m = app::store::read_metrics(&out.join("metrics.json")).unwrap();
    assert_eq!(m.agents.len(), 5);
    for a in &m.agents {
        let k = a.keys;
        assert!(k.named > 0 && k.fetched == k.named && k.received == 0 && k.declared == 0, "UAV {}: {k:?}", a.uav);
    }
    let o = launcher(
        &["--uavs", "5", "configs/urban.toml", "--in-process", "--no-record", "--out", ip.to_str().unwrap()],
        Duration::from_secs(300),
    );
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(comparable(metrics(&out)), comparable(metrics(&ip)));
    assert_eq!(std::fs::read(out.join("track.csv")).unwrap(), std::fs::read(ip.join("track.csv")).unwrap());
}

#[test]
fn an_agent_receives_what_is_said_near_it_not_across_the_swarm() {
    // The crossing twice, a kilometre apart: each agent's cell subscriptions bring the plans of
    // its own three, none of the other three's, and the flight is the in-process one.
    let dir = scratch("cells-apart");
    let mut text = SHORT.replace("Two UAVs head-on and a third crossing, 20 s.", "Two crossings 1 km apart.");
    for (id, x, x_goal, y, y_goal) in
        [(4, 1000.0, 1060.0, 0.0, 0.0), (5, 1060.0, 1000.0, 0.0, 0.0), (6, 1030.0, 1030.0, -30.0, 30.0)]
    {
        text.push_str(&format!(
            "\n[[uav]]\nid = {id}\nstart = [{x}, {y}, -20.0]\n[[uav.task]]\nkind = \"waypoint\"\nposition = [{x_goal}, {y_goal}, -20.0]\nvelocity = [0.0, 0.0, 0.0]\ntime = 20.0\n"
        ));
    }
    let cfg = dir.join("apart.toml");
    std::fs::write(&cfg, text).unwrap();
    let (mp, ip) = (dir.join("mp"), dir.join("ip"));
    for (out, extra) in [(&mp, None), (&ip, Some("--in-process"))] {
        let mut args = vec![cfg.to_str().unwrap(), "--no-record", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let o = launcher(&args, Duration::from_secs(120));
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let m = app::store::read_metrics(&mp.join("metrics.json")).unwrap();
    assert_eq!(m.agents.len(), 6);
    let put = |group: &[u32], but: u32| -> u64 {
        m.agents.iter().filter(|a| group.contains(&a.uav) && a.uav != but).map(|a| a.keys.put).sum()
    };
    for a in &m.agents {
        let group: &[u32] = if a.uav <= 3 { &[1, 2, 3] } else { &[4, 5, 6] };
        let k = a.keys;
        assert!(k.received > 0 && k.received <= put(group, a.uav), "UAV {}: {k:?}", a.uav);
    }
    assert_eq!(comparable(metrics(&mp)), comparable(metrics(&ip)));
    assert_eq!(std::fs::read(mp.join("track.csv")).unwrap(), std::fs::read(ip.join("track.csv")).unwrap());
}

#[test]
fn plans_carried_in_the_sense_fly_the_same_with_no_cell_key_heard() {
    // One host's shortcut: world-sim carries what each UAV heard, agents subscribe to nothing.
    let dir = scratch("plans-in-sense");
    let cfg = short_config(&dir);
    let (mp, ip) = (dir.join("mp"), dir.join("ip"));
    for (out, extra) in [(&mp, "--plans-in-sense"), (&ip, "--in-process")] {
        let o = launcher(
            &[cfg.to_str().unwrap(), "--no-record", "--out", out.to_str().unwrap(), extra],
            Duration::from_secs(120),
        );
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let m = app::store::read_metrics(&mp.join("metrics.json")).unwrap();
    assert_eq!(m.agents.len(), 3);
    for a in &m.agents {
        let k = a.keys;
        assert!(
            k.put > 0 && k.received == 0 && k.named == 0 && k.fetched == 0 && k.declared == 0,
            "UAV {}: {k:?}",
            a.uav
        );
    }
    assert_eq!(comparable(metrics(&mp)), comparable(metrics(&ip)));
    assert_eq!(std::fs::read(mp.join("track.csv")).unwrap(), std::fs::read(ip.join("track.csv")).unwrap());
    let o = launcher(&[cfg.to_str().unwrap(), "--plans-in-sense", "--in-process"], Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_city_and_a_maze_fly_the_same_as_processes_as_in_process() {
    // Routes round the buildings are searched by each agent on its own: the same routes, the
    // same corner times, the same flight as the in-process runner's, with both solvers.
    let dir = scratch("routed");
    for (kind, n, seed, solver) in [("city", "8", "31", "sqp"), ("maze", "6", "32", "pso")] {
        let cfg = dir.join(format!("{kind}.toml"));
        let o = launcher(
            &["generate", kind, "--uavs", n, "--seed", seed, "--out", cfg.to_str().unwrap()],
            Duration::from_secs(30),
        );
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        let (mp, ip) = (dir.join(format!("{kind}-mp")), dir.join(format!("{kind}-ip")));
        for (out, extra) in [(&mp, None), (&ip, Some("--in-process"))] {
            let mut args = vec![cfg.to_str().unwrap(), "--solver", solver, "--out", out.to_str().unwrap()];
            args.extend(extra);
            let o = launcher(&args, Duration::from_secs(600));
            assert_eq!(o.status.code(), Some(0), "{kind} {extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        }
        let (a, b) = (metrics(&mp), metrics(&ip));
        assert_eq!(a["collisions"]["uav_obstacle"], 0, "{kind}");
        assert_eq!(a["missed_arrivals"].as_array().map(Vec::len), Some(0), "{kind}: {}", a["missed_arrivals"]);
        assert_eq!(comparable(a), comparable(b), "{kind}");
        let track = |d: &std::path::Path| std::fs::read_to_string(d.join("track.csv")).unwrap();
        assert_eq!(track(&mp), track(&ip), "{kind}: the same flight, step for step");
    }
}

#[test]
fn the_launcher_listens_where_it_is_told_and_refuses_an_endpoint_it_cannot_serve() {
    let dir = scratch("listen");
    let cfg = short_config(&dir);
    let (port, out) = (free_port(), dir.join("run"));
    let every = format!("tcp/0.0.0.0:{port}");
    let o = launcher(
        &["--uavs", "3", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "-l", &every],
        Duration::from_secs(120),
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let log = std::fs::read_to_string(out.join("world-sim.log")).unwrap();
    assert!(log.contains(&format!("listening on {every} (plain TCP)")), "{log}");
    assert!(log.contains("plain TCP on every interface"), "and says what that means: {log}");
    let agent = std::fs::read_to_string(out.join("agent-1.log")).unwrap();
    assert!(agent.contains(&format!("connecting to tcp/127.0.0.1:{port}")), "{agent}");
    for (bad, why) in
        [("tls/127.0.0.1:7447", "plain TCP"), ("tcp/127.0.0.1", "no port"), ("tcp/127.0.0.1:0", "1 to 65535")]
    {
        let o = launcher(&["--uavs", "3", cfg.to_str().unwrap(), "-l", bad], Duration::from_secs(30));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains(&format!("--listen {bad}")) && err.contains(why), "{bad}: {err}");
    }
    let o = launcher(&["--uavs", "3", cfg.to_str().unwrap(), "--in-process", "-l", &every], Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2), "nothing listens in process");
}

/// A router already on the network (`launcher router`): world-sim and the agents connect to it as
/// clients (`-e`), and the mission flies through it as through world-sim's own.
#[test]
fn the_launcher_flies_through_a_router_it_is_given() {
    use std::io::BufRead as _;
    let dir = scratch("connect");
    let cfg = short_config(&dir);
    let (port, out) = (free_port(), dir.join("run"));
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut router = Guard::spawn(
        std::process::Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args(["router", "-l", &endpoint, "--no-multicast-scouting"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null()),
    );
    // Readiness: its one line once it listens (bounded by the launcher's own wait below).
    let mut line = String::new();
    let mut stdout = std::io::BufReader::new(router.0.as_mut().unwrap().stdout.take().unwrap());
    stdout.read_line(&mut line).unwrap();
    assert!(line.contains(&format!("listening on {endpoint}")), "{line:?}");
    let o = launcher(
        &["--uavs", "3", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "-e", &endpoint],
        Duration::from_secs(120),
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let log = std::fs::read_to_string(out.join("world-sim.log")).unwrap();
    assert!(log.contains(&format!("connecting to {endpoint}")), "{log}");
    let m = app::store::read_metrics(&out.join("metrics.json")).unwrap();
    assert_eq!(m.collisions.total(), 0);
    assert!(m.missed_arrivals.is_empty(), "{:?}", m.missed_arrivals);
    for (bad, why) in [("tls/127.0.0.1:7447", "plain TCP"), ("tcp/127.0.0.1", "no port")] {
        let o = launcher(&["--uavs", "3", cfg.to_str().unwrap(), "-e", bad], Duration::from_secs(30));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains(&format!("--connect {bad}")) && err.contains(why), "{bad}: {err}");
    }
    let o =
        launcher(&["--uavs", "3", cfg.to_str().unwrap(), "-e", &endpoint, "-l", &endpoint], Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2), "either world-sim's router or another");
    drop(router);
}

/// `launcher -c FILE -m peer`: the Zenoh config reaches world-sim and every agent (here the
/// peers' listening endpoint, on loopback), the agents fly as peers of world-sim's router, and a
/// file Zenoh cannot read is refused before anything starts, the flag and the file named.
#[test]
fn the_launcher_passes_a_zenoh_config_and_the_agents_mode_on() {
    let dir = scratch("zenoh-config");
    let cfg = short_config(&dir);
    let zenoh = dir.join("zenoh.json5");
    std::fs::write(&zenoh, "{ listen: { endpoints: { peer: [\"tcp/127.0.0.1:0\"] } } }\n").unwrap();
    let out = dir.join("run");
    let o = launcher(
        &[
            "--uavs",
            "2",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-c",
            zenoh.to_str().unwrap(),
            "-m",
            "peer",
        ],
        Duration::from_secs(120),
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    for id in [1, 2] {
        let log = std::fs::read_to_string(out.join(format!("agent-{id}.log"))).unwrap();
        assert!(
            log.contains("Zenoh peer listening on tcp/127.0.0.1:0 (plain TCP) connecting to tcp/127.0.0.1:"),
            "{log}"
        );
    }
    let m = app::store::read_metrics(&out.join("metrics.json")).unwrap();
    assert_eq!(m.collisions.total(), 0);
    assert!(m.missed_arrivals.is_empty(), "{:?}", m.missed_arrivals);
    let garbage = dir.join("garbage.json5");
    std::fs::write(&garbage, "{ mode: ").unwrap();
    let o = launcher(&["--uavs", "2", cfg.to_str().unwrap(), "-c", garbage.to_str().unwrap()], Duration::from_secs(30));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("--zenoh-config {}", garbage.display())), "{err}");
    let o = launcher(
        &["--uavs", "2", cfg.to_str().unwrap(), "-c", zenoh.to_str().unwrap(), "--secure"],
        Duration::from_secs(30),
    );
    assert_eq!(o.status.code(), Some(2), "the secure run writes its own configs");
}
