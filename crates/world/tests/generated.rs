//! Missions nobody tuned on: every kind `launcher generate` makes, at a few sizes and seeds,
//! flown in process on the ideal radio, on a slow lossless one and on a bad one: no collision,
//! the PAZ kept, every arrival exact.

use brain::NoClock;
use planner::PlannerKind;
use scenario::generate::{Kind, generate};
use scenario::{Comm, Mission};
use world::{RunOptions, run};

fn fly(kind: Kind, n: usize, seed: u64, comm: Comm) {
    fly_allowing(kind, n, seed, comm, false)
}

/// `misses`: a miss the planner decided and said (yielding) is allowed, not one it did not.
fn fly_allowing(kind: Kind, n: usize, seed: u64, comm: Comm, misses: bool) {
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
    if misses {
        for miss in &x.missed_arrivals {
            assert!(matches!(miss.reason, results::MissReason::InTheWay(_)), "{at}: {miss:?}");
        }
    } else {
        assert!(x.missed_arrivals.is_empty(), "{at}: {:?}", x.missed_arrivals);
    }
    assert_eq!(x.arrivals.len(), 1, "{at}: one simultaneous arrival");
    if comm.loss == 0.0 && comm.hand_over {
        // A lossless radio that hands plans over carries each plan once, when it is made
        // (`Rebroadcast::OnChange`), and the plan in force again when a new one waiting out the
        // delay is dropped.
        let replans: u64 = x.per_uav.iter().map(|u| u.replans).sum();
        let (sent, dropped) = (x.messages.sent, x.delay_check.dropped);
        assert!(
            replans <= sent && sent <= replans + dropped,
            "{at}: {sent} sent, {replans} replans, {dropped} dropped"
        );
    }
    if comm.delay == 0.0 && comm.jitter == 0.0 {
        assert_eq!(x.delay_check, planner::DelayCheck::default(), "{at}: nothing waits on an instant radio");
    }
}

const KINDS: [Kind; 5] =
    [Kind::Swap { shell: false }, Kind::Swap { shell: true }, Kind::Grid, Kind::Forest, Kind::Corridor];

#[test]
fn generated_missions_fly_safely_and_exactly() {
    for kind in KINDS {
        // The radio without its oracle (the default), and with the hand-over.
        fly(kind, 6, 11, Comm::default());
        fly(kind, 12, 12, Comm { hand_over: true, ..Comm::default() });
    }
}

#[test]
fn generated_missions_fly_safely_and_exactly_over_a_bad_radio() {
    let bad = Comm { loss: 0.3, delay: 0.2, jitter: 0.05, burst: Some(2.0), range: None, hand_over: false };
    // A UAV may yield in its last second to a neighbour it no longer hears (a body to it): the
    // corridor's UAV 4 arrives 14 mm/s off its goal velocity, and says so.
    for kind in KINDS {
        fly_allowing(kind, 10, 13, bad, true);
    }
}

#[test]
fn generated_missions_fly_safely_and_exactly_over_a_slow_lossless_radio() {
    // Each plan goes out once and arrives late; a UAV coming into range is handed the latest.
    let slow = Comm { loss: 0.0, delay: 0.2, jitter: 0.05, burst: None, range: None, hand_over: false };
    for kind in KINDS {
        fly(kind, 10, 14, slow);
    }
}
