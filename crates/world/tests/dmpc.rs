//! The DMPC baseline flies the reference missions in process on the same world (its numbers are
//! what they are: the checks are that it runs to the end, safely, and reports, not that it wins).

use brain::NoClock;
use planner::PlannerKind;
use scenario::Mission;
use world::{RunOptions, run};

fn mission(name: &str) -> Mission {
    let path = format!("{}/../../configs/{name}", env!("CARGO_MANIFEST_DIR"));
    Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
fn dmpc_flies_the_missions_to_the_end() {
    for name in ["crossing.toml", "middle10.toml", "urban.toml"] {
        let m = mission(name);
        let n = m.uavs.len();
        let end = m.end_time;
        let r = run(m, RunOptions::new(PlannerKind::Dmpc, n), &NoClock, &mut |_| {}).unwrap();
        let x = &r.metrics;
        println!(
            "{name}: collisions {:?}, min sep {:?} m, min obstacle {:?} m, arrivals {:?}, formation {:.3} m, replans/uav {:.0}",
            x.collisions,
            x.min_separation_m,
            x.min_obstacle_distance_m,
            x.arrivals
                .iter()
                .map(|a| (
                    a.time_s,
                    (a.mean_position_error_m * 1000.0).round() / 1000.0,
                    (a.mean_velocity_error_mps * 1000.0).round() / 1000.0
                ))
                .collect::<Vec<_>>(),
            x.formation.mean_position_error_m,
            x.replans_per_uav_mean
        );
        assert_eq!(x.planner, PlannerKind::Dmpc);
        assert!((x.sim_time_s - end).abs() < 1e-9);
        // The tuning flies every reference mission without a collision (the swept obstacle check made
        // urban's corner cut go away): a change that breaks this weakens the baseline.
        assert_eq!((x.collisions.uav_uav, x.collisions.uav_obstacle), (0, 0), "{name}: {:?}", x.collisions);
        // One QP per UAV per 0.5 s period.
        assert!((x.replans_per_uav_mean - (end / 0.5).floor()).abs() <= 1.0, "{}", x.replans_per_uav_mean);
    }
}

#[test]
fn the_timed_dmpc_meets_arrival_times_the_untimed_one_misses() {
    // middle10: ten UAVs through one point two seconds apart, then a common arrival at 80 s. The
    // paper's DMPC gets there early and hovers; the timed one tracks a reference that arrives on
    // time, with the goal's velocity.
    let m = mission("middle10.toml");
    let fly = |planner| run(m.clone(), RunOptions::new(planner, 10), &NoClock, &mut |_| {}).unwrap().metrics;
    let timed = fly(PlannerKind::DmpcTimed);
    let untimed = fly(PlannerKind::Dmpc);
    assert_eq!(timed.planner, PlannerKind::DmpcTimed);
    assert_eq!(timed.collisions.total(), 0, "{:?}", timed.collisions);
    assert!(timed.missed_arrivals.is_empty(), "{:?}", timed.missed_arrivals);
    assert!(untimed.missed_arrivals.len() >= 10, "untimed, most arrivals are missed: {:?}", untimed.missed_arrivals);
    // And the report says why: not the vehicle's tracking, the planner's lack of arrival times.
    assert!(
        untimed.missed_arrivals.iter().all(|m| m.reason == results::MissReason::Untimed),
        "{:?}",
        untimed.missed_arrivals
    );
}

#[test]
fn the_timed_dmpc_follows_its_routes_in_light_wind() {
    // urban in compare's light conditions: a sensed velocity of a few cm/s across the first
    // leg once made the route's chain take a minute over its first piece, and UAV 1 flew away
    // from its 40 s goal (158 m off). The chain now starts along the leg.
    let mut m = mission("urban.toml");
    m.config.disturbance = scenario::Disturbance {
        wind_mean: [2.0, 0.0, 0.0],
        gust_std: 1.0,
        position_noise_std: 0.05,
        velocity_noise_std: 0.05,
        obstacle_noise_std: 0.05,
        ..scenario::Disturbance::default()
    };
    let x = run(m, RunOptions::new(PlannerKind::DmpcTimed, 5), &NoClock, &mut |_| {}).unwrap().metrics;
    assert_eq!(x.collisions.total(), 0, "{:?}", x.collisions);
    let worst = x.arrivals.iter().map(|a| a.max_position_error_m).fold(0.0, f64::max);
    assert!(worst < 0.1, "within centimetres in light wind, {worst} m: {:?}", x.missed_arrivals);
}
