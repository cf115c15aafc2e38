//! Every message round-trips; garbage, truncation and other versions are errors, never panics.

use planner::{PlanMessage, Reason, Shape, SolveReport};
use proto::{Body, Control, Counts, DecodeError, Done, PROTOCOL_VERSION, Ready, Sense, Solve, decode, encode};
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
    vec![
        Body::Sense(Sense {
            step: 7,
            t: 0.7,
            p: [1.0, 2.0, -20.0],
            v: [0.0; 3],
            target: Some((1, [3.0; 3], [1.0, 0.0, 0.0])),
            points: vec![[5.0, 5.0, -20.0]; 3],
            expect: vec![2, 3],
            last: false,
        }),
        Body::Plan(PlanMessage { id: 2, version: 4, t: 0.6, position: [1.0; 3], segments: vec![seg, seg] }),
        Body::Done(Done {
            id: 2,
            step: 7,
            plan: Some(vec![seg]),
            dmpc: None,
            published: Some(4),
            solves: vec![Solve {
                report: SolveReport {
                    t: 0.7,
                    reason: Reason::Conflict,
                    shape: Shape::Via,
                    evaluations: 80,
                    iterations: 9,
                    cost: 1.2,
                    feasible: true,
                },
                wall_ms: 0.4,
            }],
            unresolved: 1,
            counts: Counts { sent: 1, received: 2, out_of_range: 3, malformed: 0 },
        }),
        Body::Ready(Ready { id: 5, pid: 1234 }),
        Body::Prediction(planner::PredictionMessage {
            id: 3,
            t: 1.0,
            h: 0.5,
            position: [1.0; 3],
            positions: vec![[2.0; 3]; 5],
        }),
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
