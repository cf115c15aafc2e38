//! The DRHO core as a state machine: replans only when needed, deterministic, reports what it cannot resolve.

use glam::DVec3;
use planner::{
    Action, Core, CoreConfig, Goal, Heard, Party, PlanMessage, Reason, Settings, SolverKind, Unmet, UnmetReason,
};

fn config(id: u32, solver: SolverKind) -> CoreConfig {
    CoreConfig {
        id,
        settings: Settings::paper(solver),
        ts: 0.5,
        tracking_error_bound: 0.5,
        target_horizon: 2.0,
        freeze: 1.0,
        rebroadcast: planner::Rebroadcast::EverySample,
        neighbour_timeout: 2.0,
        hold_within: 50.0,
        memory: 0,
        bodies: planner::BodyModel::default(),
        ceiling: None,
        stuck_after: 20.0,
        delay_bound: 0.0,
        tick: 0.1,
        seed: 1,
    }
}

fn goal(p: [f64; 3], time: f64) -> Vec<Goal> {
    vec![Goal::Fixed { p, v: [0.0; 3], time }]
}

/// UAV 1's first plan, heard at t = 0: from rest at `from` to rest at `to` in `duration` s.
fn neighbour_1(from: [f64; 3], to: [f64; 3], duration: f64) -> PlanMessage {
    PlanMessage {
        id: 1,
        version: 1,
        t: 0.0,
        position: from,
        segments: vec![taug::TrajectoryParams {
            t_start: 0.0,
            duration,
            p0: from,
            v0: [0.0; 3],
            p_goal: to,
            v_goal: [0.0; 3],
            k: [0.3; 3],
        }],
    }
}

/// Ticks at 10 Hz with the vehicle exactly on its plan; returns every action.
fn drive(core: &mut Core, from: f64, to: f64, extra: &[PlanMessage]) -> Vec<(f64, Action)> {
    let mut out = Vec::new();
    let mut k = (from * 10.0).round() as i64;
    while (k as f64) / 10.0 <= to + 1e-9 {
        let t = k as f64 / 10.0;
        let (p, v) = match core.plan() {
            Some(plan) => {
                let s = plan.state(t);
                (s.p, s.v)
            }
            None => (DVec3::new(0.0, 0.0, -20.0), DVec3::ZERO),
        };
        core.observe_state(p, v);
        for m in extra {
            core.observe_neighbour(&PlanMessage { t, ..m.clone() }).unwrap();
        }
        out.extend(core.tick(t).into_iter().map(|a| (t, a)));
        k += 1;
    }
    out
}

fn solves(actions: &[(f64, Action)]) -> Vec<(f64, Reason)> {
    actions.iter().filter_map(|(t, a)| if let Action::Solved(r) = a { Some((*t, r.reason)) } else { None }).collect()
}

#[test]
fn a_lone_uav_plans_once_and_then_only_rebroadcasts() {
    let mut core = Core::new(config(1, SolverKind::Sqp), goal([40.0, 10.0, -20.0], 20.0), vec![]);
    let actions = drive(&mut core, 0.0, 10.0, &[]);
    assert_eq!(solves(&actions), vec![(0.0, Reason::Initial)]);
    let publishes = actions.iter().filter(|(_, a)| matches!(a, Action::Publish(_))).count();
    let times: Vec<f64> = actions.iter().filter(|(_, a)| matches!(a, Action::Publish(_))).map(|(t, _)| *t).collect();
    assert_eq!(publishes, 23, "the new plan three instants running, then once per sampling period: {times:?}");
    let versions: Vec<u32> =
        actions.iter().filter_map(|(_, a)| if let Action::Publish(m) = a { Some(m.version) } else { None }).collect();
    assert!(versions.iter().all(|&v| v == 1), "the same plan every time: {versions:?}");
}

#[test]
fn the_same_events_give_the_same_actions() {
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let other = neighbour_1([40.0, 0.0, -20.0], [0.0, 0.0, -20.0], 20.0);
        let run = || {
            let mut core = Core::new(config(2, solver), goal([40.0, 0.0, -20.0], 20.0), vec![]);
            drive(&mut core, 0.0, 6.0, std::slice::from_ref(&other))
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b, "{solver:?}");
        assert!(solves(&a).iter().any(|(_, r)| *r == Reason::Initial));
    }
}

#[test]
fn a_goal_that_cannot_be_met_safely_is_missed_with_its_reason_and_the_uav_holds_clear() {
    // UAV 1 (higher priority) hovers on UAV 2's goal: no plan of UAV 2 can arrive there safely.
    let squatter = neighbour_1([20.0, 0.0, -20.0], [20.0, 0.0, -20.0], 30.0);
    let mut core = Core::new(config(2, SolverKind::Sqp), goal([20.0, 0.0, -20.0], 8.0), vec![]);
    let actions = drive(&mut core, 0.0, 7.0, std::slice::from_ref(&squatter));
    let unmet: Vec<&Unmet> =
        actions.iter().filter_map(|(_, a)| if let Action::Unmet(u) = a { Some(u) } else { None }).collect();
    assert!(!unmet.is_empty(), "the miss is reported");
    assert!(unmet.iter().all(|u| u.reason == UnmetReason::InTheWay(Party::Neighbour(1))), "{unmet:?}");
    assert!(!actions.iter().any(|(_, a)| matches!(a, Action::Unresolved(_))), "braking short of it is safe");
    // What it flies never enters the squatter's protected zone.
    let plan = core.plan().expect("a plan");
    for k in 0..=300 {
        let t = k as f64 * 0.1;
        let d = plan.state(t).p.distance(DVec3::new(20.0, 0.0, -20.0));
        assert!(d >= 1.5, "{d} m at t = {t}");
    }
}

#[test]
fn a_uav_held_short_of_its_goal_says_it_is_stuck_where_and_by_whom() {
    // The squatter stays on UAV 2's goal for 60 s; the goal is due at 40 s. UAV 2 brakes short
    // of it, then comes no nearer: after `stuck_after` (10 s here) it says so, once.
    let squatter = neighbour_1([20.0, 0.0, -20.0], [20.0, 0.0, -20.0], 60.0);
    let cfg = CoreConfig { stuck_after: 10.0, ..config(2, SolverKind::Sqp) };
    let mut core = Core::new(cfg, goal([20.0, 0.0, -20.0], 40.0), vec![]);
    let actions = drive(&mut core, 0.0, 35.0, std::slice::from_ref(&squatter));
    let stuck: Vec<(f64, &Unmet)> = actions
        .iter()
        .filter_map(|(t, a)| match a {
            Action::Unmet(u) if matches!(u.reason, UnmetReason::Stuck { .. }) => Some((*t, u)),
            _ => None,
        })
        .collect();
    assert_eq!(stuck.len(), 1, "said once: {stuck:?}");
    let (t, u) = stuck[0];
    assert_eq!(u.reason, UnmetReason::Stuck { by: Some(Party::Neighbour(1)) });
    assert!((10.0..35.0).contains(&t), "{t}");
    let at = DVec3::from_array(u.at);
    assert!(at.distance(DVec3::new(20.0, 0.0, -20.0)) > 1.5, "short of the squatter: {at}");
    // Alone, the same UAV arrives and never says it.
    let mut alone = Core::new(cfg, goal([20.0, 0.0, -20.0], 40.0), vec![]);
    let quiet = drive(&mut alone, 0.0, 35.0, &[]);
    assert!(!quiet.iter().any(|(_, a)| matches!(a, Action::Unmet(_))), "{quiet:?}");
}

#[test]
fn a_conflict_heard_too_near_the_arrival_to_replan_is_reported() {
    // UAV 2 arrives at (20, 0) at 8 s; at 7.9 s it first hears UAV 1, hovering on that goal: no
    // replan fits in the 0.1 s left, and the conflict is said rather than hidden.
    let mut core = Core::new(config(2, SolverKind::Sqp), goal([20.0, 0.0, -20.0], 8.0), vec![]);
    let mut actions = drive(&mut core, 0.0, 7.8, &[]);
    assert!(!actions.iter().any(|(_, a)| matches!(a, Action::Unresolved(_))));
    let squatter = PlanMessage { t: 7.9, ..neighbour_1([20.0, 0.0, -20.0], [20.0, 0.0, -20.0], 30.0) };
    let squatter =
        PlanMessage { segments: vec![taug::TrajectoryParams { t_start: 7.9, ..squatter.segments[0] }], ..squatter };
    let st = core.plan().expect("a plan").state(7.9);
    core.observe_state(st.p, st.v);
    core.observe_neighbour(&squatter).unwrap();
    actions.extend(core.tick(7.9).into_iter().map(|a| (7.9, a)));
    assert!(
        actions
            .iter()
            .any(|(t, a)| *t == 7.9 && matches!(a, Action::Unresolved(u) if u.conflict.with == Party::Neighbour(1))),
        "{actions:?}"
    );
}

#[test]
fn messages_from_beyond_the_communication_range_are_ignored() {
    let mut core = Core::new(config(2, SolverKind::Sqp), goal([40.0, 0.0, -20.0], 20.0), vec![]);
    core.observe_state(DVec3::new(0.0, 0.0, -20.0), DVec3::ZERO);
    let far = neighbour_1([100.0, 0.0, -20.0], [100.0, 0.0, -20.0], 5.0);
    assert_eq!(core.observe_neighbour(&far), Ok(Heard::OutOfRange));
    let near = PlanMessage { position: [10.0, 0.0, -20.0], ..far.clone() };
    assert_eq!(core.observe_neighbour(&near), Ok(Heard::Accepted));
    // A plan that cannot be rebuilt (k outside (0, 1)) is an error value, not a panic.
    let mut bad = near.clone();
    bad.segments[0].k = [2.0, 0.3, 0.3];
    assert!(core.observe_neighbour(&bad).is_err());
    assert_eq!(
        core.observe_neighbour(&PlanMessage { segments: vec![], ..near }).map_err(|e| e.to_string()),
        Err(format!("a plan needs 1 to {} segments, got 0", planner::Plan::MAX_SEGMENTS))
    );
}

#[test]
fn a_goal_too_far_for_the_limits_is_flown_to_late_within_them_and_the_miss_said() {
    // 120 m in 10 s needs 12 m/s: twice v_max. No scenario check stands in front of the core here.
    let mut core = Core::new(config(1, SolverKind::Sqp), goal([120.0, 0.0, -20.0], 10.0), vec![]);
    let actions = drive(&mut core, 0.0, 9.0, &[]);
    let s = Settings::paper(SolverKind::Sqp);
    let mut published = 0;
    for (_, a) in &actions {
        if let Action::Publish(m) = a {
            let plan = planner::Plan::from_params(&m.segments).unwrap();
            assert!(plan.within_limits(&s, 1e-3), "a plan beyond the limits: {m:?}");
            published += 1;
        }
    }
    assert!(published > 0);
    let unmet: Vec<&Unmet> =
        actions.iter().filter_map(|(_, a)| if let Action::Unmet(u) = a { Some(u) } else { None }).collect();
    assert_eq!(unmet.first().map(|u| u.reason), Some(UnmetReason::Limits), "{unmet:?}");
    // It still heads for the goal: the plan in force gets there, later.
    let plan = core.plan().unwrap();
    assert!(plan.state(plan.t_end()).p.distance(DVec3::new(120.0, 0.0, -20.0)) < 1e-6);
    assert!(plan.t_end() > 10.0);
}

#[test]
fn only_a_smaller_id_replanning_near_this_uavs_plan_makes_it_replan() {
    // UAV 2 flies from the origin 40 m east. UAV 1 (smaller id, so its replans are heard as a
    // reason to replan) changes its plan once at t = 2 s: to fly 150 m north of UAV 2 in one
    // case, alongside it 8 m away (beyond 2.5 plan clearances: it shapes nothing) in another,
    // 2.5 m away (near, but no conflict) in the last.
    let replans_after = |from: [f64; 3], to: [f64; 3]| {
        let mut core = Core::new(config(2, SolverKind::Sqp), goal([40.0, 0.0, -20.0], 20.0), vec![]);
        let before = neighbour_1([0.0, 200.0, -20.0], [40.0, 200.0, -20.0], 20.0);
        drive(&mut core, 0.0, 1.9, std::slice::from_ref(&before));
        let mut after = neighbour_1(from, to, 18.0);
        after.version = 2;
        after.segments[0].t_start = 2.0;
        let actions = drive(&mut core, 2.0, 4.0, &[after]);
        solves(&actions).into_iter().filter(|(_, r)| *r == Reason::NeighbourReplanned).count()
    };
    assert_eq!(replans_after([0.0, 200.0, -20.0], [40.0, 150.0, -20.0]), 0, "a replan 150 m away changes nothing");
    // At t = 2 s UAV 2 is about 4 m east of the origin.
    assert_eq!(replans_after([4.0, 8.0, -20.0], [40.0, 8.0, -20.0]), 0, "nor one 8 m alongside");
    assert_eq!(replans_after([4.0, 2.5, -20.0], [40.0, 2.5, -20.0]), 1, "a replan close alongside it does");
}

/// A UAV low and sinking, its goal level with it and far off in time: a tau-G axis that starts
/// away from its goal keeps going away for a time that grows with the duration, so a plan made
/// from that start can reach the ground long after the look-ahead window. The plans flown never
/// do, and it gets back onto a plan to its goal.
#[test]
fn a_uav_sinking_towards_the_ground_never_takes_a_plan_into_it() {
    for (height, sink, solver) in
        [(8.0, 0.7, SolverKind::Sqp), (6.0, 1.0, SolverKind::Sqp), (8.0, 0.7, SolverKind::Pso)]
    {
        let at = format!("{height} m, sinking {sink} m/s, {solver:?}");
        let goal = goal([450.0, 140.0, -height], 150.0);
        let mut core = Core::new(config(3, solver), goal, vec![planner::Solid::Ground]);
        let (mut p, mut v) = (DVec3::new(0.0, 0.0, -height), DVec3::new(5.5, 1.7, sink));
        let mut actions = Vec::new();
        for k in 0..=600 {
            let t = k as f64 / 10.0;
            if let Some(plan) = core.plan() {
                let s = plan.state(t);
                (p, v) = (s.p, s.v);
            }
            core.observe_state(p, v);
            actions.extend(core.tick(t).into_iter().map(|a| (t, a)));
            let plan = core.plan().expect("a plan");
            let lowest = (0..=1500).map(|i| -plan.state(t + i as f64 * 0.1).p.z).fold(f64::INFINITY, f64::min);
            assert!(lowest >= 1.5, "{at}: at t = {t} the plan in force goes down to {lowest:.2} m");
        }
        assert!(!actions.iter().any(|(_, a)| matches!(a, Action::Unresolved(_))), "{at}");
        let last = actions.iter().rev().find_map(|(_, a)| if let Action::Solved(r) = a { Some(*r) } else { None });
        assert!(last.is_some_and(|r| r.feasible), "{at}: {last:?}");
        let end = core.plan().unwrap().state(150.0);
        assert!(end.p.distance(DVec3::new(450.0, 140.0, -height)) < 1e-6 && end.v.length() < 1e-6, "{at}: {end:?}");
    }
}

/// The rotors lift the weight and a little more: a plan never asks a harder climb than
/// `a_climb`, though it turns and brakes at up to a_max.
#[test]
fn no_plan_climbs_harder_than_the_rotors_allow() {
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let mut cfg = config(1, solver);
        cfg.settings.a_climb = 1.5;
        let s = cfg.settings;
        // 15 m up and 10 m on in 6 s: with a_climb = a_max the plan climbs at 2.1 m/s².
        let mut core = Core::new(cfg, goal([10.0, 0.0, -35.0], 6.0), vec![]);
        let actions = drive(&mut core, 0.0, 9.0, &[]);
        let published: Vec<&PlanMessage> =
            actions.iter().filter_map(|(_, a)| if let Action::Publish(m) = a { Some(m) } else { None }).collect();
        assert!(!published.is_empty());
        let mut hardest = 0.0f64;
        for m in published {
            let plan = planner::Plan::from_params(&m.segments).unwrap();
            for k in 0..=1000 {
                let a = plan.state(m.t + k as f64 * 0.01).a;
                hardest = hardest.max(-a.z);
                assert!(a.length() <= s.a_max * 1.001, "{solver:?}: |a| = {}", a.length());
            }
        }
        assert!(hardest <= s.a_climb * 1.001 && hardest > 0.5, "{solver:?}: climbs at {hardest} m/s²");
    }
}

/// A conflict with a larger id is left to it for a sampling period, but not past the conflict:
/// one due before the wait ends is resolved here at once (the other may have no plan that does).
#[test]
fn a_conflict_left_to_a_larger_id_is_taken_at_once_when_it_comes_before_the_wait_ends() {
    for (cross, acts_at_once) in [(1.3, true), (4.0, false)] {
        let mut core = Core::new(config(1, SolverKind::Sqp), goal([40.0, 0.0, -20.0], 20.0), vec![]);
        drive(&mut core, 0.0, 0.9, &[]);
        // UAV 2 crosses this UAV's plan at `cross` s, heading north at 3 m/s, heard from 1.0 s.
        let at = core.plan().unwrap().state(cross).p;
        let p0 = at - DVec3::new(0.0, 3.0, 0.0) * (cross - 1.0);
        let crosser = PlanMessage {
            id: 2,
            version: 1,
            t: 1.0,
            position: p0.to_array(),
            segments: vec![taug::TrajectoryParams {
                t_start: 1.0,
                duration: 10.0,
                p0: p0.to_array(),
                v0: [0.0, 3.0, 0.0],
                p_goal: (p0 + DVec3::new(0.0, 30.0, 0.0)).to_array(),
                v_goal: [0.0, 3.0, 0.0],
                k: [0.3; 3],
            }],
        };
        let actions = drive(&mut core, 1.0, 1.4, std::slice::from_ref(&crosser));
        let conflict_replans: Vec<f64> =
            solves(&actions).into_iter().filter(|(_, r)| *r == Reason::Conflict).map(|(t, _)| t).collect();
        if acts_at_once {
            assert_eq!(conflict_replans.first(), Some(&1.0), "crossing at {cross} s: {conflict_replans:?}");
        } else {
            assert!(conflict_replans.is_empty(), "crossing at {cross} s is UAV 2's first: {conflict_replans:?}");
        }
    }
}

#[test]
fn listeners_sharing_one_rebuilt_message_act_as_each_would_alone() {
    // Heard only from 2 s on, when UAV 2's first plan already flies into it.
    let crossing = PlanMessage { version: 2, ..neighbour_1([-15.0, 0.0, -20.0], [15.0, 0.0, -20.0], 10.0) };
    let bad = PlanMessage { id: 4, segments: vec![], ..crossing.clone() };
    let core = || Core::new(config(2, SolverKind::Sqp), goal([0.0, 15.0, -20.0], 10.0), vec![]);
    let (mut alone, mut a, mut b) = (core(), core(), core());
    let mut acted = Vec::new();
    for k in 0..=60 {
        let t = k as f64 * 0.1;
        let msg = PlanMessage { t, ..crossing.clone() };
        let (shared, shared_bad) = (planner::Rebuilt::default(), planner::Rebuilt::default());
        let mut each = Vec::new();
        for (n, core) in [&mut alone, &mut a, &mut b].into_iter().enumerate() {
            let (p, v) = match core.plan() {
                Some(plan) => (plan.state(t).p, plan.state(t).v),
                None => (DVec3::new(0.0, -15.0, -20.0), DVec3::ZERO),
            };
            core.observe_state(p, v);
            let heard = if k < 20 {
                (Ok(Heard::OutOfRange), Err(planner::PlanError::SegmentCount { got: 0, max: 1 }))
            } else if n == 0 {
                (core.observe_neighbour(&msg), core.observe_neighbour(&PlanMessage { t, ..bad.clone() }))
            } else {
                (
                    core.observe_shared(&msg, &shared),
                    core.observe_shared(&PlanMessage { t, ..bad.clone() }, &shared_bad),
                )
            };
            assert!(heard.1.is_err(), "a malformed plan is refused, shared or not");
            let actions: Vec<String> = core.tick(t).iter().map(|a| format!("{a:?}")).collect();
            each.push((format!("{:?}", heard.0), actions));
        }
        assert_eq!(each[1], each[0], "t = {t}");
        assert_eq!(each[2], each[0], "t = {t}");
        acted.extend(each[0].1.clone());
    }
    assert!(acted.iter().filter(|a| a.starts_with("Solved")).count() >= 2, "it replans around the crossing: {acted:?}");
}

fn lossless(id: u32) -> CoreConfig {
    CoreConfig { rebroadcast: planner::Rebroadcast::OnChange, ..config(id, SolverKind::Sqp) }
}

#[test]
fn on_a_lossless_radio_a_plan_goes_out_once_when_it_is_made() {
    let mut core = Core::new(lossless(1), goal([40.0, 10.0, -20.0], 20.0), vec![]);
    let actions = drive(&mut core, 0.0, 10.0, &[]);
    assert_eq!(solves(&actions), vec![(0.0, Reason::Initial)]);
    let times: Vec<f64> = actions.iter().filter(|(_, a)| matches!(a, Action::Publish(_))).map(|(t, _)| *t).collect();
    assert_eq!(times, vec![0.0], "the radio hands it to whoever comes into range later");
}

#[test]
fn on_a_lossless_radio_a_heard_plan_stands_until_its_sender_is_gone_or_far() {
    // Heard once, at t = 0: UAV 1 hovering on UAV 2's goal is still in the way 7 s later; on a
    // lossy radio it is forgotten after the 2 s timeout and UAV 2 flies to its goal.
    let squatter = neighbour_1([20.0, 0.0, -20.0], [20.0, 0.0, -20.0], 30.0);
    let target = DVec3::new(20.0, 0.0, -20.0);
    let heard_once = |cfg: CoreConfig| {
        let mut core = Core::new(cfg, goal(target.to_array(), 8.0), vec![]);
        core.observe_state(DVec3::new(0.0, 0.0, -20.0), DVec3::ZERO);
        assert_eq!(core.observe_neighbour(&squatter), Ok(Heard::Accepted));
        drive(&mut core, 0.0, 7.0, &[]);
        core
    };
    let mut core = heard_once(lossless(2));
    assert_eq!(core.heard_from(), vec![1]);
    let plan = core.plan().unwrap();
    assert!((0..=300).all(|k| plan.state(k as f64 * 0.1).p.distance(target) >= 1.5), "it keeps clear of it");
    let lossy = heard_once(config(2, SolverKind::Sqp));
    assert!(lossy.heard_from().is_empty());
    let d = lossy.plan().unwrap().state(8.0).p.distance(target);
    assert!(d < 0.5, "forgotten: it flies to where UAV 1 hovers, {d} m off");
    core.observe_gone(1, 7.0);
    assert!(core.heard_from().is_empty(), "gone");

    // A plan that takes its sender beyond `hold_within` (50 m) is let go at a sampling instant.
    let leaving = neighbour_1([10.0, 5.0, -20.0], [120.0, 5.0, -20.0], 10.0);
    let mut core = Core::new(lossless(2), goal([0.0, 0.0, -20.0], 30.0), vec![]);
    core.observe_state(DVec3::new(0.0, 0.0, -20.0), DVec3::ZERO);
    assert_eq!(core.observe_neighbour(&leaving), Ok(Heard::Accepted));
    drive(&mut core, 0.0, 2.0, &[]);
    assert_eq!(core.heard_from(), vec![1], "still near");
    drive(&mut core, 2.1, 10.0, &[]);
    assert!(core.heard_from().is_empty(), "far beyond the radio's range");
}

#[test]
fn a_late_uav_goes_round_a_hovering_neighbour_past_its_missed_deadline() {
    // 120 m in 10 s: late, it flies at its fastest and reaches x = 90 m, where UAV 1 hovers, well
    // after t = 10; past the deadline it still checks its plan and goes round.
    let mut core = Core::new(config(2, SolverKind::Sqp), goal([120.0, 0.0, -20.0], 10.0), vec![]);
    let post = [90.0, 0.0, -20.0];
    let hover = neighbour_1(post, post, 80.0);
    let actions = drive(&mut core, 0.0, 30.0, std::slice::from_ref(&hover));
    let r_safe = Settings::paper(SolverKind::Sqp).r_safe;
    // The vehicle flies its plan exactly (`drive`): every plan it flew, where it flew it.
    let mut flown = Vec::new();
    let mut current: Option<planner::Plan> = None;
    let mut k = 0;
    for i in 0..=300 {
        let t = i as f64 / 10.0;
        while k < actions.len() && actions[k].0 <= t + 1e-9 {
            if let Action::Publish(m) = &actions[k].1 {
                current = Some(planner::Plan::from_params(&m.segments).unwrap());
            }
            k += 1;
        }
        if let Some(p) = &current {
            flown.push(p.state(t).p);
        }
    }
    let closest = flown.iter().map(|q| q.distance(DVec3::from_array(post))).fold(f64::INFINITY, f64::min);
    assert!(closest >= r_safe, "came {closest} m from the hovering UAV");
    assert!(flown.last().unwrap().x > 90.0, "it got past: {:?}", flown.last());
}

/// A radio whose longest delay is 0.3 s, ticked at 10 Hz: a delay window of 0.3 s.
fn delayed(id: u32) -> CoreConfig {
    CoreConfig { delay_bound: 0.3, ..config(id, SolverKind::Sqp) }
}

fn published(actions: &[(f64, Action)]) -> Vec<(f64, PlanMessage)> {
    actions.iter().filter_map(|(t, a)| if let Action::Publish(m) = a { Some((*t, m.clone())) } else { None }).collect()
}

/// The smallest distance between two plans over [from, to], at 10 ms.
fn closest(a: &planner::Plan, b: &planner::Plan, from: f64, to: f64) -> f64 {
    let n = ((to - from) / 0.01).round() as usize;
    (0..=n).map(|k| from + k as f64 * 0.01).map(|t| a.state(t).p.distance(b.state(t).p)).fold(f64::INFINITY, f64::min)
}

/// UAV `id`, flying east from rest to 40 m in 20 s, hears at 1.0 s UAV `from`'s plan that
/// crosses its own at 5 s heading north at 3 m/s, and plans round it: its plan before, the
/// crossing plan's one segment and message, and the new plan it broadcast (flown from 1.3 s).
struct Crossed {
    core: Core,
    first: planner::Plan,
    q: taug::TrajectoryParams,
    crosser: PlanMessage,
    mine: planner::Plan,
    actions: Vec<(f64, Action)>,
}

fn crossed_at_one_second(id: u32, from: u32) -> Crossed {
    let mut core = Core::new(delayed(id), goal([40.0, 0.0, -20.0], 20.0), vec![]);
    drive(&mut core, 0.0, 0.9, &[]);
    let first = core.plan().unwrap().clone();
    let p0 = first.state(5.0).p - DVec3::new(0.0, 3.0, 0.0) * 4.0;
    let q = taug::TrajectoryParams {
        t_start: 1.0,
        duration: 10.0,
        p0: p0.to_array(),
        v0: [0.0, 3.0, 0.0],
        p_goal: (p0 + DVec3::new(0.0, 30.0, 0.0)).to_array(),
        v_goal: [0.0, 3.0, 0.0],
        k: [0.3; 3],
    };
    let crosser = PlanMessage { id: from, version: 1, t: 1.0, position: p0.to_array(), segments: vec![q] };
    let actions = drive(&mut core, 1.0, 1.0, std::slice::from_ref(&crosser));
    let mine = planner::Plan::from_params(&published(&actions)[0].1.segments).unwrap();
    Crossed { core, first, q, crosser, mine, actions }
}

#[test]
fn on_a_delayed_radio_a_new_plan_is_flown_one_delay_window_after_it_is_made_and_carries_the_old_one() {
    // UAV 2 is the larger id and its plan the later one.
    let Crossed { mut core, first, crosser, mine: both, actions, .. } = crossed_at_one_second(2, 1);
    assert_eq!(first.switch_time(), None, "a first plan is flown at once: there is none to fly meanwhile");
    let sent = published(&actions);
    assert_eq!(sent.len(), 1, "{actions:?}");
    assert_eq!(both.switch_time(), Some(1.3), "flown from one delay window on");
    assert_eq!(both.committed().unwrap(), first, "the plan in force is carried, to be flown until then");
    for t in [1.0, 1.1, 1.29] {
        assert_eq!(both.state(t), first.state(t), "until the switch the old plan flies, at {t} s");
    }
    let theirs = planner::Plan::from_params(&crosser.segments).unwrap();
    assert!(closest(&both, &theirs, 1.0, 11.0) >= 1.5, "the new plan keeps clear of UAV 1's");
    // Nothing crosses it: it is flown from the switch on, and the next instants replan nothing.
    let after = drive(&mut core, 1.1, 3.0, std::slice::from_ref(&crosser));
    assert!(solves(&after).is_empty(), "{:?}", solves(&after));
    assert_eq!(core.plan(), Some(&both));
}

#[test]
fn a_new_plan_crossed_on_the_radio_by_one_that_comes_first_is_dropped_for_the_old_one() {
    // As above, UAV 2 plans round UAV 1's crossing plan at 1.0 s, to be flown from 1.3 s.
    let Crossed { mut core, first, q, mine, .. } = crossed_at_one_second(2, 1);
    assert_eq!(mine.switch_time(), Some(1.3));
    // UAV 1 made a new plan at the same instant, without UAV 2's, to be flown from 1.3 s too: it
    // runs into UAV 2's new plan at 6 s. Heard at 1.2 s. Same instant, smaller id: UAV 1's comes
    // first, and UAV 2 drops its own before flying it.
    let committed = planner::Plan::from_params(&[q]).unwrap();
    let from = committed.state(1.3);
    let meet = mine.state(6.0);
    let candidate = taug::TrajectoryParams {
        t_start: 1.3,
        duration: 4.7,
        p0: from.p.to_array(),
        v0: from.v.to_array(),
        p_goal: meet.p.to_array(),
        v_goal: meet.v.to_array(),
        k: [0.4; 3],
    };
    let theirs = PlanMessage { id: 1, version: 2, t: 1.2, position: from.p.to_array(), segments: vec![q, candidate] };
    let their_plan = planner::Plan::from_params(&theirs.segments).unwrap();
    assert_eq!(their_plan.switch_time(), Some(1.3));
    assert!(closest(&mine, &their_plan, 1.3, 7.0) < 1.5, "the two new plans conflict");
    let actions = drive(&mut core, 1.2, 1.2, std::slice::from_ref(&theirs));
    let sent = published(&actions);
    assert_eq!(sent.len(), 1, "{actions:?}");
    let next = planner::Plan::from_params(&sent[0].1.segments).unwrap();
    assert_eq!(
        next.committed().as_ref().or(Some(&next)).map(|p| p.state(1.2)),
        Some(first.state(1.2)),
        "the dropped plan is not flown: the old one still is"
    );
    assert!(next.switch_time().is_none_or(|at| at >= 1.5 - 1e-9), "a plan made now waits its own window");
    // Whatever it flies now keeps clear of both plans UAV 1 may fly (its new one, or its old one
    // if UAV 1 drops it in turn).
    assert!(closest(&next, &their_plan, 1.2, 11.0) >= 1.5, "clear of UAV 1's new plan");
    assert!(closest(&next, &committed, 1.5, 11.0) >= 1.5, "clear of UAV 1's old plan");
}

#[test]
fn a_new_plan_crossed_by_one_that_comes_later_stands_and_the_other_is_left_to_drop_itself() {
    // Now this UAV is UAV 1: its new plan comes first, and UAV 2's crossing one is UAV 2's to drop.
    // A UAV 0 that flies first, crossing: UAV 1 plans round it at 1.0 s, flown from 1.3 s.
    let Crossed { mut core, crosser, mine, .. } = crossed_at_one_second(1, 0);
    assert_eq!(mine.switch_time(), Some(1.3));
    // UAV 2, hovering out of the way, made a new plan at 1.0 s too, into UAV 1's new one.
    let hover = DVec3::new(20.0, 20.0, -20.0);
    let rest = taug::TrajectoryParams {
        t_start: 0.0,
        duration: 30.0,
        p0: hover.to_array(),
        v0: [0.0; 3],
        p_goal: hover.to_array(),
        v_goal: [0.0; 3],
        k: [0.4; 3],
    };
    let meet = mine.state(6.0);
    let into = taug::TrajectoryParams {
        t_start: 1.3,
        duration: 4.7,
        p0: hover.to_array(),
        v0: [0.0; 3],
        p_goal: meet.p.to_array(),
        v_goal: meet.v.to_array(),
        k: [0.4; 3],
    };
    let later = PlanMessage { id: 2, version: 2, t: 1.2, position: hover.to_array(), segments: vec![rest, into] };
    // Heard once (UAV 2 drops it by 1.3 s, and says so by 1.6 s).
    let mut actions = drive(&mut core, 1.2, 1.2, &[crosser.clone(), later]);
    actions.extend(drive(&mut core, 1.3, 1.6, std::slice::from_ref(&crosser)));
    assert!(solves(&actions).is_empty(), "UAV 2 drops its plan, not UAV 1: {:?}", solves(&actions));
    assert_eq!(core.plan(), Some(&mine), "flown from 1.3 s");
}

/// `Core::preflight` routes the first leg before the first instant (round a block standing
/// between the start and the goal); the first instant then finds that route again instead of
/// searching, and flies exactly what a core without the preflight flies.
#[test]
fn the_first_leg_routed_before_the_first_instant_is_found_again_and_flown_the_same() {
    let block = planner::Solid::Box { center: [30.0, 0.0], half: [5.0, 10.0], height: 40.0, yaw: 0.0 };
    let make = || Core::new(config(2, SolverKind::Sqp), goal([60.0, 0.0, -20.0], 40.0), vec![block]);
    let (mut ready, mut cold) = (make(), make());
    ready.preflight(0.0, DVec3::new(0.0, 0.0, -20.0));
    assert_eq!(ready.route_searches(), 1, "the preflight searched the first leg");
    let flown = drive(&mut ready, 0.0, 1.0, &[]);
    assert_eq!(ready.route_searches(), 1, "the first instant found the route again");
    assert_eq!(flown, drive(&mut cold, 0.0, 1.0, &[]), "the same actions");
    assert!(cold.route_searches() >= 1);
    let plan = ready.plan().unwrap();
    let abreast = plan.state(plan.t_end() / 2.0).p;
    assert!(abreast.y.abs() > 10.0, "round the block, not through it: {abreast:?}");
}
