//! Every message round-trips; garbage, truncation and other versions are errors, never panics.

use brain::{Broadcast, Fly, Messages, Outcome, Sensed, Solve, SolveSample};
use glam::DVec3;
use planner::{
    Conflict, DmpcSolve, DmpcTrack, Party, PlanMessage, PredictionMessage, Reason, Shape, SolveReport, TargetSeen,
    Unmet, UnmetReason, Unresolved, Violation,
};
use proto::{Body, Control, DecodeError, Done, PROTOCOL_VERSION, Ready, Sense, decode, encode};
use taug::TrajectoryParams;

fn samples() -> Vec<Body> {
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
    let counts = Messages { sent: 1, received: 2, out_of_range: 3, malformed: 0 };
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
            expect: vec![2, 3],
            last: false,
        }),
        Body::Broadcast(Broadcast::Plan(plan.clone())),
        Body::Broadcast(Broadcast::Prediction(prediction.clone())),
        Body::Done(Done {
            id: 2,
            step: 7,
            outcome: Outcome {
                fly: Some(Fly::Plan(plan)),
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
                unmet: vec![Unmet { task: 0, t: 0.7, reason: UnmetReason::InTheWay(Party::Obstacle) }],
                messages: counts,
                tick_ms: 0.6,
                problems: Vec::new(),
            },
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
                    prediction,
                }),
                solves: vec![SolveSample {
                    uav: 3,
                    solve: Solve::Dmpc(DmpcSolve { t: 1.0, iterations: 12, ok: true, relaxed: false, cost: 3.5 }),
                    wall_ms: 0.1,
                }],
                unresolved: Vec::new(),
                unmet: Vec::new(),
                messages: counts,
                tick_ms: 0.2,
                problems: Vec::new(),
            },
        }),
        Body::Done(Done { id: 4, step: 9, outcome: Outcome::default() }),
        Body::Ready(Ready { id: 5, pid: 1234 }),
        Body::Control(Control::Start),
        Body::Control(Control::Shutdown { reason: "done".into() }),
    ]
}

#[test]
fn every_message_round_trips() {
    for body in samples() {
        let bytes = encode(&body);
        assert_eq!(&bytes[..2], &PROTOCOL_VERSION.to_le_bytes());
        assert_eq!(decode(&bytes), Ok(body));
    }
}

#[test]
fn garbage_is_an_error_not_a_panic() {
    assert_eq!(decode(&[]), Err(DecodeError::Short(0)));
    assert_eq!(decode(&[1]), Err(DecodeError::Short(1)));
    assert!(matches!(decode(&[9, 9, 0]), Err(DecodeError::Version { got: 2313 })));
    assert!(decode(b"hello, world").is_err());
    for body in samples() {
        let bytes = encode(&body);
        for cut in 2..bytes.len() {
            assert!(decode(&bytes[..cut]).is_err(), "truncated at {cut}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode(&longer).is_err());
    }
    // Random bytes with the right version: never a panic.
    let mut seed: u64 = 1;
    for len in 0..2000 {
        let mut bytes = PROTOCOL_VERSION.to_le_bytes().to_vec();
        for _ in 0..(len % 97) {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            bytes.push((seed >> 56) as u8);
        }
        let _ = decode(&bytes);
    }
}
