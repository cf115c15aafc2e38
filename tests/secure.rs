//! A secure run: mutual TLS and the router's access control, with the configs `launcher certs`
//! writes. Without a certificate nobody connects; with UAV 2's certificate nobody gets a message
//! onto UAV 3's keys (or world-sim's); and the secure urban run is the plain one, byte for byte.

mod common;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use brain::Broadcast;
use common::*;
use proto::{Body, Envelope, Sender, decode};

/// A Zenoh client config: the file `launcher certs` wrote for UAV `id`, or TLS without a
/// certificate of its own (None), pointed at `port`.
fn client_config(certs: &Path, id: Option<u32>, port: u16) -> zenoh::Config {
    let mut c = match id {
        Some(id) => zenoh::Config::from_file(certs.join(format!("agent-{id}.json5"))).unwrap(),
        None => {
            let mut c = zenoh::Config::default();
            c.insert_json5("mode", r#""client""#).unwrap();
            let ca = certs.join("ca.pem").display().to_string();
            c.insert_json5(
                "transport/link/tls",
                &format!(r#"{{ "root_ca_certificate": {ca:?}, "enable_mtls": true }}"#),
            )
            .unwrap();
            c
        }
    };
    c.insert_json5("connect/endpoints", &format!(r#"["tls/127.0.0.1:{port}"]"#)).unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("transport/unicast/open_timeout", "2000").unwrap();
    c
}

#[test]
fn the_certs_command_explains_bad_input() {
    let dir = scratch("certs-bad");
    let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["certs", dir.to_str().unwrap(), "--uavs", "2", "--host", "not a host!"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--host \"not a host!\""));
    let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["certs", dir.to_str().unwrap(), "--uavs", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_certs_command_writes_a_router_per_site_linked_to_the_sites_before_it() {
    let dir = scratch("certs-sites");
    let certs = dir.join("certs");
    let o = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["certs", certs.to_str().unwrap(), "--uavs", "3", "--site", "1-2@10.9.0.1", "--site", "3@uav3.local"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let json = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(certs.join(name)).unwrap()).unwrap()
    };
    let (r1, r2) = (json("router-1.json5"), json("router-2.json5"));
    assert!(r1.get("connect").is_none(), "the first site links to none: {r1}");
    assert_eq!(r2["connect"]["endpoints"], serde_json::json!(["tls/10.9.0.1:7447"]));
    for (r, other) in [(&r1, "router-2"), (&r2, "router-1")] {
        assert_eq!(r["mode"], "router");
        let subjects = r["access_control"]["subjects"].as_array().unwrap();
        let routers = subjects.iter().find(|s| s["id"] == "routers").unwrap();
        // Only the other router's certificate forwards; the UAVs keep their own rules.
        assert_eq!(routers["cert_common_names"], serde_json::json!([other]));
        assert!(subjects.iter().any(|s| s["cert_common_names"] == serde_json::json!(["uav-3"])));
    }
    let connects = |id: u32| json(&format!("agent-{id}.json5"))["connect"]["endpoints"].clone();
    assert_eq!(connects(1), serde_json::json!(["tls/10.9.0.1:7447"]));
    assert_eq!(connects(3), serde_json::json!(["tls/uav3.local:7447"]));
    // Two sites on one machine: a port of its own for a site's router, used by its agents and by
    // the later sites' links.
    let o = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["certs", certs.to_str().unwrap(), "--uavs", "3", "--force"])
        .args(["--site", "1-2@127.0.0.1:7501", "--site", "3@127.0.0.1:7502"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let (r1, r2) = (json("router-1.json5"), json("router-2.json5"));
    assert_eq!(r1["listen"]["endpoints"], serde_json::json!(["tls/0.0.0.0:7501"]));
    assert_eq!(r2["listen"]["endpoints"], serde_json::json!(["tls/0.0.0.0:7502"]));
    assert_eq!(r2["connect"]["endpoints"], serde_json::json!(["tls/127.0.0.1:7501"]));
    assert_eq!(connects(2), serde_json::json!(["tls/127.0.0.1:7501"]));
    assert_eq!(connects(3), serde_json::json!(["tls/127.0.0.1:7502"]));
    for (args, says) in [
        (vec!["--site", "1-2@a", "--site", "2-3@b"], "UAV 2 is at two sites"),
        (vec!["--site", "1@a"], "UAV 2 is at no site"),
        (vec!["--site", "1-4@a"], "UAV 4 is not one of the 3 UAVs"),
        (vec!["--site", "1-3"], "expected IDS@HOST"),
        (vec!["--site", "1-3@not a host!"], "not a host name"),
        (vec!["--site", "1-3@a:0"], "\"0\" is not a port"),
        (vec!["--site", "1-3@a:70000"], "\"70000\" is not a port"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args(["certs", dir.join("bad").to_str().unwrap(), "--uavs", "3", "--force"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn only_certified_sessions_connect_and_each_uav_puts_only_on_its_own_keys() {
    let dir = scratch("secure");
    let certs = dir.join("certs");
    let port = free_port();
    let o = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["certs", certs.to_str().unwrap(), "--uavs", "5", "--port", &port.to_string()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let key_mode =
        std::os::unix::fs::PermissionsExt::mode(&std::fs::metadata(certs.join("uav-2-key.pem")).unwrap().permissions());
    assert_eq!(key_mode & 0o077, 0, "private keys are the owner's only");
    let id = format!("secure{port}");
    let out = dir.join("mp");
    let mut world = urban_world(
        &id,
        &out,
        &dir,
        &["-c", certs.join("world-sim.json5").to_str().unwrap(), "-l", &format!("tls/127.0.0.1:{port}")],
    );
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    // Readiness: a certified session gets in once the router listens (bounded).
    let spy = rt.block_on(async {
        let t0 = Instant::now();
        loop {
            match zenoh::open(client_config(&certs, Some(2), port)).await {
                Ok(s) => break s,
                Err(e) => assert!(t0.elapsed() < Duration::from_secs(30), "UAV 2's certificate was refused: {e}"),
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    });
    // Without a certificate, or in plain TCP, nobody gets in.
    rt.block_on(async {
        assert!(
            zenoh::open(client_config(&certs, None, port)).await.is_err(),
            "a session without a certificate connected"
        );
        let mut plain = zenoh::Config::default();
        plain.insert_json5("mode", r#""client""#).unwrap();
        plain.insert_json5("connect/endpoints", &format!(r#"["tcp/127.0.0.1:{port}"]"#)).unwrap();
        plain.insert_json5("scouting/multicast/enabled", "false").unwrap();
        plain.insert_json5("transport/unicast/open_timeout", "2000").unwrap();
        assert!(zenoh::open(plain).await.is_err(), "a plain TCP session connected to the TLS router");
    });
    // UAV 2's credentials hear UAV 2's own sense key and the cell keys (where UAV 3's plans go
    // out, as a radio's to any receiver), but not UAV 3's sense key, and cannot speak for UAV 3.
    let heard = std::sync::Arc::new(std::sync::Mutex::new(None::<(f64, Broadcast)>));
    let overheard = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let _subs = rt.block_on(async {
        let keep = heard.clone();
        let cells = spy
            .declare_subscriber(format!("tauswarm/{id}/plan/*/*/*/*"))
            .callback(move |s| {
                let Ok(Envelope { body: Body::Say(b), .. }) = decode(&s.payload().to_bytes()) else { return };
                if b.sender() == 3 {
                    *keep.lock().unwrap() = Some((b.t(), b));
                }
            })
            .await
            .unwrap();
        let count = overheard.clone();
        let other = spy
            .declare_subscriber(format!("tauswarm/{id}/sense/3"))
            .callback(move |_| {
                count.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            })
            .await
            .unwrap();
        (cells, other)
    });
    let config = certs.join("agent-{u}.json5").display().to_string();
    let _agents = urban_agents(&id, &dir, &["-c", &config]);
    let reader = wait_for_time(&mut world, 40.0);
    let (t3, plan3) = heard.lock().unwrap().clone().expect("UAV 2's certificate hears the cell keys");
    let step = (t3 * 10.0).round() as u64;
    assert_eq!(overheard.load(std::sync::atomic::Ordering::SeqCst), 0, "UAV 2's certificate heard UAV 3's sense key");
    let Broadcast::Plan(plan3) = plan3 else { panic!("tau-G broadcasts plans") };
    let at3 = plan3.position;
    rt.block_on(async {
        // Well-formed, newest-numbered, plausibly dated: believed if it got through. Each goes
        // twice, so that a delivered one shows as a duplicate at least.
        let outcome = brain::Outcome { fly: Some(brain::Fly::Plan(plan3)), ..brain::Outcome::default() };
        let forged = Envelope {
            mission: id.clone(),
            sender: Sender::Uav(3),
            seq: u64::MAX - 1,
            t: 40.0,
            body: Body::Done(proto::Done { id: 3, step: step + 1, outcome, keys: proto::CellKeys::default() }),
        };
        for key in ["done/3", "sense/1", "control", "done/3", "sense/1", "control"] {
            spy.put(format!("tauswarm/{id}/{key}"), proto::encode(&forged)).await.unwrap();
        }
        // Garbage on UAV 3's cell keys around it: counted as malformed by whoever got it.
        let range = 40.0;
        for cell in proto::Cell::around(at3, range, range) {
            let key = proto::Keys::new(&id).unwrap().plan(cell, 3);
            spy.put(key, b"forged".to_vec()).await.unwrap();
        }
        let _ = spy.close().await;
    });
    // A second agent for UAV 4, on UAV 4's certificate, learns that UAV 4 has one (the access
    // control lets an agent ask after its own UAV) and leaves before it says anything.
    let log = dir.join("agent-4-again.log");
    let mut again = Guard::spawn(
        Command::new(env!("CARGO_BIN_EXE_agent"))
            .args(["--id", "4", "configs/urban.toml", "--mission-id", &id, "-c", &config.replace("{u}", "4")])
            .current_dir(root())
            .stdout(std::process::Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap()),
    );
    assert_eq!(again.wait(Duration::from_secs(30)).code(), Some(2), "{}", std::fs::read_to_string(&log).unwrap());
    assert!(std::fs::read_to_string(&log).unwrap().contains("already has a live agent"));
    let status = finish(&mut world, reader, Duration::from_secs(240));
    assert_eq!(status.code(), Some(0), "{}", std::fs::read_to_string(dir.join("world-sim.log")).unwrap());
    let ip = dir.join("ip");
    let o = launcher(
        &["--uavs", "5", "configs/urban.toml", "--in-process", "--out", ip.to_str().unwrap()],
        Duration::from_secs(300),
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let mp = app::store::read_metrics(&out.join("metrics.json")).unwrap();
    // Not even refused: the router never delivered the forgeries to anyone.
    assert_eq!(mp.messages.rejected, brain::Rejected::default(), "{:?}", mp.messages);
    assert_eq!(comparable(metrics(&out)), comparable(metrics(&ip)));
    assert_eq!(std::fs::read(out.join("track.csv")).unwrap(), std::fs::read(ip.join("track.csv")).unwrap());
}

#[test]
fn launcher_secure_flies_the_same_mission() {
    let dir = scratch("launcher-secure");
    let cfg = short_config(&dir);
    let (sec, ip) = (dir.join("sec"), dir.join("ip"));
    let o = launcher(
        &["--uavs", "3", cfg.to_str().unwrap(), "--secure", "--out", sec.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(sec.join("certs/world-sim.json5").exists() && sec.join("certs/uav-3.pem").exists());
    // The launcher waits for world-sim's word that it listens, never knocks in plain TCP.
    let log = std::fs::read_to_string(sec.join("world-sim.log")).unwrap();
    assert!(log.contains("(TLS), multicast scouting off") && !log.contains("handshake"), "{log}");
    // The run says it was secure, in its summary and its metrics.
    assert!(String::from_utf8_lossy(&o.stdout).contains("lockstep, over Zenoh in mutual TLS"));
    assert_eq!(metrics(&sec)["setup"]["transport"], "tls");
    let o = launcher(
        &["--uavs", "3", cfg.to_str().unwrap(), "--in-process", "--out", ip.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(comparable(metrics(&sec)), comparable(metrics(&ip)));
    assert_eq!(std::fs::read(sec.join("track.csv")).unwrap(), std::fs::read(ip.join("track.csv")).unwrap());
}
