//! Missions nobody tuned on: every kind `launcher generate` makes, at a few sizes and seeds,
//! flown in process on the ideal radio, on a slow lossless one and on a bad one: no collision,
//! the PAZ kept, every arrival exact.

use brain::NoClock;
use planner::PlannerKind;
use scenario::generate::{Kind, generate};
use scenario::{Comm, Mission};
use world::{RunOptions, run};

fn fly(kind: Kind, n: usize, seed: u64, comm: Comm) {
    let text = generate(kind, n, seed).unwrap();
    let mut m = Mission::from_toml("generated.toml", &text).unwrap();
    m.config.comm = comm;
    let x = run(m.clone(), RunOptions::new(PlannerKind::TauG, n), &NoClock, &mut |_| {}).unwrap().metrics;
    let at = format!("{kind:?}, {n} UAVs, seed {seed}, {comm:?}");
    println!(
        "{at}: separation {:?}, unresolved {}, missed {}",
        x.min_separation_m,
        x.unresolved_conflicts,
        x.missed_arrivals.len()
    );
    assert_eq!(x.collisions.total(), 0, "{at}: {:?}", x.collisions);
    assert!(x.min_separation_m.is_none_or(|d| d >= m.config.params.r_safe), "{at}: {:?}", x.min_separation_at);
    assert!(x.min_obstacle_distance_m.is_none_or(|d| d >= m.config.params.r_safe), "{at}: {:?}", x.min_obstacle_at);
    assert!(x.missed_arrivals.is_empty(), "{at}: {:?}", x.missed_arrivals);
    assert_eq!(x.arrivals.len(), 1, "{at}: one simultaneous arrival");
    if comm.loss == 0.0 {
        // A lossless radio carries each plan once, when it is made (`Rebroadcast::OnChange`).
        let replans: u64 = x.per_uav.iter().map(|u| u.replans).sum();
        assert_eq!(x.messages.sent, replans, "{at}");
    }
}

const KINDS: [Kind; 5] =
    [Kind::Swap { shell: false }, Kind::Swap { shell: true }, Kind::Grid, Kind::Forest, Kind::Corridor];

#[test]
fn generated_missions_fly_safely_and_exactly() {
    for kind in KINDS {
        for (n, seed) in [(6, 11), (12, 12)] {
            fly(kind, n, seed, Comm::default());
        }
    }
}

#[test]
fn generated_missions_fly_safely_and_exactly_over_a_bad_radio() {
    let bad = Comm { loss: 0.3, delay: 0.2, jitter: 0.05, burst: Some(2.0), range: None };
    for kind in KINDS {
        fly(kind, 10, 13, bad);
    }
}

#[test]
fn generated_missions_fly_safely_and_exactly_over_a_slow_lossless_radio() {
    // Each plan goes out once and arrives late; a UAV coming into range is handed the latest.
    let slow = Comm { loss: 0.0, delay: 0.2, jitter: 0.05, burst: None, range: None };
    for kind in KINDS {
        fly(kind, 10, 14, slow);
    }
}
