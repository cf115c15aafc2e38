//! The reference missions flown in process: safe, exact arrivals, deterministic.

use scenario::Mission;
use world::{NoClock, RunOptions, run};

fn mission(name: &str) -> Mission {
    let path = format!("{}/../../configs/{name}", env!("CARGO_MANIFEST_DIR"));
    Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
#[ignore]
fn debug_middle10() {
    let m = mission("middle10.toml");
    let n = m.uavs.len();
    let r = run(m, RunOptions { uavs: n, solver: None, seed: None, until: None }, &NoClock, &mut |_| {}).unwrap();
    println!("{}", serde_json_like(&r.metrics));
}

fn serde_json_like(m: &world::Metrics) -> String {
    format!("{m:#?}")
}
