//! `launcher solvers` end to end: the paper's Table 4 on middle10, both solvers, safe.

use std::process::Command;

#[test]
fn table_4_on_middle10() {
    let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["solvers", "configs/middle10.toml", "--json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("launcher runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for solver in ["sqp", "pso"] {
        let s = &v[solver];
        for key in ["solves", "mean_ms", "median_ms", "p99_ms", "mean_cost", "unresolved_conflicts", "collisions"] {
            assert!(s[key].is_number(), "{solver}.{key} in {v}");
        }
        assert!(s["solves"].as_u64().unwrap() >= 10, "{v}");
        assert_eq!(s["collisions"].as_u64(), Some(0), "{v}");
        assert!(s["min_separation_m"].as_f64().unwrap() > 1.0);
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["solvers", "configs/nope.toml"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn solvers_over_seeds_adds_the_spread() {
    let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["solvers", "configs/crossing.toml", "--seeds", "2", "--json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["across_seeds"]["seeds"], serde_json::json!([1, 2]));
    let rows = v["across_seeds"]["rows"].as_array().unwrap();
    assert!(rows.iter().all(|r| r["sides"].as_array().map(Vec::len) == Some(2)), "SQP and PSO in every row");
    let collisions = rows.iter().find(|r| r["metric"] == "collisions").unwrap();
    assert_eq!(collisions["sides"][1]["max"], 0.0, "PSO collides with no seed");
    // The identical problems: every problem of the SQP loop, solved by both.
    let id = &v["identical"];
    let n = id["problems"].as_u64().unwrap();
    assert!(
        n >= v["sqp"]["solves"].as_u64().unwrap(),
        "every solver call of the SQP run (a replan may make several): {id}"
    );
    let counted = ["sqp_better", "pso_better", "ties"].iter().map(|k| id[k].as_u64().unwrap()).sum::<u64>();
    assert_eq!(counted, n, "{id}");
    assert!(id["pso"]["median_ms"].is_number() && id["sqp"]["infeasible"].is_number());
}
