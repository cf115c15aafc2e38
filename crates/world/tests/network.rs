//! The reference and stress missions over a bad radio (the `[comm]` channel model): no collision
//! and nobody inside another's PAZ at 30 % loss and 200 ms delay (with jitter and bursts, and at
//! 50 % and 300 ms), every feasible arrival still exact; the radio seeded like everything else.

use brain::NoClock;
use planner::PlannerKind;
use results::{Metrics, MissReason};
use scenario::{Comm, Mission};
use world::{RunOptions, run};

fn mission(path: &str, comm: Comm) -> Mission {
    let path = format!("{}/../../configs/{path}", env!("CARGO_MANIFEST_DIR"));
    let mut m = Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    comm.check().unwrap();
    m.config.comm = comm;
    m
}

fn fly(m: &Mission, planner: PlannerKind) -> Metrics {
    run(m.clone(), RunOptions::new(planner, m.uavs.len()), &NoClock, &mut |_| {}).unwrap().metrics
}

const BAD: Comm = Comm { loss: 0.3, delay: 0.2, jitter: 0.05, burst: Some(2.0), range: None, hand_over: false };
const WORSE: Comm = Comm { loss: 0.5, delay: 0.3, jitter: 0.1, burst: Some(3.0), range: None, hand_over: false };

/// No collision, the PAZ kept, and every arrival exact unless `misses` allows planned misses.
fn assert_safe(name: &str, m: &Mission, x: &Metrics, misses: bool) {
    let r_safe = m.config.params.r_safe;
    println!(
        "{name}: separation {:?}, radio {:?}, unresolved {}, missed {}",
        x.min_separation_m,
        x.radio,
        x.unresolved_conflicts,
        x.missed_arrivals.len()
    );
    assert_eq!(x.collisions.total(), 0, "{name}: {:?}", x.collisions);
    assert!(x.min_separation_m.is_none_or(|d| d >= r_safe), "{name}: {:?}", x.min_separation_at);
    assert!(x.radio.lost > 0 && x.radio.delivered > 0, "{name}: the radio lost nothing: {:?}", x.radio);
    if misses {
        for miss in &x.missed_arrivals {
            assert_ne!(miss.reason, MissReason::Tracking, "{name}: a miss the planner did not decide: {miss:?}");
        }
    } else {
        assert!(x.missed_arrivals.is_empty(), "{name}: {:?}", x.missed_arrivals);
    }
}

#[test]
fn the_reference_missions_fly_safely_and_exactly_over_a_bad_radio() {
    for name in ["urban.toml", "middle10.toml", "intruders.toml"] {
        let m = mission(name, BAD);
        assert_safe(name, &m, &fly(&m, PlannerKind::TauG), false);
    }
    // At half the broadcasts lost, 300 ms late, a UAV may decide to miss: with routes urban's U3
    // takes its first goal 21 mm/s off, a body (a neighbour unheard) in the way in its last
    // second (a planned miss, said as such). Safety is asked as everywhere.
    for name in ["urban.toml", "middle10.toml"] {
        let m = mission(name, WORSE);
        assert_safe(&format!("{name} at 50 %, 300 ms"), &m, &fly(&m, PlannerKind::TauG), true);
    }
}

#[test]
fn the_stress_suite_flies_safely_over_a_bad_radio() {
    let missions = [
        "swap8",
        "forest",
        "corridor",
        "fast_target",
        "barely_feasible",
        "crossing3d",
        "intruder_corridor",
        "intruder_swap",
        "intruder_waypoint",
        "forest_dense",
    ];
    for name in missions {
        let m = mission(&format!("stress/{name}.toml"), BAD);
        // The dense forest misses goals it cannot reach in time; the intruder swap's UAV 1 yields
        // to an intruder in its last second and arrives 29 mm/s off (both said, with the reason).
        assert_safe(name, &m, &fly(&m, PlannerKind::TauG), matches!(name, "forest_dense" | "intruder_swap"));
    }
    let m = mission("stress/swap8.toml", WORSE);
    assert_safe("swap8 at 50 %, 300 ms", &m, &fly(&m, PlannerKind::TauG), false);
}

#[test]
fn the_radio_is_seeded_and_the_ideal_one_loses_nothing() {
    let m = mission("crossing.toml", BAD);
    let (a, b) = (fly(&m, PlannerKind::TauG), fly(&m, PlannerKind::TauG));
    assert_eq!(a.radio, b.radio);
    assert_eq!(a.arrivals, b.arrivals);
    let mut other = m.clone();
    other.config.mission.seed += 1;
    assert_ne!(fly(&other, PlannerKind::TauG).radio, a.radio, "another seed, other losses");
    let ideal = fly(&mission("crossing.toml", Comm::default()), PlannerKind::TauG);
    assert_eq!((ideal.radio.lost, ideal.radio.late), (0, 0));
    assert!(ideal.radio.delivered > 0);
    // DMPC hears through the same radio.
    let dmpc = fly(&m, PlannerKind::Dmpc);
    assert!(dmpc.radio.lost > 0 && dmpc.radio.delivered > 0, "{:?}", dmpc.radio);
}

#[test]
fn the_planners_delay_bound_is_the_missions_never_below_the_simulated_radios() {
    let bound = |comm: Comm, set: Option<f64>| {
        let mut m = mission("crossing.toml", comm);
        m.config.planner.delay_bound = set;
        world::Lockstep::new(m, RunOptions::new(PlannerKind::TauG, 3)).unwrap().delay_bound()
    };
    let none = Comm::default();
    assert_eq!(bound(none, None), 0.0);
    let slow = Comm { loss: 0.0, ..BAD };
    assert_eq!(bound(slow, None), 0.25, "[comm] delay + jitter");
    let lossy = bound(BAD, None);
    assert!((lossy - 0.45).abs() < 1e-12, "and a 0.1 s tick for each loss of a mean run (2): {lossy}");
    assert_eq!(bound(none, Some(0.4)), 0.4, "a real radio's, set in [planner]");
    // A command line's --delay raised past the setting: the radio's own bound wins.
    assert_eq!(bound(WORSE, Some(0.3)), 0.4);
}

#[test]
fn plans_that_cross_on_a_slow_radio_are_dropped_before_they_fly() {
    // Sphere-shell swaps, every UAV through the middle, on 0.3 s + up to 0.1 s: before the delay
    // check, plans crossed in flight and came 1.49 m (30 UAVs, SQP) and 1.02 m (40, PSO) apart.
    let slow = Comm { loss: 0.0, delay: 0.3, jitter: 0.1, burst: None, range: None, hand_over: false };
    for (n, solver) in [(30, planner::SolverKind::Sqp), (40, planner::SolverKind::Pso)] {
        let text = scenario::generate::generate(scenario::generate::Kind::Swap { shell: true }, n, 1).unwrap();
        let mut m = Mission::from_toml("generated.toml", &text).unwrap();
        m.config.comm = slow;
        let options = RunOptions { solver: Some(solver), ..RunOptions::new(PlannerKind::TauG, n) };
        let x = run(m.clone(), options, &NoClock, &mut |_| {}).unwrap().metrics;
        let at = format!("shell of {n}, {solver:?}");
        println!("{at}: separation {:?}, delay check {:?}", x.min_separation_m, x.delay_check);
        assert_eq!(x.collisions.total(), 0, "{at}: {:?}", x.collisions);
        assert!(x.min_separation_m.is_some_and(|d| d >= m.config.params.r_safe), "{at}: {:?}", x.min_separation_at);
        assert!(x.delay_check.waited > 0 && x.delay_check.dropped > 0, "{at}: {:?}", x.delay_check);
        assert!(x.missed_arrivals.is_empty(), "{at}: {:?}", x.missed_arrivals);
    }
}

/// No real radio knows who has just come into range: by default nothing is handed over, and two
/// UAVs flying head-on from three radio ranges apart learn each other's plans from the plan in
/// force sent again every sampling instant, in time to pass at R_safe + margin and arrive
/// exactly; with `hand_over` the radio hands the plans over instead, and each goes out once.
#[test]
fn uavs_coming_into_range_hear_the_plans_in_force_without_the_hand_over() {
    let text = r#"
[mission]
name = "head-on beyond range"
end_time = 45.0

[params]
r_comm = 20.0

[[uav]]
id = 1
start = [0.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [120.0, 0.4, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 40.0

[[uav]]
id = 2
start = [120.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [0.0, -0.4, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 40.0
"#;
    let base = Mission::from_toml("head_on.toml", text).unwrap();
    for hand_over in [false, true] {
        let mut m = base.clone();
        m.config.comm = Comm { hand_over, ..Comm::default() };
        let x = fly(&m, PlannerKind::TauG);
        let at = format!("hand_over = {hand_over}");
        assert_eq!(x.collisions.total(), 0, "{at}: {:?}", x.collisions);
        assert!(
            x.min_separation_m.is_some_and(|d| d >= m.config.params.r_safe + 0.09),
            "{at}: {:?}",
            x.min_separation_at
        );
        assert!(x.missed_arrivals.is_empty(), "{at}: {:?}", x.missed_arrivals);
        assert!(x.setup.radio.hand_over == hand_over, "{at}: the run says which radio it had");
        if hand_over {
            assert!(x.radio.handed_over >= 2, "{at}: each handed the other's plan: {:?}", x.radio);
        } else {
            assert_eq!(x.radio.handed_over, 0, "{at}: {:?}", x.radio);
            // The plan in force at every sampling instant (0.5 s), from both, for the whole flight.
            assert!(x.messages.sent >= 2 * 80, "{at}: {} sent", x.messages.sent);
        }
        assert!(x.radio.delivered > 0 && x.radio.out_of_range > 0, "{at}: out of range first: {:?}", x.radio);
    }
}
