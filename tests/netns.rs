//! Separate hosts for real: world-sim in one network namespace, the agents in two others, joined
//! by veth pairs on a private test range, running the README's secure separate-machine commands
//! (`launcher certs`, `world-sim -c`, `agent -c`), in lockstep and in real time.
//!
//! Needs root (`ip netns`), as the project's machines give; the kernel has no netem, so the
//! links are ideal and the test is about addresses, certificates and routing, not delay.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;

fn ip(args: &[&str]) {
    let o = Command::new("ip").args(args).output().expect("the ip command (iproute2)");
    assert!(o.status.success(), "ip {}: {}", args.join(" "), String::from_utf8_lossy(&o.stderr));
}

/// Three namespaces: `w` (world-sim, 10.201.1.1 and 10.201.2.1), `a` (10.201.1.2) and `b`
/// (10.201.2.2), each joined to `w` by a veth pair; deleted on drop.
struct Hosts {
    names: [String; 3],
}

impl Hosts {
    fn new(tag: &str) -> Hosts {
        let n = std::process::id() % 100_000;
        let names = [format!("ts{tag}w{n}"), format!("ts{tag}a{n}"), format!("ts{tag}b{n}")];
        let hosts = Hosts { names };
        let [w, a, b] = &hosts.names;
        for ns in &hosts.names {
            ip(&["netns", "add", ns]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        for (peer, net, k) in [(a, "10.201.1", "a"), (b, "10.201.2", "b")] {
            let (here, there) = (format!("v{tag}{k}w{n}"), format!("v{tag}w{k}{n}"));
            ip(&["link", "add", &here, "netns", w, "type", "veth", "peer", "name", &there, "netns", peer]);
            ip(&["-n", w, "addr", "add", &format!("{net}.1/24"), "dev", &here]);
            ip(&["-n", peer, "addr", "add", &format!("{net}.2/24"), "dev", &there]);
            ip(&["-n", w, "link", "set", &here, "up"]);
            ip(&["-n", peer, "link", "set", &there, "up"]);
        }
        hosts
    }

    /// Host w forwards between a and b, as a routed network would: a and b reach each other.
    fn routed(&self) {
        let [w, a, b] = &self.names;
        let o =
            Command::new("ip").args(["netns", "exec", w, "sysctl", "-qw", "net.ipv4.ip_forward=1"]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        ip(&["-n", a, "route", "add", "default", "via", "10.201.1.1"]);
        ip(&["-n", b, "route", "add", "default", "via", "10.201.2.1"]);
    }

    /// `program args` inside namespace `ns` (0: world, 1: a, 2: b).
    fn command(&self, ns: usize, program: &str) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.names[ns], program]);
        c
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in &self.names {
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
        }
    }
}

/// Agent `id` on host `ns` flying mission `cfg` as "demo" over TLS with its config in `certs`,
/// logging to `dir/agent-<id>.log`; `extra` are its further flags.
fn agent(hosts: &Hosts, ns: usize, id: u32, (dir, cfg, certs): (&Path, &str, &Path), extra: &[&str]) -> Guard {
    let config = certs.join(format!("agent-{id}.json5"));
    Guard::spawn(
        hosts
            .command(ns, env!("CARGO_BIN_EXE_agent"))
            .args(["--id", &id.to_string(), cfg, "--mission-id", "demo"])
            .args(["-c", config.to_str().unwrap()])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join(format!("agent-{id}.log"))).unwrap()),
    )
}

/// `launcher certs` for `uavs` UAVs and a router reached as 10.201.1.1 and 10.201.2.1, in
/// `dir/certs`.
fn certs(dir: &Path, uavs: u32) -> PathBuf {
    certs_with(dir, uavs, &[])
}

/// The same with `extra` arguments (`--site`).
fn certs_with(dir: &Path, uavs: u32, extra: &[&str]) -> PathBuf {
    let certs = dir.join("certs");
    let o = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["certs", certs.to_str().unwrap(), "--uavs", &uavs.to_string()])
        .args(["--host", "10.201.1.1", "--host", "10.201.2.1"])
        .args(extra)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    certs
}

/// `launcher router -c config` in namespace `ns`, once it says it listens (bounded).
fn router(hosts: &Hosts, ns: usize, config: &str, log: &Path) -> Guard {
    let mut router = Guard::spawn(
        hosts
            .command(ns, env!("CARGO_BIN_EXE_launcher"))
            .args(["router", "-c", config])
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(log).unwrap()),
    );
    let stdout = router.0.as_mut().unwrap().stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut r = std::io::BufReader::new(stdout);
        let mut l = String::new();
        let _ = std::io::BufRead::read_line(&mut r, &mut l);
        let _ = tx.send(l);
    });
    let line = rx.recv_timeout(Duration::from_secs(30)).expect("the router says it listens");
    assert!(line.starts_with("listening on tls/"), "{line}");
    router
}

/// Two UAVs head-on over MAVLink on world-sim's vehicles (host w), their agents on hosts a and
/// b, each connecting where its config in `certs` says (with `--site`, its own host's router;
/// without, the router on host w, agent 2 by its second address); their metrics and logs.
fn fly_head_on(dir: &Path, hosts: &Hosts, certs: &Path) -> (results::Metrics, [String; 2]) {
    let cfg = short_config(dir);
    let cfg = cfg.to_str().unwrap();
    let log = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
    let base = 24600 + (std::process::id() % 1000) as u16 * 2;
    let epoch = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64() + 5.0;
    let e = format!("{epoch:.6}");
    let out = dir.join("run");
    let mut world = Guard::spawn(
        hosts
            .command(0, env!("CARGO_BIN_EXE_world-sim"))
            .args([cfg, "--uavs", "2", "--out", out.to_str().unwrap(), "--no-record"])
            .args(["--mavlink", &base.to_string(), "--epoch", &e])
            .args(["--mavlink-host", "10.201.1.2", "--mavlink-host", "10.201.2.2"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log("world-sim.log")),
    );
    let vehicle = |id: u32| format!("mavlink:udpin:0.0.0.0:{}", u32::from(base) + id - 1);
    let (v1, v2) = (vehicle(1), vehicle(2));
    let mut extra2 = vec!["--epoch", &e, "--vehicle", &v2];
    if !certs.join("router-1.json5").exists() {
        extra2.extend(["-e", "tls/10.201.2.1:7447"]);
    }
    let mut agents = [
        agent(hosts, 1, 1, (dir, cfg, certs), &["--epoch", &e, "--vehicle", &v1]),
        agent(hosts, 2, 2, (dir, cfg, certs), &extra2),
    ];
    let status = world.wait(Duration::from_secs(90));
    let text = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap_or_default();
    let codes: Vec<Option<i32>> = agents.iter_mut().map(|a| a.wait(Duration::from_secs(30)).code()).collect();
    assert_eq!(status.code(), Some(0), "{}\n{}\n{}", text("world-sim.log"), text("agent-1.log"), text("agent-2.log"));
    let logs = [text("agent-1.log"), text("agent-2.log")];
    for (id, log) in logs.iter().enumerate() {
        assert_eq!(codes[id], Some(0), "{log}");
    }
    (app::store::read_metrics(&out.join("metrics.json")).unwrap(), logs)
}

/// What both flights over MAVLink must show: no contact, the head-on dodged, each agent on TLS
/// and hearing the other (more than 20 plans).
fn assert_heard_each_other(m: &results::Metrics, logs: &[String; 2]) {
    assert_eq!(m.collisions.total(), 0, "{:?}", m.collisions);
    assert!(m.min_separation_m.is_some_and(|d| d >= 1.5), "head-on, they dodged: {:?}", m.min_separation_m);
    for log in logs {
        assert!(log.contains("(TLS)"), "{log}");
        let heard = log.split(" heard from neighbours").next().and_then(|s| s.rsplit(", ").next());
        assert!(heard.and_then(|h| h.parse::<u64>().ok()).is_some_and(|h| h > 20), "{log}");
    }
}

/// The crossing mission flown across the three hosts; its results folder.
fn fly(tag: &str, clock: &[&str]) -> PathBuf {
    let dir = scratch(&format!("netns-{tag}"));
    let cfg = short_config(&dir);
    let cfg = cfg.to_str().unwrap();
    let certs = certs(&dir, 3);
    let hosts = Hosts::new(tag);
    let out = dir.join("run");
    let config = |name: &str| certs.join(name).display().to_string();
    let log = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
    let mut world = Guard::spawn(
        hosts
            .command(0, env!("CARGO_BIN_EXE_world-sim"))
            .args([cfg, "--uavs", "3", "--mission-id", "demo", "--out", out.to_str().unwrap()])
            .args(["-c", &config("world-sim.json5")])
            .args(clock)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log("world-sim.log")),
    );
    // Agents 1 and 2 on host a (their configs connect to 10.201.1.1), agent 3 on host b.
    let at = (dir.as_path(), cfg, certs.as_path());
    let mut agents = [
        agent(&hosts, 1, 1, at, &[]),
        agent(&hosts, 1, 2, at, &[]),
        agent(&hosts, 2, 3, at, &["-e", "tls/10.201.2.1:7447"]),
    ];
    let status = world.wait(Duration::from_secs(120));
    let text = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap_or_default();
    assert_eq!(status.code(), Some(0), "{}\n{}", text("world-sim.log"), text("agent-3.log"));
    for a in &mut agents {
        assert_eq!(a.wait(Duration::from_secs(30)).code(), Some(0));
    }
    drop(hosts);
    out
}

fn in_process(dir: &Path) -> PathBuf {
    let cfg = short_config(dir);
    let ip = dir.join("ip");
    let o = launcher(
        &["--uavs", "3", cfg.to_str().unwrap(), "--in-process", "--out", ip.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(o.status.code(), Some(0));
    ip
}

#[test]
fn three_hosts_in_lockstep_fly_what_one_process_flies() {
    let out = fly("l", &[]);
    let ip = in_process(out.parent().unwrap());
    assert_eq!(comparable(metrics(&out)), comparable(metrics(&ip)));
    assert_eq!(std::fs::read(out.join("track.csv")).unwrap(), std::fs::read(ip.join("track.csv")).unwrap());
}

#[test]
fn three_hosts_in_real_time_fly_safely() {
    let out = fly("r", &["--clock", "realtime", "--speed", "4"]);
    let m = app::store::read_metrics(&out.join("metrics.json")).unwrap();
    assert_eq!(m.collisions.total(), 0, "{:?}", m.collisions);
    assert!(m.failed_agents.is_empty(), "{:?}", m.failed_agents);
    assert!(m.min_separation_m.is_some_and(|d| d >= 1.5), "{:?}", m.min_separation_m);
}

/// Two UAVs head-on, their agents on hosts a and b flying world-sim's simulated autopilots over
/// MAVLink (UDP across the veth pairs), hearing each other only through a router on host w
/// (`launcher router` with `launcher certs`' router.json5: mutual TLS, access control). world-sim
/// is on host w too, but only as the vehicles: it carries nothing between the agents.
#[test]
fn agents_on_two_hosts_fly_over_mavlink_and_hear_each_other_through_a_tls_router() {
    let dir = scratch("netns-mavlink");
    let certs = certs(&dir, 2);
    let hosts = Hosts::new("m");
    let mut router = router(&hosts, 0, &certs.join("router.json5").display().to_string(), &dir.join("router.log"));
    let (m, logs) = fly_head_on(&dir, &hosts, &certs);
    assert_heard_each_other(&m, &logs);
    router.kill();
    drop(hosts);
}

/// The same two agents on two sites, each with a router of its own (`launcher certs --site`):
/// agent 1 and router 1 on host a, agent 2 and router 2 on host b, host w forwarding between
/// them as a routed network does. Router 2 links to router 1 in mutual TLS; each router holds its
/// own agents to their keys and lets the other router's certificate forward.
#[test]
fn agents_on_two_sites_hear_each_other_through_their_own_routers_linked_in_tls() {
    let dir = scratch("netns-sites");
    let certs = certs_with(&dir, 2, &["--site", "1@10.201.1.2", "--site", "2@10.201.2.2"]);
    let hosts = Hosts::new("s");
    hosts.routed();
    let config = |name: &str| certs.join(name).display().to_string();
    let mut r1 = router(&hosts, 1, &config("router-1.json5"), &dir.join("router-1.log"));
    let mut r2 = router(&hosts, 2, &config("router-2.json5"), &dir.join("router-2.log"));
    let (m, logs) = fly_head_on(&dir, &hosts, &certs);
    assert_heard_each_other(&m, &logs);
    // Each agent's config names its own site's router.
    for (id, host) in [(1, "10.201.1.2"), (2, "10.201.2.2")] {
        let c = std::fs::read_to_string(certs.join(format!("agent-{id}.json5"))).unwrap();
        assert!(c.contains(&format!("tls/{host}:7447")), "{c}");
    }
    r1.kill();
    r2.kill();
    drop(hosts);
}
