//! The stress suite (configs/stress/): missions built to break the planner, each flown in process
//! by both solvers. Safety must hold everywhere; exactness wherever the config is feasible.

use brain::NoClock;
use planner::{PlannerKind, SolverKind};
use results::{Metrics, MissReason};
use scenario::Mission;
use world::{RunOptions, run};

fn path(name: &str) -> String {
    format!("{}/../../configs/stress/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn load(name: &str) -> Result<Mission, scenario::ConfigError> {
    let p = path(name);
    Mission::from_toml(&p, &std::fs::read_to_string(&p).unwrap())
}

fn fly(m: &Mission, solver: SolverKind) -> Metrics {
    let opts = RunOptions { solver: Some(solver), ..RunOptions::new(PlannerKind::TauG, m.uavs.len()) };
    run(m.clone(), opts, &NoClock, &mut |_| {}).unwrap().metrics
}

/// No collision, no PAZ entered by another UAV or a building, no limit broken, nothing unresolved.
fn assert_safe(name: &str, solver: SolverKind, m: &Mission, x: &Metrics) {
    let p = &m.config.params;
    let at = format!("{name} with {solver:?}");
    assert_eq!(x.collisions.total(), 0, "{at}: {:?}", x.collisions);
    assert!(x.min_separation_m.is_none_or(|d| d >= p.r_safe), "{at}: separation {:?}", x.min_separation_at);
    assert!(x.min_obstacle_distance_m.is_none_or(|d| d >= p.r_safe), "{at}: building {:?}", x.min_obstacle_at);
    for u in &x.per_uav {
        assert!(u.max_speed_mps <= 1.01 * p.v_max, "{at}: UAV {} flew {:.3} m/s", u.uav, u.max_speed_mps);
    }
    assert!(x.unresolved.is_empty(), "{at}: {:?}", x.unresolved);
}

const FEASIBLE: [&str; 6] =
    ["swap8.toml", "forest.toml", "corridor.toml", "fast_target.toml", "barely_feasible.toml", "crossing3d.toml"];

#[test]
fn every_mission_check_accepts_is_flown_safely_and_every_arrival_is_exact() {
    for name in FEASIBLE {
        let m = load(name).unwrap_or_else(|e| panic!("{e}"));
        for solver in [SolverKind::Sqp, SolverKind::Pso] {
            let x = fly(&m, solver);
            println!(
                "{name} {solver:?}: separation {:?}, building {:?}, arrivals {:?}",
                x.min_separation_m,
                x.min_obstacle_distance_m,
                x.arrivals.iter().map(|a| (a.max_position_error_m, a.max_velocity_error_mps)).collect::<Vec<_>>()
            );
            assert_safe(name, solver, &m, &x);
            // Within 0.01 m and 0.01 m/s: the missed list is exactly the arrivals beyond that.
            assert!(x.missed_arrivals.is_empty(), "{name} with {solver:?}: {:?}", x.missed_arrivals);
            assert!(!x.arrivals.is_empty());
        }
    }
}

#[test]
fn the_dense_forest_is_flown_safely_and_every_miss_says_why() {
    let m = load("forest_dense.toml").unwrap();
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let x = fly(&m, solver);
        println!("forest_dense {solver:?}: missed {:?}", x.missed_arrivals);
        assert_safe("forest_dense.toml", solver, &m, &x);
        for miss in &x.missed_arrivals {
            assert_ne!(miss.reason, MissReason::Tracking, "a miss the planner did not decide: {miss:?}");
        }
    }
}

#[test]
fn an_infeasible_deadline_is_rejected_with_the_least_feasible_time() {
    let e = load("infeasible_deadline.toml").unwrap_err();
    assert_eq!((e.field.as_str(), e.line), ("uav[0].task[0].time", Some(16)), "{e}");
    assert!(
        e.message.contains("needs at least 12.000 s") && e.message.contains("earliest feasible time is 12.000 s"),
        "{e}"
    );
}
