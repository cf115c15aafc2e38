//! Plan-to-neighbour latency on loopback (a benchmark, not a check): a plan-sized message from one
//! client session through a router session to another, and back, over TCP on 127.0.0.1.
//!
//! `cargo test --release --test latency -- --ignored --nocapture`

mod common;

use std::time::{Duration, Instant};

use brain::{Fly, Outcome};
use planner::PlanMessage;
use proto::{Body, Done, Sender, Stamp};
use taug::TrajectoryParams;

fn config(mode: &str, port: u16, listen: bool) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", &format!("{mode:?}")).unwrap();
    let key = if listen { "listen/endpoints" } else { "connect/endpoints" };
    c.insert_json5(key, &format!(r#"["tcp/127.0.0.1:{port}"]"#)).unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c
}

#[test]
#[ignore]
fn plan_to_neighbour_latency() {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    rt.block_on(async {
        let port = common::free_port();
        let _router = zenoh::open(config("router", port, true)).await.unwrap();
        let a = zenoh::open(config("client", port, false)).await.unwrap();
        let b = zenoh::open(config("client", port, false)).await.unwrap();
        let seg = TrajectoryParams { t_start: 1.0, duration: 10.0, p0: [1.0; 3], v0: [0.0; 3], p_goal: [9.0; 3], v_goal: [1.0; 3], k: [0.3; 3] };
        let plan = PlanMessage { id: 1, version: 1, t: 0.0, position: [0.0; 3], segments: vec![seg, seg] };
        // A plan as an agent sends it to world-sim's radio: in its outcome.
        let outcome = Outcome { fly: Some(Fly::Plan(plan)), ..Outcome::default() };
        let payload =
            Stamp::new("urban", Sender::Uav(1), 1).seal(0.0, Body::Done(Done { id: 1, step: 0, outcome, keys: Default::default() }));
        // b echoes a's plans back.
        let pub_b = b.declare_publisher("lat/back").await.unwrap();
        let sub_b = b.declare_subscriber("lat/plan").await.unwrap();
        let sub_a = a.declare_subscriber("lat/back").await.unwrap();
        let pub_a = a.declare_publisher("lat/plan").await.unwrap();
        tokio::spawn(async move {
            while let Ok(s) = sub_b.recv_async().await {
                pub_b.put(s.payload().clone()).await.unwrap();
            }
        });
        tokio::time::sleep(Duration::from_millis(300)).await;
        let mut rtt = Vec::new();
        for i in 0..2200 {
            let t0 = Instant::now();
            pub_a.put(payload.clone()).await.unwrap();
            tokio::time::timeout(Duration::from_secs(2), sub_a.recv_async()).await.unwrap().unwrap();
            if i >= 200 {
                rtt.push(t0.elapsed().as_secs_f64() * 1e3 / 2.0);
            }
        }
        rtt.sort_by(f64::total_cmp);
        let q = |p: f64| rtt[((rtt.len() - 1) as f64 * p) as usize];
        println!("plan message of {} bytes, one way (half round trip) over client -> router -> client: median {:.3} ms, p99 {:.3} ms", payload.len(), q(0.5), q(0.99));
    });
}
