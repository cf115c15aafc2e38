//! Agents flying vehicles over MAVLink, with no world-sim in their loop: against an independent
//! autopilot peer (pymavlink from PyPI, in a venv this test makes), against world-sim's simulated
//! PX4-like vehicles through `launcher --vehicles mavlink`, and refusing a neighbour whose clock
//! or mission differs.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::Duration;

use common::{Guard, free_port, launcher, scratch};
use serde::Deserialize;

/// One flight at a time: they run in real time, and a loaded machine is a late setpoint.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn alone() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// What the peer runs: pymavlink, and pyserial for its serial link; pinned, from PyPI.
const PEER_PACKAGES: [&str; 2] = ["pymavlink==2.4.50", "pyserial==3.5"];

/// A venv with the peer's packages, made once per test run.
fn python() -> &'static Path {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("venv-pymavlink");
        let py = dir.join("bin").join("python");
        let ready = dir.join("installed");
        let wanted = PEER_PACKAGES.join(" ");
        if std::fs::read_to_string(&ready).ok().as_deref() != Some(wanted.as_str()) {
            let _ = std::fs::remove_dir_all(&dir);
            let made = Command::new("python3").args(["-m", "venv"]).arg(&dir).status().expect("python3 -m venv");
            assert!(made.success(), "python3 -m venv {} failed (install python3-venv)", dir.display());
            let mut pip = Guard::spawn(
                Command::new(&py)
                    .args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
                    .args(PEER_PACKAGES),
            );
            assert!(pip.wait(Duration::from_secs(300)).success(), "pip install {wanted} failed");
            std::fs::write(&ready, &wanted).unwrap();
        }
        py
    })
}

fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn epoch_in(seconds: f64) -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64() + seconds
}

/// A mission of UAVs each flying one leg (start, goal at rest, time), ending 1 s after the last.
fn mission(name: &str, legs: &[([f64; 3], [f64; 3], f64)]) -> String {
    let end = legs.iter().map(|l| l.2).fold(0.0, f64::max) + 1.0;
    let mut text = format!("[mission]\nname = \"{name}\"\ndescription = \"A test mission.\"\nend_time = {end:?}\n");
    for (i, (start, goal, time)) in legs.iter().enumerate() {
        text += &format!(
            "\n[[uav]]\nid = {}\nstart = {start:?}\n[[uav.task]]\nkind = \"waypoint\"\nposition = {goal:?}\nvelocity = [0.0, 0.0, 0.0]\ntime = {time:?}\n",
            i + 1
        );
    }
    text
}

/// One UAV, 10 m in 8 s, for the peer test.
fn one() -> String {
    mission("one", &[([0.0, 0.0, -20.0], [10.0, 0.0, -20.0], 8.0)])
}

/// Two UAVs 10 m apart, in range of each other.
fn two() -> String {
    mission("two", &[([0.0, 0.0, -20.0], [0.0, 10.0, -20.0], 5.0), ([10.0, 0.0, -20.0], [10.0, 10.0, -20.0], 5.0)])
}

/// Two UAVs on one line, the second 8 m behind the first: if the first stops, the second flies
/// into it unless it avoids it.
fn trail() -> String {
    mission("trail", &[([0.0, 0.0, -20.0], [60.0, 0.0, -20.0], 20.0), ([-8.0, 0.0, -20.0], [52.0, 0.0, -20.0], 20.0)])
}

#[derive(Debug, Deserialize)]
struct Seen {
    heartbeats: Vec<Heartbeat>,
    setpoints: Vec<SetpointSeen>,
    commands: Vec<CommandSeen>,
}

#[derive(Debug, Deserialize)]
struct Heartbeat {
    #[serde(rename = "type")]
    mavtype: u32,
}

#[derive(Debug, Deserialize)]
struct SetpointSeen {
    t: f64,
    mask: u32,
    frame: u32,
    target: u32,
    p: [f64; 3],
    v: [f64; 3],
}

#[derive(Debug, Deserialize)]
struct CommandSeen {
    t: f64,
    command: u32,
    p1: f64,
    p2: f64,
}

/// What the agent did against the peer: what the peer saw, how the agent ended, what it said.
struct Flown {
    seen: Seen,
    status: std::process::ExitStatus,
    log: String,
}

/// One agent (mission `one`, 40 Hz setpoints, mission time 0 three seconds on) against the peer
/// over `link` (`udp`, `tcp` or `serial`); the peer falls silent at 7 s of its own clock and
/// stops at 12.5 s.
fn against_the_peer(py: &Path, name: &str, link: &str) -> Flown {
    use std::io::{BufRead as _, Read as _};
    let dir = scratch(name);
    let config = dir.join("one.toml");
    std::fs::write(&config, one()).unwrap();
    let epoch = epoch_in(3.0);
    let port = free_udp_port();
    let mut peer = Guard::spawn(
        Command::new(py)
            .arg(common::root().join("tests/peers/px4_peer.py"))
            .args(["--link", link, "--port", &port.to_string(), "--silent-at", "7", "--until", "12.5"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let mut out = std::io::BufReader::new(peer.0.as_mut().unwrap().stdout.take().unwrap());
    // TCP and serial: the peer says where the agent connects once it is there.
    let address = if link == "udp" {
        format!("udpin:127.0.0.1:{port}")
    } else {
        let (tx, rx) = std::sync::mpsc::channel();
        let reader = std::thread::spawn(move || {
            let mut line = String::new();
            let _ = out.read_line(&mut line);
            let _ = tx.send(line);
            out
        });
        let line = rx.recv_timeout(Duration::from_secs(60)).expect("the peer's ready line");
        out = reader.join().unwrap();
        line.trim().strip_prefix("ready ").unwrap_or_else(|| panic!("the peer said {line:?}")).to_string()
    };
    let mut agent = Guard::spawn(
        Command::new(env!("CARGO_BIN_EXE_agent"))
            .args(["--id", "1"])
            .arg(&config)
            .args(["--vehicle", &format!("mavlink:{address}")])
            .args(["--epoch", &format!("{epoch:.6}"), "--setpoint-rate", "40"])
            .args(["-m", "peer", "-l", &format!("tcp/127.0.0.1:{}", free_port()), "--no-multicast-scouting"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    );
    // Read as it comes: what the peer prints is more than a pipe holds.
    let json = std::thread::spawn(move || {
        let mut json = String::new();
        let _ = out.read_to_string(&mut json);
        json
    });
    let done = peer.wait(Duration::from_secs(40));
    let mut err = String::new();
    peer.0.as_mut().unwrap().stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(done.success(), "the peer over {link} failed: {err}");
    let json = json.join().unwrap();
    let status = agent.wait(Duration::from_secs(30));
    let mut log = String::new();
    agent.0.as_mut().unwrap().stderr.take().unwrap().read_to_string(&mut log).unwrap();
    let seen: Seen =
        serde_json::from_str(&json).unwrap_or_else(|e| panic!("the peer over {link} printed {json:?}: {e}"));
    Flown { seen, status, log }
}

/// PX4's offboard conventions as the peer saw them, whatever the link: heartbeats as an onboard
/// controller, OFFBOARD asked for after a second of setpoints and arming after it, every setpoint
/// position, velocity and acceleration in local NED to system 1, and once the peer fell silent
/// (7 s) the agent holding where the vehicle last was, and failing.
fn assert_offboard(link: &str, f: &Flown) {
    let seen = &f.seen;
    assert!(
        seen.heartbeats.iter().all(|h| h.mavtype == 18),
        "{link}: MAV_TYPE_ONBOARD_CONTROLLER: {:?}",
        seen.heartbeats
    );
    assert!((10..=14).contains(&seen.heartbeats.len()), "{link}: {} heartbeats in 12.5 s", seen.heartbeats.len());
    let set_mode = seen.commands.iter().find(|c| c.command == 176).expect("MAV_CMD_DO_SET_MODE");
    assert_eq!((set_mode.p1, set_mode.p2), (1.0, 6.0), "{link}: custom mode, PX4 OFFBOARD");
    let before: Vec<&SetpointSeen> = seen.setpoints.iter().filter(|s| s.t < set_mode.t).collect();
    assert!(
        before.len() >= 30 && set_mode.t - before[0].t >= 0.9,
        "{link}: {} setpoints before OFFBOARD",
        before.len()
    );
    let arm = seen.commands.iter().find(|c| c.command == 400).expect("MAV_CMD_COMPONENT_ARM_DISARM");
    assert!(arm.p1 == 1.0 && arm.t >= set_mode.t, "{link}: armed after the mode: {arm:?}");
    assert!(seen.setpoints.iter().all(|s| s.mask == 3072 && s.frame == 1 && s.target == 1), "{link}");
    let held: Vec<&SetpointSeen> = seen.setpoints.iter().filter(|s| s.t >= 11.0).collect();
    assert!(!held.is_empty(), "{link}: the agent streams its hold");
    for s in &held {
        assert!(
            (s.p[0] - 2.0).abs() < 1e-4 && s.p[1].abs() < 1e-4 && (s.p[2] + 20.0).abs() < 1e-4,
            "{link}: held at the last reported local position: {s:?}"
        );
        assert_eq!(s.v, [0.0; 3], "{link}");
    }
    assert!(
        f.log.contains("failsafe: holding position because the autopilot's heartbeats stopped"),
        "{link}: {}",
        f.log
    );
    assert_eq!(f.status.code(), Some(1), "{link}: a flight that ended in its failsafe is a failure: {}", f.log);
}

#[test]
fn an_independent_autopilot_sees_heartbeats_a_stream_before_offboard_arming_and_a_hold_when_it_falls_silent() {
    // The venv is made while another flight has the machine.
    let py = python();
    let _alone = alone();
    let flown = against_the_peer(py, "mavlink-peer", "udp");
    assert_offboard("udp", &flown);
    // At the configured rate while flying (the peer's 3 to 6 s).
    let flying = flown.seen.setpoints.iter().filter(|s| s.t >= 3.0 && s.t < 6.0).count();
    assert!((114..=126).contains(&flying), "{flying} setpoints in 3 s at --setpoint-rate 40");
}

/// The same conventions over the other two links an autopilot is reached by: TCP (the agent
/// connects, `tcpout:`) and a serial line (a pseudo-terminal pair the peer bridges, 921600 baud).
#[test]
fn an_autopilot_over_tcp_or_a_serial_line_is_flown_the_same_way() {
    let py = python();
    let _alone = alone();
    let tcp = std::thread::spawn(move || against_the_peer(py, "mavlink-peer-tcp", "tcp"));
    let serial = against_the_peer(py, "mavlink-peer-serial", "serial");
    let tcp = tcp.join().unwrap();
    for (link, flown) in [("tcp", &tcp), ("serial", &serial)] {
        assert_offboard(link, flown);
        // At the configured rate while flying, within what two flights side by side allow.
        let flying = flown.seen.setpoints.iter().filter(|s| s.t >= 3.0 && s.t < 6.0).count();
        assert!((100..=130).contains(&flying), "{link}: {flying} setpoints in 3 s at --setpoint-rate 40");
    }
}

#[test]
fn the_crossing_flown_over_mavlink_on_world_sims_vehicles_under_tls_arrives_within_centimetres() {
    let _alone = alone();
    let dir = scratch("mavlink-crossing");
    let out = dir.join("run");
    let config = common::short_config(&dir);
    let o = launcher(
        &["--uavs", "3", config.to_str().unwrap(), "--vehicles", "mavlink", "--secure", "--out", out.to_str().unwrap()],
        Duration::from_secs(120),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let text = std::fs::read_to_string(out.join("metrics.json")).unwrap_or_else(|e| panic!("{e}: {stderr}"));
    let m: results::Metrics = serde_json::from_str(&text).unwrap();
    assert_eq!(m.setup.vehicles, results::Vehicles::Mavlink);
    // The agents' radio through the launcher's router, in mutual TLS under its access control.
    assert_eq!(m.setup.transport, results::Transport::Tls);
    assert_eq!((m.collisions.uav_uav, m.collisions.uav_obstacle, m.collisions.uav_ground), (0, 0, 0), "{stdout}");
    let r_safe = app::cli::load_mission(&config).unwrap().config.params.r_safe;
    assert!(m.min_separation_m.unwrap() >= r_safe, "{stdout}");
    // Real time, so not bit for bit: within 5 cm and 10 cm/s of every goal (README).
    for a in &m.arrivals {
        assert!(a.max_position_error_m < 0.05 && a.max_velocity_error_mps < 0.10, "{a:?}\n{stdout}");
    }
    assert_eq!(m.links.len(), 3);
    for l in &m.links {
        assert!(l.offboard_at_s.is_some_and(|t| t < 0.0), "in OFFBOARD before mission time 0: {l:?}");
        assert_eq!(l.offboard_lost, 0);
        assert!((45.0..=55.0).contains(&l.rate_hz), "{l:?}");
    }
    assert!(o.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("vehicles flown over MAVLink"), "{stdout}");
    // The recording as in lockstep: one frame per sensing instant of the 22 s (10 Hz).
    let rec = app::recording::read(&out.join("run.mcap")).unwrap();
    assert!((215..=225).contains(&rec.frames.len()), "{} frames", rec.frames.len());
    for id in 1..=3 {
        let log = std::fs::read_to_string(out.join(format!("agent-{id}.log"))).unwrap();
        assert!(log.contains("the autopilot accepted arm"), "{log}");
        // Each heard both others over Zenoh: world-sim carried nothing.
        let heard = log.split(" heard from neighbours").next().and_then(|s| s.rsplit(", ").next());
        assert!(heard.and_then(|h| h.parse::<u64>().ok()).is_some_and(|h| h > 20), "{log}");
    }
}

/// Agents 1 and 2 on a two-peer Zenoh clique, each with its own epoch and config, no autopilot.
fn pair(dir: &Path, configs: [&Path; 2], epochs: [f64; 2]) -> [(Option<i32>, String); 2] {
    let port = free_port();
    let spawn = |i: usize, zenoh: Vec<String>| {
        Guard::spawn(
            Command::new(env!("CARGO_BIN_EXE_agent"))
                .args(["--id", &(i + 1).to_string()])
                .arg(configs[i])
                .args(["--vehicle", &format!("mavlink:udpin:127.0.0.1:{}", free_udp_port())])
                .args(["--epoch", &format!("{:.6}", epochs[i]), "-m", "peer", "--no-multicast-scouting"])
                .args(zenoh)
                .stdout(Stdio::null())
                .stderr(std::fs::File::create(dir.join(format!("agent-{}.log", i + 1))).unwrap()),
        )
    };
    let mut a = spawn(0, vec!["-l".into(), format!("tcp/127.0.0.1:{port}")]);
    let mut b = spawn(1, vec!["-e".into(), format!("tcp/127.0.0.1:{port}")]);
    let codes = [a.wait(Duration::from_secs(30)).code(), b.wait(Duration::from_secs(30)).code()];
    let log = |i: usize| std::fs::read_to_string(dir.join(format!("agent-{}.log", i + 1))).unwrap();
    [(codes[0], log(0)), (codes[1], log(1))]
}

#[test]
fn agents_refuse_to_fly_beside_a_neighbour_whose_clock_or_mission_differs() {
    // Not alone: a second off, or another mission, is refused however loaded the machine is.
    let dir = scratch("mavlink-refusals");
    let config = dir.join("two.toml");
    std::fs::write(&config, two()).unwrap();
    // Agent 2's mission time runs a second behind agent 1's.
    let e = epoch_in(4.0);
    for (i, (code, log)) in pair(&dir, [&config, &config], [e, e + 1.0]).iter().enumerate() {
        assert_eq!(*code, Some(2), "agent {}: {log}", i + 1);
        assert!(log.contains("s off this clock, beyond --clock-tolerance 0.1 s: refusing to fly"), "{log}");
        assert!(!log.contains("mission over"), "{log}");
    }
    // Agent 2 loaded another v_max.
    let other = dir.join("other.toml");
    std::fs::write(&other, format!("{}\n[params]\nv_max = 5.0\n", two())).unwrap();
    let e = epoch_in(4.0);
    for (i, (code, log)) in pair(&dir, [&config, &other], [e, e]).iter().enumerate() {
        assert_eq!(*code, Some(2), "agent {}: {log}", i + 1);
        assert!(log.contains("flies another mission") && log.contains("params.v_max"), "{log}");
    }
}

#[test]
fn a_dead_agents_vehicle_holds_and_is_gone_round_and_a_lost_router_is_a_failsafe() {
    let _alone = alone();
    let dir = scratch("mavlink-dead");
    let config = dir.join("trail.toml");
    std::fs::write(&config, trail()).unwrap();
    let out = dir.join("run");
    let (base, zenoh) = (free_udp_port(), free_port());
    let mut router = Guard::spawn(
        Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args(["router", "-l", &format!("tcp/127.0.0.1:{zenoh}"), "--no-multicast-scouting"])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join("router.log")).unwrap()),
    );
    let epoch = epoch_in(4.0);
    let e = format!("{epoch:.6}");
    let mut world = Guard::spawn(
        Command::new(env!("CARGO_BIN_EXE_world-sim"))
            .arg(&config)
            .args(["--uavs", "2", "--mavlink", &base.to_string(), "--epoch", &e, "--progress", "--no-record"])
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(dir.join("world-sim.log")).unwrap()),
    );
    let agent = |id: u32| {
        Guard::spawn(
            Command::new(env!("CARGO_BIN_EXE_agent"))
                .args(["--id", &id.to_string()])
                .arg(&config)
                .args(["--vehicle", &format!("mavlink:udpin:127.0.0.1:{}", u32::from(base) + id - 1)])
                .args(["--epoch", &e, "--no-multicast-scouting", "-e", &format!("tcp/127.0.0.1:{zenoh}")])
                .stdout(Stdio::null())
                .stderr(std::fs::File::create(dir.join(format!("agent-{id}.log"))).unwrap()),
        )
    };
    let (mut a1, mut a2) = (agent(1), agent(2));
    // Mid-flight, at about 3 m/s, 8 m ahead of UAV 2; later the network itself goes.
    let mut rest = common::wait_for_time(&mut world, 6.0);
    a1.kill();
    let mut line = String::new();
    while std::io::BufRead::read_line(&mut rest, &mut line).unwrap() > 0 {
        let p: results::Progress = serde_json::from_str(&line).unwrap();
        line.clear();
        if p.t >= 12.0 {
            break;
        }
    }
    router.kill();
    std::thread::spawn(move || std::io::copy(&mut rest, &mut std::io::sink()));
    let status = world.wait(Duration::from_secs(60));
    let code = a2.wait(Duration::from_secs(10)).code();
    let m: results::Metrics =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let log = std::fs::read_to_string(dir.join("world-sim.log")).unwrap();
    let a2_log = std::fs::read_to_string(dir.join("agent-2.log")).unwrap();
    // Without the gone neighbour's vehicle as a body, UAV 2 flew into it (0.24 m, a collision).
    assert_eq!(m.collisions.total(), 0, "{log}\n{a2_log}");
    assert!(m.min_separation_m.is_some_and(|d| d >= 1.5), "{:?}\n{a2_log}", m.min_separation_m);
    assert_eq!(m.links.iter().map(|l| l.offboard_lost).collect::<Vec<_>>(), vec![1, 0], "{log}");
    assert!(log.contains("UAV 1: no setpoint for"), "{log}");
    assert_eq!(status.code(), Some(1), "a vehicle that lost its agent fails the run: {log}");
    assert!(a2_log.contains("UAV 1's agent is gone") && a2_log.contains("avoided as a body"), "{a2_log}");
    // The router gone, agent 2 holds its vehicle and says why; its flight is a failure.
    assert!(a2_log.contains("failsafe: holding position because the swarm's network is gone"), "{a2_log}");
    assert_eq!(code, Some(1), "{a2_log}");
}

#[test]
fn mistakes_with_vehicles_over_mavlink_are_named_and_exit_2() {
    let dir = scratch("mavlink-mistakes");
    let config = common::short_config(&dir);
    let cfg = config.to_str().unwrap();
    let run = |bin: &str, args: &[&str]| {
        let err = dir.join("stderr");
        let mut child = Guard::spawn(
            Command::new(bin)
                .args(args)
                .current_dir(common::root())
                .stdout(Stdio::null())
                .stderr(std::fs::File::create(&err).unwrap()),
        );
        let code = child.wait(Duration::from_secs(30)).code();
        (code, std::fs::read_to_string(&err).unwrap())
    };
    let agent = env!("CARGO_BIN_EXE_agent");
    let soon = format!("{:.0}", epoch_in(60.0));
    let cases: Vec<(&str, Vec<&str>, &str)> = vec![
        (agent, vec!["--id", "1", cfg, "--epoch", "1"], "--epoch is for a vehicle over MAVLink"),
        (agent, vec!["--id", "1", cfg, "--vehicle", "px4"], "give `sim` or `mavlink:ADDRESS`"),
        (agent, vec!["--id", "1", cfg, "--vehicle", "mavlink:udp:1.2.3.4:5"], "must start with one of udpin:"),
        (agent, vec!["--id", "1", cfg, "--vehicle", "mavlink:udpin:127.0.0.1:0"], "needs --epoch UNIX_S"),
        (
            agent,
            vec!["--id", "1", cfg, "--vehicle", "mavlink:udpin:127.0.0.1:0", "--epoch", &soon, "--setpoint-rate", "2"],
            "--setpoint-rate 2",
        ),
        (
            agent,
            vec!["--id", "1", cfg, "--vehicle", "mavlink:udpin:127.0.0.1:0", "--epoch", &soon, "--home", "1,2"],
            "--home 1,2: give three finite numbers",
        ),
        (env!("CARGO_BIN_EXE_world-sim"), vec![cfg, "--uavs", "3", "--mavlink", "14540"], "needs --epoch UNIX_S"),
        (
            agent,
            vec!["--id", "1", cfg, "--vehicle", "mavlink:udpin:127.0.0.1:0", "--epoch", "1766300000"],
            "that mission ended",
        ),
        (
            env!("CARGO_BIN_EXE_world-sim"),
            vec![cfg, "--uavs", "3", "--mavlink", "14540", "--epoch", "1766300000000"],
            "days ahead; give Unix seconds",
        ),
        (env!("CARGO_BIN_EXE_launcher"), vec!["router"], "no endpoint to listen on"),
    ];
    for (bin, args, says) in cases {
        let (code, err) = run(bin, &args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?} should say {says:?}: {err}");
    }
}
