//! Conflicts are found between samples: certified, not sampled.

use planner::{Neighbour, Plan, Window, clearance, first_conflict, ground_clearance};
use taug::{Trajectory, TrajectoryParams};

mod common;
use common::Stream;

/// Uniform motion from `p` with velocity `v` from t = 0 for 10 s (and on after).
fn straight(p: [f64; 3], v: [f64; 3]) -> Plan {
    let end = [p[0] + 10.0 * v[0], p[1] + 10.0 * v[1], p[2] + 10.0 * v[2]];
    Plan::single(
        Trajectory::new(TrajectoryParams {
            t_start: 0.0,
            duration: 10.0,
            p0: p,
            v0: v,
            p_goal: end,
            v_goal: v,
            k: [0.3; 3],
        })
        .unwrap(),
    )
}

#[test]
fn a_crossing_between_two_samples_is_found() {
    // Two UAVs at 6 m/s on crossing lines, closest at t = 7 / 6 s, 1.4 / √2 = 0.990 m
    // apart: no 0.1 s sample sees them closer than 1.03 m.
    let c = 1.4;
    let a = straight([-6.3, 0.0, -20.0], [6.0, 0.0, 0.0]);
    let b = straight([0.0, -6.3 - c, -20.0], [0.0, 6.0, 0.0]);
    let nb = [Neighbour::new(2, b.clone(), 1.0)];
    let window = Window { t0: 0.0, length: 3.0, dt: 0.1 };
    let sampled =
        (0..=30).map(|i| a.state(i as f64 * 0.1).p.distance(b.state(i as f64 * 0.1).p)).fold(f64::INFINITY, f64::min);
    assert!(sampled > 1.02, "the samples alone miss it: {sampled}");
    let conflict = first_conflict(&a, 6.0, &nb, &[], &[], window, 1.0).expect("found between samples");
    assert!(conflict.distance < 1.0 && conflict.distance > 0.97, "{conflict:?}");
    assert!((conflict.t - 7.0 / 6.0).abs() < 0.05, "{conflict:?}");
    // The clearance is the true minimum to about a centimetre, and never above it.
    let cl = clearance(&a, 6.0, &nb, &[], &[], window, 1.5);
    let truth = c / 2f64.sqrt();
    assert!(cl.neighbour <= truth + 1e-9 && cl.neighbour > truth - 0.02, "{} vs {truth}", cl.neighbour);
    assert_eq!(cl.closest, Some(planner::Party::Neighbour(2)));
    // At 1.5 m the same window is a conflict for both; far apart it is none.
    assert!(first_conflict(&a, 6.0, &nb, &[], &[], window, 0.9).is_none());
}

#[test]
fn a_building_corner_between_samples_is_found() {
    // Passing a box's corner at 6 m/s: the box turned 45° points a corner at the path, 0.9 m
    // from it at t = 1.05 s, between two samples 0.6 m either side of it (0.95 m away).
    let a = straight([-6.3, 0.0, -20.0], [6.0, 0.0, 0.0]);
    let corner = planner::Solid::Box {
        center: [0.0, 0.9 + std::f64::consts::SQRT_2],
        half: [1.0, 1.0],
        height: 40.0,
        yaw: std::f64::consts::FRAC_PI_4,
    };
    let window = Window { t0: 0.0, length: 3.0, dt: 0.1 };
    let d = |t: f64| corner.signed_distance(a.state(t).p);
    let sampled = (0..=30).map(|i| d(i as f64 * 0.1)).fold(f64::INFINITY, f64::min);
    let truth = (0..=30000).map(|i| d(i as f64 * 1e-4)).fold(f64::INFINITY, f64::min);
    assert!(sampled > 0.94 && truth < 0.91, "sampled {sampled}, true {truth}");
    let conflict = first_conflict(&a, 6.0, &[], &[], &[corner], window, 0.93).expect("found between samples");
    assert!(conflict.distance <= truth + 1e-9, "{conflict:?}");
    let cl = clearance(&a, 6.0, &[], &[], &[corner], window, 1.5);
    assert!(cl.obstacle <= truth + 1e-9 && cl.obstacle > truth - 0.02, "{} vs {truth}", cl.obstacle);
}

#[test]
fn the_coarse_pass_never_drops_a_neighbour_that_matters() {
    // Dense random swarms (many near misses at the threshold): the check with the coarse pass
    // finds exactly what the full check finds, and every neighbour that truly comes closer than
    // r (sampled every 2 ms) is among the relevant ones.
    let mut rng = Stream(7);
    let (r, window) = (1.55, Window { t0: 0.0, length: 8.0, dt: 0.1 });
    let (mut dropped, mut near, mut conflicts) = (0, 0, 0);
    for case in 0..600 {
        let half = if case % 2 == 0 { 8.0 } else { 30.0 };
        let Some(own) = rng.plan(half) else { continue };
        let own_speed = own.max_speed();
        let mut neighbours: Vec<Neighbour> =
            (0..12u32).filter_map(|id| rng.plan(half).map(|p| Neighbour::new(id + 2, p, 1.0))).collect();
        // One predicted body with a growing margin, as the sensed ones are.
        if let Some(p) = rng.plan(half) {
            let mut body = Neighbour::new(99, p, 1.0);
            body.inflation = planner::Inflation { body: true, radius: 0.3, growth: 0.5, since: -0.5, cap: 2.0 };
            neighbours.push(body);
        }
        let fast = first_conflict(&own, own_speed, &neighbours, &[], &[], window, r);
        let full = planner::conflict_among(&own, own_speed, &neighbours, &[], &[], window, r);
        assert_eq!(fast, full, "case {case}");
        conflicts += usize::from(full.is_some());
        let keep = planner::relevant(&own, own_speed, &neighbours, window, r);
        dropped += neighbours.len() - keep.len();
        let cl = clearance(&own, own_speed, &neighbours, &[], &[], window, r);
        let mut truth = f64::INFINITY;
        for (n, nb) in neighbours.iter().enumerate() {
            let closest = (0..=4000)
                .map(|i| {
                    let t = i as f64 * 2e-3;
                    nb.separation(nb.plan.state(t).p.distance(own.state(t).p), t)
                })
                .fold(f64::INFINITY, f64::min);
            truth = truth.min(closest);
            if closest < r {
                near += 1;
                assert!(keep.contains(&n), "case {case}: neighbour {n} comes within {closest} m but was dropped");
            }
        }
        // The clearance is certified below r, and "at least r" never hides a closer approach.
        assert!(cl.neighbour <= truth + 1e-9 || (cl.neighbour >= r && truth >= r), "case {case}: {cl:?}, {truth}");
        if truth < r {
            assert!(cl.neighbour < r, "case {case}");
        }
    }
    // The swarms did test something: near misses, conflicts, and neighbours dropped.
    assert!(near > 80 && conflicts > 80 && dropped > 3000, "near {near}, conflicts {conflicts}, dropped {dropped}");
}

#[test]
fn a_neighbour_certified_clear_is_never_in_a_conflict_while_it_stands() {
    // The DRHO core leaves out of the alarm a neighbour certified clear (`clear_until`) as long
    // as neither plan changes, on windows that start later and sample another grid: on every
    // such window the check without it gives what the check with it gives.
    let mut rng = Stream(11);
    let r = 1.55;
    let (mut certified, mut windows, mut conflicts) = (0, 0, 0);
    for case in 0..400 {
        let half = if case % 2 == 0 { 7.0 } else { 30.0 };
        let Some(own) = rng.plan(half) else { continue };
        let own_speed = own.max_speed();
        let neighbours: Vec<Neighbour> =
            (0..10u32).filter_map(|id| rng.plan(half).map(|p| Neighbour::new(id + 2, p, 1.0))).collect();
        let t0 = rng.within(0.0, 2.0);
        let spans: Vec<planner::Certified> =
            neighbours.iter().map(|nb| planner::clear_until(&own, own_speed, nb, t0, 16.0, 0.1, r)).collect();
        for _ in 0..6 {
            let start = t0 + rng.within(0.0, 8.0);
            let window = Window { t0: start, length: rng.within(0.5, 8.0), dt: 0.1 };
            let end = window.t0 + window.length + 1e-6;
            let left: Vec<Neighbour> =
                neighbours.iter().zip(&spans).filter(|(_, c)| c.until < end).map(|(nb, _)| nb.clone()).collect();
            certified += neighbours.len() - left.len();
            windows += 1;
            let all = planner::conflict_among(&own, own_speed, &neighbours, &[], &[], window, r);
            let some = planner::conflict_among(&own, own_speed, &left, &[], &[], window, r);
            assert_eq!(all, some, "case {case}, window {window:?}");
            conflicts += usize::from(all.is_some());
        }
        // What is certified is true: sampled every 2 ms, at least r and half a step's motion away.
        for (nb, c) in neighbours.iter().zip(&spans) {
            let w = own_speed + nb.speed;
            let mut t = t0;
            while t <= c.until {
                let d = nb.plan.state(t).p.distance(own.state(t).p);
                assert!(d >= r + 0.05 * w, "case {case}: {d} m at {t} s, certified until {}", c.until);
                t += 2e-3;
            }
        }
    }
    assert!(certified > 2000 && conflicts > 100, "certified {certified}, conflicts {conflicts} of {windows} windows");
}

#[test]
fn the_ground_is_kept_clear_of_to_the_plans_end_and_its_lowest_point_is_found_between_samples() {
    // Level at 20 m for 30 s, then down to 0.4 m above the ground at 45 s and back up by 60 s.
    let seg = |t0: f64, z0: f64, z1: f64, v0: f64, v1: f64| {
        Trajectory::new(TrajectoryParams {
            t_start: t0,
            duration: 15.0,
            p0: [t0, 0.0, z0],
            v0: [1.0, 0.0, v0],
            p_goal: [t0 + 15.0, 0.0, z1],
            v_goal: [1.0, 0.0, v1],
            k: [0.3; 3],
        })
        .unwrap()
    };
    let level = Plan::from_segments(vec![seg(0.0, -20.0, -20.0, 0.0, 0.0), seg(15.0, -20.0, -20.0, 0.0, 0.0)]).unwrap();
    let long = |t0: f64| {
        let mut s = *seg(t0, -20.0, -20.0, 0.0, 0.0).params();
        s.duration = 30.0;
        s.p_goal[0] = t0 + 30.0;
        Trajectory::new(s).unwrap()
    };
    let dip = Plan::from_segments(vec![long(0.0), seg(30.0, -20.0, -0.4, 0.0, 0.0), seg(45.0, -0.4, -20.0, 0.0, 0.0)])
        .unwrap();
    let speed = 4.0;
    assert!(ground_clearance(&level, speed, 10.0, level.t_end(), 1.6) >= 1.6);
    let low = ground_clearance(&dip, speed, 10.0, dip.t_end(), 1.6);
    assert!(low <= 0.4 && low > 0.3, "{low}");
    // Before the dip, nothing; an empty span, nothing either.
    assert!(ground_clearance(&dip, speed, 0.0, 30.0, 1.6) >= 1.6);
    assert_eq!(ground_clearance(&dip, speed, 20.0, 20.0, 1.6), f64::INFINITY);
}
