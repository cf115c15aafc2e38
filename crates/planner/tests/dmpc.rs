//! The DMPC baseline's QP: a lone agent reaches its goal and clears a corner, two head-on agents keep apart, slacks relax.

use glam::DVec3;
use planner::{DmpcConfig, DmpcProblem, DmpcSolution, Solid};

/// Applies the first input for one period on the double integrator.
fn advance(p: DVec3, v: DVec3, u: DVec3, h: f64) -> (DVec3, DVec3) {
    (p + v * h + u * (0.5 * h * h), v + u * h)
}

/// One agent alone for 80 periods from (0, 0, -20) at rest: `on_solve` sees every QP's solution,
/// `on_move` every position at a tenth of a period. Returns the final position and velocity.
fn fly_alone(
    goal: DVec3,
    solids: &[Solid],
    mut on_solve: impl FnMut(&DmpcSolution),
    mut on_move: impl FnMut(DVec3),
) -> (DVec3, DVec3) {
    let cfg = DmpcConfig::default();
    let (mut p, mut v, mut u) = (DVec3::new(0.0, 0.0, -20.0), DVec3::ZERO, DVec3::ZERO);
    let mut previous: Option<Vec<DVec3>> = None;
    for _ in 0..80 {
        let prob = DmpcProblem {
            p0: p,
            v0: v,
            u_prev: u,
            goal,
            reference: None,
            previous: previous.as_deref(),
            neighbours: &[],
            margins: &[],
            points: &[],
            solids,
            cfg: &cfg,
        };
        let s = prob.solve().unwrap();
        on_solve(&s);
        u = s.inputs[0];
        for _ in 0..10 {
            (p, v) = advance(p, v, u, cfg.h / 10.0);
            on_move(p);
        }
        let mut next = s.positions[1..].to_vec();
        next.push(s.positions[cfg.np - 1] + s.velocities[cfg.np - 1] * cfg.h);
        previous = Some(next);
    }
    (p, v)
}

#[test]
fn a_single_agent_reaches_a_static_goal() {
    let a_max = DmpcConfig::default().a_max;
    let goal = DVec3::new(20.0, 5.0, -20.0);
    let on_solve = |s: &DmpcSolution| {
        assert_eq!(s.constraints, 0);
        for u in &s.inputs {
            assert!(u.abs().max_element() <= a_max + 1e-6, "{u:?}");
        }
    };
    let (p, v) = fly_alone(goal, &[], on_solve, |_| {});
    assert!(p.distance(goal) < 0.05 && v.length() < 0.05, "{p:?} {v:?}");
}

#[test]
fn two_agents_head_on_keep_their_separation() {
    // Slightly offset, and exactly on one line: the second is the symmetric deadlock that keeping
    // right resolves (both veer right and pass).
    for offset in [0.1, 0.0] {
        head_on(offset);
    }
}

fn head_on(offset: f64) {
    let cfg = DmpcConfig::default();
    let goals = [DVec3::new(20.0, 0.0, -20.0), DVec3::new(0.0, 0.0, -20.0)];
    let mut p = [DVec3::new(0.0, 0.0, -20.0), DVec3::new(20.0, offset, -20.0)];
    let mut v = [DVec3::ZERO; 2];
    let mut u = [DVec3::ZERO; 2];
    let straight = |p: DVec3, v: DVec3| (1..=cfg.np).map(|k| p + v * (k as f64 * cfg.h)).collect::<Vec<_>>();
    let mut pred = [straight(p[0], v[0]), straight(p[1], v[1])];
    let mut min_d = f64::INFINITY;
    for _ in 0..60 {
        let mut next = pred.clone();
        let mut inputs = u;
        for i in 0..2 {
            let other = vec![pred[1 - i].clone()];
            let prob = DmpcProblem {
                p0: p[i],
                v0: v[i],
                u_prev: u[i],
                goal: goals[i],
                reference: None,
                previous: Some(&pred[i]),
                neighbours: &other,
                margins: &[],
                points: &[],
                solids: &[],
                cfg: &cfg,
            };
            let s = prob.solve().unwrap();
            inputs[i] = s.inputs[0];
            let mut shifted = s.positions[1..].to_vec();
            shifted.push(s.positions[cfg.np - 1] + s.velocities[cfg.np - 1] * cfg.h);
            next[i] = shifted;
        }
        // Both move at once, after both decided on the same information.
        let steps = 10;
        for _ in 0..steps {
            for i in 0..2 {
                (p[i], v[i]) = advance(p[i], v[i], inputs[i], cfg.h / steps as f64);
            }
            min_d = min_d.min(p[0].distance(p[1]));
        }
        u = inputs;
        pred = next;
    }
    assert!(min_d > cfg.r_min - 0.1, "offset {offset}: min distance {min_d}");
    assert!(p[0].distance(goals[0]) < 0.5 && p[1].distance(goals[1]) < 0.5, "offset {offset}: {p:?}");
}

#[test]
fn a_slack_that_must_relax_does() {
    // A neighbour predicted 0.3 m away at every step, the agent at rest: 1.5 m within 0.5 s is out of reach
    // with 3 m/s², beyond the slack's 5 cm; the QP releases the slack's bound instead of failing.
    let cfg = DmpcConfig::default();
    let p0 = DVec3::new(0.0, 0.0, -20.0);
    let other = vec![vec![p0 + DVec3::new(0.3, 0.0, 0.0); cfg.np]];
    let prob = DmpcProblem {
        p0,
        v0: DVec3::ZERO,
        u_prev: DVec3::ZERO,
        goal: DVec3::new(10.0, 0.0, -20.0),
        reference: None,
        previous: None,
        neighbours: &other,
        margins: &[],
        points: &[],
        solids: &[],
        cfg: &cfg,
    };
    let s = prob.solve().unwrap();
    assert_eq!(s.constraints, cfg.np, "one per step from the first conflict");
    assert!(s.relaxed, "the slack had to relax");
    assert!(s.inputs[0].x < 0.0, "it still pushes away from the neighbour: {:?}", s.inputs[0]);
}

#[test]
fn a_lone_agent_keeps_clear_of_a_building_corner_between_steps() {
    // The straight line from start to goal cuts the box's corner; every point of the flown path
    // (not only the 0.5 s steps) must stay about r_min from it.
    let r_min = DmpcConfig::default().r_min;
    let solid = Solid::Box { center: [10.0, 13.0], half: [2.0, 2.0], height: 40.0, yaw: 0.0 };
    let goal = DVec3::new(24.0, 24.0, -20.0);
    let mut closest = f64::INFINITY;
    let (p, _) = fly_alone(goal, &[solid], |_| {}, |p| closest = closest.min(solid.signed_distance(p)));
    assert!(closest > r_min - 0.1, "came within {closest} m of the corner");
    assert!(p.distance(goal) < 0.1, "{p:?}");
}

/// The first track of a lone core towards a waypoint 20 m east at t = 10 s, and the core.
fn core_after_one_period(timed: bool) -> (planner::DmpcCore, planner::DmpcTrack) {
    let goal = planner::Goal::Fixed { p: [20.0, 0.0, -10.0], v: [0.0; 3], time: 10.0 };
    let mut core =
        planner::DmpcCore::new(1, DmpcConfig::default(), 50.0, vec![goal], vec![], planner::BodyModel::default());
    if timed {
        core = core.timed();
    }
    core.observe_state(DVec3::new(0.0, 0.0, -10.0), DVec3::ZERO);
    let track = core
        .tick(0.0)
        .into_iter()
        .find_map(|a| match a {
            planner::DmpcAction::Fly(track, _) => Some(track),
            _ => None,
        })
        .unwrap();
    (core, track)
}

fn next_start(core: &mut planner::DmpcCore, sensed: DVec3, v: DVec3) -> DVec3 {
    core.observe_state(sensed, v);
    core.tick(0.5)
        .into_iter()
        .find_map(|a| match a {
            planner::DmpcAction::Fly(track, _) => Some(DVec3::from_array(track.p0)),
            _ => None,
        })
        .unwrap()
}

#[test]
fn each_qp_starts_from_the_flown_track_corrected_towards_the_measurement() {
    let cfg = DmpcConfig::default();
    let (mut core, track) = core_after_one_period(false);
    let (p, v, _) = track.state(0.5);
    // Sensor noise within the tracking bound moves the start a fraction of the way...
    let off = DVec3::new(0.0, 0.2, 0.0);
    let start = next_start(&mut core, p + off, v);
    assert!((start - (p + off * cfg.measurement_gain)).length() < 1e-12, "{start} from {p}");
    // ... a vehicle beyond it restarts from where it is.
    let (mut core, _) = core_after_one_period(false);
    let far = p + DVec3::new(0.0, 2.0 * cfg.tracking_bound, 0.0);
    assert_eq!(next_start(&mut core, far, v), far);
}

#[test]
fn a_dmpc_miss_says_why() {
    // 20 m in 10 s is easy: the timed core meets it and says nothing; the untimed one cannot
    // plan for the time at all, and says so in the last period before the arrival.
    for timed in [false, true] {
        let (mut core, _) = core_after_one_period(timed);
        let mut said = Vec::new();
        let (mut p, mut v) = (DVec3::new(0.0, 0.0, -10.0), DVec3::ZERO);
        for k in 1..20 {
            let t = k as f64 * 0.5;
            core.observe_state(p, v);
            for a in core.tick(t) {
                match a {
                    planner::DmpcAction::Fly(track, _) => (p, v, _) = track.state(t + 0.5),
                    planner::DmpcAction::Unmet(u) => said.push(u),
                    _ => {}
                }
            }
        }
        if timed {
            assert!(said.is_empty(), "{said:?}");
        } else {
            assert_eq!(said.len(), 1, "said once: {said:?}");
            assert_eq!((said[0].task, said[0].reason), (0, planner::UnmetReason::Untimed));
        }
    }
}
