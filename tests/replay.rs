//! Replayed and forged messages mid-mission change nothing: every one is refused and counted.
//!
//! A Zenoh client of world-sim's router keeps the first message it sees on every key of a
//! lockstep urban run (`sense/*`, `done/*`, the plans' cells), publishes each again 20 times with
//! blocking puts once the mission is 40 s in, and adds forgeries: UAV 3's outcome on UAV 2's key, one of another mission, one dated far
//! ahead, and a UAV's message on world-sim's key to an agent. The run must be byte-identical to the in-process one (the same as a run
//! without the replay: `multiprocess.rs`), and its metrics must count the refusals.

mod common;

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::*;
use proto::{Envelope, decode, encode};

/// A client session on the router at `port`, retried while world-sim starts (bounded).
async fn client(port: u16) -> zenoh::Session {
    let t0 = Instant::now();
    loop {
        let mut c = zenoh::Config::default();
        c.insert_json5("mode", r#""client""#).unwrap();
        c.insert_json5("connect/endpoints", &format!(r#"["tcp/127.0.0.1:{port}"]"#)).unwrap();
        c.insert_json5("scouting/multicast/enabled", "false").unwrap();
        match zenoh::open(c).await {
            Ok(s) => return s,
            Err(e) => {
                assert!(t0.elapsed() < Duration::from_secs(30), "no router on {port}: {e}");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
}

/// `envelope` altered by `change`, encoded again.
fn forged(envelope: &Envelope, change: impl FnOnce(&mut Envelope)) -> Vec<u8> {
    let mut e = envelope.clone();
    change(&mut e);
    encode(&e)
}

#[test]
fn replayed_and_forged_messages_are_refused_and_change_nothing() {
    let dir = scratch("replay");
    let port = free_port();
    let id = format!("replay{port}");
    let out = dir.join("mp");
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let mut world = urban_world(&id, &out, &dir, &["-l", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting"]);
    // Listen before any agent speaks, keeping the first payload on every key.
    let first: Arc<Mutex<BTreeMap<String, Vec<u8>>>> = Arc::default();
    let (session, _subscriber) = rt.block_on(async {
        let s = client(port).await;
        let keep = first.clone();
        let sub = s
            .declare_subscriber(format!("tauswarm/{id}/**"))
            .callback(move |sample| {
                let key = sample.key_expr().to_string();
                keep.lock().unwrap().entry(key).or_insert_with(|| sample.payload().to_bytes().into_owned());
            })
            .await
            .unwrap();
        (s, sub)
    });
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let _agents = urban_agents(&id, &dir, &["-e", &endpoint, "--no-multicast-scouting"]);
    // 40 s into the mission (bounded), replay and forge.
    let reader = wait_for_time(&mut world, 40.0);
    let captured = first.lock().unwrap().clone();
    assert!(captured.len() > 10, "the plans' cell keys besides the lockstep's ten: {:?}", captured.keys());
    let done3 = decode(&captured[&format!("tauswarm/{id}/done/3")]).unwrap();
    let done2 = decode(&captured[&format!("tauswarm/{id}/done/2")]).unwrap();
    for k in ["sense", "done"] {
        assert!((1..=5).all(|u| captured.contains_key(&format!("tauswarm/{id}/{k}/{u}"))), "{k}: {captured:?}");
    }
    rt.block_on(async {
        // Blocking, as the programs put: under load Zenoh's default drops puts, and the forgeries
        // below, queued behind the replays, were lost once on CI.
        let block = zenoh::qos::CongestionControl::Block;
        // Every key: the lockstep's and the plans' cell keys. World-sim's router forwards the
        // cell keys to the agents, and a push into a full queue waits on its pushing thread:
        // world-sim's links are written by a thread of their own so that the wait ends
        // (`app::cli::ROUTER_RUNTIME`); on the one thread this flood closed every agent's link.
        for _ in 0..20 {
            for (key, payload) in &captured {
                session.put(key, payload.clone()).congestion_control(block).await.unwrap();
            }
        }
        // UAV 3's message on UAV 2's key and on UAV 4's sense key, with a sequence number above
        // anything real; UAV 3's of another mission; UAV 2's dated far ahead.
        let forgeries = [
            (format!("tauswarm/{id}/done/2"), forged(&done3, |e| e.seq = u64::MAX)),
            (format!("tauswarm/{id}/sense/4"), forged(&done3, |e| e.seq = u64::MAX)),
            (format!("tauswarm/{id}/done/3"), forged(&done3, |e| e.mission = "elsewhere".into())),
            (format!("tauswarm/{id}/done/2"), forged(&done2, |e| (e.seq, e.t) = (u64::MAX, 1e6))),
        ];
        for (key, payload) in forgeries {
            session.put(key, payload).congestion_control(block).await.unwrap();
        }
    });
    let status = finish(&mut world, reader, Duration::from_secs(240));
    rt.block_on(async {
        let _ = session.close().await;
    });
    let log = std::fs::read_to_string(dir.join("world-sim.log")).unwrap();
    assert_eq!(status.code(), Some(0), "{log}");
    // Each sender and reason is logged once, not once per message.
    let said =
        |l: &&str| l.contains("dropped a message from UAV 2") && l.contains(&format!("key=tauswarm/{id}/done/2"));
    assert_eq!(log.lines().filter(said).filter(|l| l.contains(": stale")).count(), 1, "{log}");
    assert_eq!(log.lines().filter(said).filter(|l| l.contains("in the future")).count(), 1, "{log}");
    let agent4 = std::fs::read_to_string(dir.join("agent-4.log")).unwrap();
    assert!(
        agent4.lines().any(|l| l.contains("from UAV 3")
            && l.contains(&format!("key=tauswarm/{id}/sense/4"))
            && l.contains("mismatched")),
        "{agent4}"
    );
    let ip = dir.join("ip");
    let o = launcher(
        &["--uavs", "5", "configs/urban.toml", "--in-process", "--out", ip.to_str().unwrap()],
        Duration::from_secs(300),
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let (mp, ip_metrics) = (
        app::store::read_metrics(&out.join("metrics.json")).unwrap(),
        app::store::read_metrics(&ip.join("metrics.json")).unwrap(),
    );
    let r = mp.messages.rejected;
    // World-sim refused the done/* replays, the agents the sense/* ones.
    assert!(r.stale >= 20 * 10, "{r:?}");
    assert!(r.mismatched >= 3 && r.future >= 1, "every forgery refused: {r:?}");
    assert_eq!(ip_metrics.messages.rejected, brain::Rejected::default(), "no network, no refusals");
    let without = |mut v: serde_json::Value| {
        v["messages"].as_object_mut().unwrap().remove("rejected");
        comparable(v)
    };
    assert_eq!(without(metrics(&out)), without(metrics(&ip)));
    assert_eq!(std::fs::read(out.join("track.csv")).unwrap(), std::fs::read(ip.join("track.csv")).unwrap());
}
