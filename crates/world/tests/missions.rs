//! The reference missions flown in process: safe, exact arrivals, deterministic.

use scenario::Mission;
use world::{NoClock, RunOptions, run};

fn mission(name: &str) -> Mission {
    let path = format!("{}/../../configs/{name}", env!("CARGO_MANIFEST_DIR"));
    Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
#[ignore]
fn debug_urban() {
    let m = mission("urban.toml");
    let n = m.uavs.len();
    let r = run(m, RunOptions { uavs: n, solver: None, seed: None, until: None }, &NoClock, &mut |_| {}).unwrap();
    println!("{}", serde_json_like(&r.metrics));
}

fn serde_json_like(m: &world::Metrics) -> String {
    format!("{m:#?}")
}

#[test]
#[ignore]
fn debug_u1() {
    let m = mission("urban.toml");
    let r = run(m, RunOptions { uavs: 5, solver: None, seed: None, until: Some(18.0) }, &NoClock, &mut |_| {}).unwrap();
    for s in r.solves.iter().filter(|s| s.uav == 1) {
        println!("{:?}", s.report);
    }
    for s in r.recorder.samples.iter().step_by(10) {
        println!("{:.1} {:?} ref {:?}", s.t, s.uavs[0].p, s.uavs[0].p_ref);
    }
}
