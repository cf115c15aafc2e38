//! Sample messages of every kind, shared by the wire tests and the fuzzer (`tests/fuzz.rs`
//! includes this file by path): one of each body, with every field set.

use brain::{Broadcast, Fly, Messages, Outcome, Rejected, Sensed, Solve, SolveSample};
use glam::DVec3;
use planner::{
    Conflict, DmpcSolve, DmpcTrack, Party, PlanMessage, PredictionMessage, Reason, Shape, SolveReport, TargetSeen,
    Unmet, UnmetReason, Unresolved, Violation,
};
use proto::{Body, CellKeys, Control, Done, Envelope, Fetch, Heard, Kept, MissionDigest, Ready, Said, Sender, Sense};
use taug::TrajectoryParams;

pub fn samples() -> Vec<Body> {
    let seg = TrajectoryParams {
        t_start: 1.5,
        duration: 10.0,
        p0: [1.0, 2.0, -20.0],
        v0: [0.1, 0.0, 0.0],
        p_goal: [30.0, 2.0, -20.0],
        v_goal: [2.0, 0.0, 0.0],
        k: [0.3, 0.2, 0.4],
    };
    let plan = PlanMessage { id: 2, version: 4, t: 0.6, position: [1.0; 3], segments: vec![seg, seg] };
    let prediction = PredictionMessage { id: 3, t: 1.0, h: 0.5, position: [1.0; 3], positions: vec![[2.0; 3]; 5] };
    let counts = Messages {
        sent: 1,
        received: 2,
        out_of_range: 3,
        malformed: 0,
        rejected: Rejected { stale: 4, duplicate: 5, mismatched: 6, future: 7 },
    };
    vec![
        Body::Sense(Sense {
            step: 7,
            sensed: Sensed {
                t: 0.7,
                p: DVec3::new(1.0, 2.0, -20.0),
                v: DVec3::ZERO,
                target: Some(TargetSeen { task: 1, t: 0.7, p: DVec3::splat(3.0), v: DVec3::X }),
                points: vec![DVec3::new(5.0, 5.0, -20.0); 3],
                bodies: vec![planner::BodySeen { p: DVec3::splat(2.0), v: DVec3::X, radius: 0.5 }],
            },
            heard: vec![
                Heard::Said(Said { from: 2, t: 0.6 }),
                Heard::Carried(Broadcast::Plan(plan.clone())),
                Heard::Carried(Broadcast::Gone { id: 4, t: 0.6 }),
            ],
            named_since: 0.5,
            rebroadcast: planner::Rebroadcast::OnChange,
            delay_bound: 0.25,
            last: false,
        }),
        Body::Done(Done {
            id: 2,
            step: 7,
            outcome: Outcome {
                fly: Some(Fly::Plan(plan.clone())),
                solves: vec![SolveSample {
                    uav: 2,
                    solve: Solve::Drho(SolveReport {
                        t: 0.7,
                        reason: Reason::Conflict,
                        shape: Shape::Via,
                        evaluations: 80,
                        iterations: 9,
                        cost: 1.2,
                        feasible: false,
                        violation: Some(Violation::Neighbours),
                    }),
                    wall_ms: 0.4,
                }],
                unresolved: vec![Unresolved {
                    t: 0.7,
                    conflict: Conflict { with: Party::Neighbour(3), t: 2.5, distance: 1.2 },
                }],
                unmet: vec![Unmet {
                    task: 0,
                    t: 0.7,
                    reason: UnmetReason::InTheWay(Party::Obstacle),
                    at: [1.0, 2.0, -20.0],
                }],
                messages: counts,
                delay_check: planner::DelayCheck { waited: 3, dropped: 1 },
                tick_ms: 0.6,
                problems: Vec::new(),
            },
            keys: CellKeys { put: 1, received: 2, named: 3, fetched: 4, declared: 5 },
        }),
        Body::Done(Done {
            id: 3,
            step: 8,
            outcome: Outcome {
                fly: Some(Fly::Dmpc {
                    track: DmpcTrack {
                        t0: 1.0,
                        h: 0.5,
                        p0: [1.0; 3],
                        v0: [0.0; 3],
                        inputs: vec![[0.5, 0.0, 0.0]; 3],
                        steps: 5,
                    },
                    prediction: prediction.clone(),
                }),
                solves: vec![SolveSample {
                    uav: 3,
                    solve: Solve::Dmpc(DmpcSolve { t: 1.0, iterations: 12, ok: true, relaxed: false, cost: 3.5 }),
                    wall_ms: 0.1,
                }],
                unresolved: Vec::new(),
                unmet: Vec::new(),
                messages: counts,
                delay_check: planner::DelayCheck::default(),
                tick_ms: 0.2,
                problems: Vec::new(),
            },
            keys: CellKeys::default(),
        }),
        Body::Done(Done { id: 4, step: 9, outcome: Outcome::default(), keys: CellKeys::default() }),
        Body::Say(Broadcast::Plan(plan.clone())),
        Body::Say(Broadcast::Prediction(prediction.clone())),
        Body::Fetch(Fetch { id: 2, step: 7, wanted: vec![Said { from: 3, t: 0.6 }] }),
        Body::Kept(Kept { step: 7, broadcasts: vec![Broadcast::Plan(plan)] }),
        Body::Ready(Ready {
            id: 5,
            pid: 1234,
            instance: 1_766_000_000_000_000,
            mission: MissionDigest::of(
                "configs/urban.toml",
                &[("params.v_max".into(), "6.0".into()), ("uav".into(), "[]".into())],
            ),
        }),
        Body::Control(Control::Start),
        Body::Control(Control::Shutdown { reason: "done".into() }),
        Body::Control(Control::Refused { uav: 5, instance: 7, why: "another mission".into() }),
    ]
}

/// A body in the envelope its sender would put it in.
pub fn sealed(body: Body) -> Envelope {
    let sender = match &body {
        Body::Done(d) => Sender::Uav(d.id),
        Body::Ready(r) => Sender::Uav(r.id),
        Body::Fetch(f) => Sender::Uav(f.id),
        Body::Say(b) => Sender::Uav(b.sender()),
        Body::Sense(_) | Body::Control(_) | Body::Kept(_) => Sender::World,
    };
    Envelope { mission: "urban-7".into(), sender, seq: 1_765_000_000_000_000, t: 0.7, body }
}
