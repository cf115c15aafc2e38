//! Wind, sensor noise and model error: seeded and repeatable, felt, and flown by tau-G without a
//! collision.

use brain::NoClock;
use planner::PlannerKind;
use results::Metrics;
use scenario::Mission;
use world::{RunOptions, World, run};

const STRONG: &str = "\n[disturbance]\nwind_mean = [5.0, 0.0, 0.0]\ngust_std = 3.0\nposition_noise_std = 0.2\n\
                      velocity_noise_std = 0.2\nobstacle_noise_std = 0.2\nmass_error = 0.1\ninertia_error = -0.1\n";

fn crossing(extra: &str) -> Mission {
    let path = format!("{}/../../configs/crossing.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap() + extra;
    Mission::from_toml(&path, &text).unwrap()
}

fn fly(m: Mission, planner: PlannerKind, seed: Option<u64>) -> Metrics {
    let n = m.uavs.len();
    let opts = RunOptions { seed, ..RunOptions::new(planner, n) };
    let mut x = run(m, opts, &NoClock, &mut |_| {}).unwrap().metrics;
    x.wall_time_s = 0.0;
    x
}

#[test]
fn a_calm_section_is_the_ideal_world_and_a_seed_repeats_its_weather() {
    let ideal = fly(crossing(""), PlannerKind::TauG, None);
    let calm = fly(crossing("\n[disturbance]\nwind_mean = [0.0, 0.0, 0.0]\n"), PlannerKind::TauG, None);
    assert!(ideal == calm, "a calm [disturbance] changes nothing");
    let a = fly(crossing(STRONG), PlannerKind::TauG, Some(4));
    let b = fly(crossing(STRONG), PlannerKind::TauG, Some(4));
    let c = fly(crossing(STRONG), PlannerKind::TauG, Some(5));
    assert!(a == b, "same seed, same run");
    assert_ne!(a.arrivals, c.arrivals, "another seed, other gusts and noise");
    let worst = |m: &Metrics| m.arrivals.iter().map(|a| a.max_position_error_m).fold(0.0, f64::max);
    assert!(worst(&a) > 10.0 * worst(&ideal), "the wind is felt: {} vs {}", worst(&a), worst(&ideal));
}

#[test]
fn both_planners_fly_through_strong_wind_and_noise_and_tau_g_hits_nothing() {
    for planner in [PlannerKind::TauG, PlannerKind::Dmpc] {
        for seed in [1, 2, 3] {
            let x = fly(crossing(STRONG), planner, Some(seed));
            assert_eq!(x.sim_time_s, 22.0, "{planner:?} seed {seed}: flown to the end");
            // DMPC's QP has no floor: noisy neighbours' normals can push it down to the ground
            // (seed 2). That is its result, reported; tau-G is the one held to zero collisions.
            if planner == PlannerKind::TauG {
                assert_eq!(x.collisions.total(), 0, "seed {seed}: {:?}", x.collisions);
                assert!(x.min_separation_m.is_some_and(|d| d > 1.0), "{seed}: {:?}", x.min_separation_at);
                for a in &x.arrivals {
                    assert!(a.max_position_error_m < 0.5, "seed {seed}: {a:?}");
                }
                // A miss is a tracking error (the plan met the goal), said as such.
                for m in &x.missed_arrivals {
                    assert_eq!(m.reason, results::MissReason::Tracking, "{m:?}");
                }
            }
        }
    }
}

#[test]
fn a_sensing_period_flown_at_once_is_its_steps_one_by_one_on_any_thread_count() {
    // Hovering through strong gusts: every vehicle moves, each its own way.
    let m = crossing(STRONG);
    let n = m.uavs.len();
    assert!(n >= 2, "enough vehicles to go parallel");
    let mut w = World::new(m.clone(), n, 7).unwrap();
    let mut kin = Vec::new();
    for step in 1..=300 {
        let flown = w.fly(1);
        assert_eq!(flown.first, step);
        kin.extend(flown.kin);
    }
    let states: Vec<_> = (0..n).map(|i| *w.vehicle(i).state()).collect();
    assert_ne!(kin[0].p, kin[kin.len() - n].p, "the gusts moved the first vehicle");
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let (flown, at_end) = pool.install(|| {
            let mut w = World::new(m.clone(), n, 7).unwrap();
            let flown = w.fly(300);
            (flown, (0..n).map(|i| *w.vehicle(i).state()).collect::<Vec<_>>())
        });
        assert_eq!(flown.first, 1);
        assert_eq!(flown.kin, kin, "{threads} threads: the same steps");
        assert_eq!(flown.steps().count(), 300);
        assert_eq!(at_end, states, "{threads} threads: the same end");
    }
}
