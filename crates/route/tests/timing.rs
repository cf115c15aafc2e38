//! A route timed to its goal: the chain meets the goal's time and velocity exactly, is continuous, keeps the limits, and says when the time is too short.

use glam::DVec3;
use proptest::prelude::*;
use route::{Arrival, ChainError, Clearance, Footprint, Limits, Map, Memo, Prism, chain, least_time};
use taug::Trajectory;

const LIM: Limits = Limits { v_max: 6.0, a_max: 3.0, a_climb: 2.1, k_min: 0.05, k_max: 0.40 };

/// A street corner: round a block from the south side to the east side.
fn corner() -> Vec<DVec3> {
    vec![DVec3::new(0.0, 0.0, -15.0), DVec3::new(60.0, 0.0, -15.0), DVec3::new(60.0, 80.0, -15.0)]
}

/// The chain as one list of segments, the local problem's first piece in front (here the straight
/// tau-G piece from the start to the first node with the middle coupling).
fn flown(points: &[DVec3], v0: DVec3, goal: Arrival) -> (Vec<Trajectory>, route::Chain) {
    let c = chain(points, 0.0, v0, goal, &LIM, |_| true).unwrap();
    let first = Trajectory::new(taug::TrajectoryParams {
        t_start: 0.0,
        duration: c.node.time,
        p0: points[0].to_array(),
        v0: v0.to_array(),
        p_goal: c.node.p.to_array(),
        v_goal: c.node.v.to_array(),
        k: [0.3; 3],
    })
    .unwrap();
    let mut all = vec![first];
    all.extend(c.tail.iter().copied());
    (all, c)
}

#[test]
fn the_chain_meets_the_goal_exactly_and_is_continuous_within_the_limits() {
    let goal = Arrival { time: 60.0, p: DVec3::new(60.0, 80.0, -15.0), v: DVec3::ZERO };
    let (all, c) = flown(&corner(), DVec3::ZERO, goal);
    assert!(c.tail.len() >= 3, "a turn and its legs: {}", c.tail.len());
    let last = all.last().unwrap();
    assert!((last.t_end() - goal.time).abs() < 1e-9);
    let end = last.state(last.t_end());
    assert!(end.p.distance(goal.p) < 1e-9 && end.v.length() < 1e-9, "{end:?}");
    for w in all.windows(2) {
        assert!((w[0].t_end() - w[1].t_start()).abs() < 1e-9);
        let (a, b) = (w[0].state(w[0].t_end()), w[1].state(w[1].t_start()));
        assert!(a.p.distance(b.p) < 1e-9 && a.v.distance(b.v) < 1e-9, "{a:?} {b:?}");
    }
    // The fixed tail keeps the limits exactly.
    for x in &c.tail {
        assert!(x.max_speed().speed <= LIM.v_max * (1.0 + 1e-9), "{:?}", x.params());
        assert!(x.max_acceleration_by(|a| LIM.demand(a)).value <= LIM.a_max * (1.0 + 1e-9), "{:?}", x.params());
    }
    // The legs before and after the turn are straight: on the route's lines.
    for x in &c.tail {
        for i in 0..=20 {
            let p = x.state(x.t_start() + x.duration() * i as f64 / 20.0).p;
            let off = p.y.abs().min((p.x - 60.0).abs());
            assert!(off < 4.0, "{p} strays from the streets");
        }
    }
}

#[test]
fn the_time_left_is_spread_over_the_chain_and_too_little_is_said() {
    let least = least_time(&corner(), DVec3::ZERO, DVec3::ZERO, &LIM).unwrap();
    // 140 m with one turn: more than the point mass's 140 / 6 + 2 s, within twice it.
    assert!(least > 140.0 / 6.0 + 2.0 && least < 2.0 * (140.0 / 6.0 + 2.0), "{least}");
    let at = |time: f64| Arrival { time, p: DVec3::new(60.0, 80.0, -15.0), v: DVec3::ZERO };
    assert!(chain(&corner(), 0.0, DVec3::ZERO, at(least + 0.01), &LIM, |_| true).is_ok());
    assert!(matches!(
        chain(&corner(), 0.0, DVec3::ZERO, at(least - 0.5), &LIM, |_| true),
        Err(ChainError::TooLate { .. })
    ));
    // Ten times the least time: slower everywhere, still exact.
    let (all, _) = flown(&corner(), DVec3::ZERO, at(10.0 * least));
    let last = all.last().unwrap();
    assert!((last.t_end() - 10.0 * least).abs() < 1e-9);
}

#[test]
fn a_turn_that_would_cut_a_building_is_begun_nearer_its_corner_or_flown_at_rest() {
    let goal = Arrival { time: 80.0, p: DVec3::new(60.0, 80.0, -15.0), v: DVec3::ZERO };
    // Nothing keeps clear: the corner is flown through at rest, on the route's lines exactly.
    let c = chain(&corner(), 0.0, DVec3::ZERO, goal, &LIM, |_| false).unwrap();
    for x in &c.tail {
        for i in 0..=20 {
            let p = x.state(x.t_start() + x.duration() * i as f64 / 20.0).p;
            assert!(p.y.abs() < 1e-6 || (p.x - 60.0).abs() < 1e-6, "{p} is off the route's lines");
        }
    }
}

#[test]
fn a_route_through_a_city_is_timed_from_any_start_velocity() {
    let block = |x: f64, y: f64| Prism {
        footprint: Footprint::Rect { center: [x, y], half: [14.0, 14.0], yaw: 0.0 },
        top: 50.0,
    };
    let map = Map::new(
        &[block(22.5, 22.5), block(67.5, 22.5), block(22.5, 67.5), block(67.5, 67.5)],
        Clearance { clearance: 1.6, pad: route::PAD, ceiling: Some(30.0), lane: 3.2 },
    );
    let r = map.route(DVec3::new(0.0, 45.0, -12.0), DVec3::new(90.0, 0.0, -20.0)).unwrap();
    assert!(!r.is_direct());
    for v0 in [DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0), DVec3::new(0.0, 3.0, -0.5)] {
        let least = least_time(&r.points, v0, DVec3::ZERO, &LIM).unwrap();
        let goal = Arrival { time: 1.3 * least, p: *r.points.last().unwrap(), v: DVec3::ZERO };
        let c = chain(&r.points, 0.0, v0, goal, &LIM, |_| true).unwrap();
        let end = c.tail.last().unwrap();
        assert!((end.t_end() - goal.time).abs() < 1e-9);
        assert!(end.state(end.t_end()).p.distance(goal.p) < 1e-9);
    }
}

/// A UAV replanning along one route times it again from every instant: with a memo of the
/// couplings already chosen, each chain is the one a fresh search gives, to the last bit, and the
/// memo is what saves the work (it answers most of a re-timing).
#[test]
fn a_memo_of_couplings_changes_no_chain_and_is_reused_along_a_route() {
    let points = vec![
        DVec3::new(0.0, 0.0, -15.0),
        DVec3::new(60.0, 0.0, -15.0),
        DVec3::new(60.0, 80.0, -15.0),
        DVec3::new(90.0, 80.0, -25.0),
    ];
    let goal = Arrival { time: 60.0, p: points[3], v: DVec3::new(2.0, 0.0, 0.0) };
    let mut memo = Memo::default();
    let mut after_first = 0;
    for i in 0..10 {
        // Along the first leg, a little faster each instant.
        let t = 0.5 * i as f64;
        let mut from = points.clone();
        from[0] = DVec3::new(2.0 * t, 0.0, -15.0);
        let v0 = DVec3::new(0.5 * t, 0.0, 0.0);
        let fresh = chain(&from, t, v0, goal, &LIM, |_| true);
        let before = memo.len();
        let remembered = memo.chain(&from, t, v0, goal, &LIM, |_| true);
        assert_eq!(fresh, remembered, "instant {i}");
        assert!(fresh.is_ok(), "instant {i}: {fresh:?}");
        if i == 0 {
            after_first = memo.len();
        } else {
            // The corners and the legs beyond the first are known: only the first leg is new.
            assert!(memo.len() - before < after_first / 2, "instant {i}: {} new of {after_first}", memo.len() - before);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Random polylines with random turns, start speeds and slack: the chain, when the time
    /// suffices, ends exactly at the goal, on time, and its tail keeps the limits.
    #[test]
    fn chains_end_exactly_and_keep_the_limits(
        legs in prop::collection::vec((8.0f64..80.0, -2.5f64..2.5, -3.0f64..3.0), 2..6),
        v0 in (-2.0f64..4.0, -2.0f64..2.0),
        slack in 1.0f64..3.0,
        v_goal in 0.0f64..2.0,
    ) {
        let mut points = vec![DVec3::new(0.0, 0.0, -20.0)];
        let mut heading = 0.0f64;
        for (len, turn, climb) in &legs {
            heading += turn;
            let last = *points.last().unwrap();
            points.push(last + DVec3::new(heading.cos() * len, heading.sin() * len, -climb));
        }
        let n = points.len();
        let v0 = DVec3::new(v0.0, v0.1, 0.0);
        let vg = (points[n - 1] - points[n - 2]).normalize() * v_goal;
        let Some(least) = least_time(&points, v0, vg, &LIM) else { return Ok(()) };
        let goal = Arrival { time: slack * least + 0.01, p: points[n - 1], v: vg };
        let c = chain(&points, 0.0, v0, goal, &LIM, |_| true);
        if let Ok(c) = c {
            let end = c.tail.last().unwrap();
            prop_assert!((end.t_end() - goal.time).abs() < 1e-9);
            let st = end.state(end.t_end());
            prop_assert!(st.p.distance(goal.p) < 1e-9 && st.v.distance(goal.v) < 1e-9);
            prop_assert!(c.node.time > 0.0 && c.node.time < goal.time);
            for x in &c.tail {
                prop_assert!(x.max_speed().speed <= LIM.v_max * (1.0 + 1e-9));
                prop_assert!(x.max_acceleration_by(|a| LIM.demand(a)).value <= LIM.a_max * (1.0 + 1e-9));
            }
        }
    }
}
