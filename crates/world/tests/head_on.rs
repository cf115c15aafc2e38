//! Two UAVs head-on on one line, and a crossing: the k family cannot separate them, DRHO with a via point does.

use brain::{NoClock, Solve};
use planner::{PlannerKind, Shape};
use scenario::Mission;
use world::{RunOptions, run};

const HEAD_ON: &str = include_str!("../../../configs/crossing.toml");

#[test]
fn head_on_and_crossing_uavs_keep_their_separation_and_arrive_on_time() {
    let m = Mission::from_toml("head-on.toml", HEAD_ON).unwrap();
    let r = run(m, RunOptions::new(PlannerKind::TauG, 3), &NoClock, &mut |_| {}).unwrap();
    let m = &r.metrics;
    println!("min separation {:?} m, unresolved {}", m.min_separation_m, m.unresolved_conflicts);
    assert_eq!(m.collisions.uav_uav, 0);
    assert!(m.min_separation_m > Some(1.0), "{:?}", m.min_separation_m);
    let a = &m.arrivals[0];
    assert_eq!(a.uavs.len(), 3);
    assert!(a.max_position_error_m < 0.1 && a.max_velocity_error_mps < 0.1, "{a:?}");
    // The via-point shape was needed: the straight lines meet.
    assert!(r.solves.iter().any(|s| matches!(s.solve, Solve::Drho(r) if r.shape == Shape::Via)));
}
