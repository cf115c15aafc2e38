//! Every message round-trips; garbage, truncation and other versions are errors, never panics;
//! the gate takes each sender's messages once, in order, on its own keys.

mod samples;

use brain::{Broadcast, Outcome, Rejected, Sensed};
use glam::DVec3;
use proto::{
    Body, Channel, Control, DecodeError, Done, Envelope, Gate, MissionDigest, PROTOCOL_VERSION, Ready, Reject, Sender,
    Sense, Stamp, decode, encode,
};
use samples::{samples, sealed};

#[test]
fn every_message_round_trips() {
    for body in samples() {
        let envelope = sealed(body);
        let bytes = encode(&envelope);
        assert_eq!(&bytes[..2], &PROTOCOL_VERSION.to_le_bytes());
        assert_eq!(decode(&bytes), Ok(envelope));
    }
}

#[test]
fn garbage_is_an_error_not_a_panic() {
    assert_eq!(decode(&[]), Err(DecodeError::Short(0)));
    assert_eq!(decode(&[1]), Err(DecodeError::Short(1)));
    assert!(matches!(decode(&[9, 9, 0]), Err(DecodeError::Version { got: 2313 })));
    assert!(decode(b"hello, world").is_err());
    for body in samples() {
        let bytes = encode(&sealed(body));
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

fn say(id: u32) -> Body {
    Body::Say(Broadcast::Plan(planner::PlanMessage {
        id,
        version: 1,
        t: 0.1,
        position: [0.0; 3],
        segments: Vec::new(),
    }))
}

fn done_of(id: u32, step: u64) -> Body {
    Body::Done(Done { id, step, outcome: Outcome::default(), keys: Default::default() })
}

#[test]
fn the_gate_takes_each_message_once_and_in_order() {
    let mut stamp = Stamp::new("urban-7", Sender::Uav(2), 100);
    let mut gate = Gate::new("urban-7");
    let first = decode(&stamp.seal(0.1, done_of(2, 1))).unwrap();
    let second = decode(&stamp.seal(0.2, done_of(2, 2))).unwrap();
    assert_eq!((first.seq, second.seq), (100, 101), "one number per message");
    assert_eq!(gate.admit(Channel::Done, Some(2), &first, 0.3), Ok(()));
    assert_eq!(gate.admit(Channel::Done, Some(2), &second, 0.3), Ok(()));
    assert_eq!(gate.admit(Channel::Done, Some(2), &second, 0.3), Err(Reject::Duplicate));
    assert_eq!(gate.admit(Channel::Done, Some(2), &first, 0.3), Err(Reject::Stale), "a replay");
    // Per channel: world-sim's control key keeps an order of its own beside its sense keys.
    let mut world = Stamp::new("urban-7", Sender::World, 50);
    let control = decode(&world.seal(0.1, Body::Control(Control::Start))).unwrap();
    let sense = decode(&world.seal(0.1, sense_body())).unwrap();
    assert_eq!(gate.admit(Channel::Sense, Some(2), &sense, 0.3), Ok(()));
    assert_eq!(gate.admit(Channel::Control, None, &control, 0.3), Ok(()), "older, but on another key");
    // A restarted sender starts above its old numbers and is believed again.
    let mut restarted = Stamp::new("urban-7", Sender::Uav(2), 10_000);
    let again = decode(&restarted.seal(0.3, done_of(2, 3))).unwrap();
    assert_eq!(gate.admit(Channel::Done, Some(2), &again, 0.3), Ok(()));
}

#[test]
fn the_gate_refuses_what_does_not_belong() {
    let mut gate = Gate::new("urban-7");
    let msg = |mission: &str, sender: Sender, t: f64, body: Body| Envelope {
        mission: mission.into(),
        sender,
        seq: 1,
        t,
        body,
    };
    // Another mission, a sender other than the key's, a body naming someone else, a body that
    // does not belong on the key, world-sim's keys from a UAV.
    for (channel, key, e) in [
        (Channel::Done, Some(2), msg("other", Sender::Uav(2), 0.1, done_of(2, 1))),
        (Channel::Done, Some(2), msg("urban-7", Sender::Uav(3), 0.1, done_of(3, 1))),
        (Channel::Done, Some(2), msg("urban-7", Sender::Uav(2), 0.1, done_of(3, 1))),
        (Channel::Done, Some(2), msg("urban-7", Sender::Uav(2), 0.1, Body::Control(Control::Start))),
        (
            Channel::Done,
            None,
            msg(
                "urban-7",
                Sender::Uav(2),
                0.1,
                Body::Ready(Ready { id: 2, pid: 1, instance: 1, mission: MissionDigest::of("a.toml", &[]) }),
            ),
        ),
        (Channel::Control, None, msg("urban-7", Sender::Uav(2), 0.1, Body::Control(Control::Start))),
        (Channel::Sense, Some(1), msg("urban-7", Sender::Uav(1), 0.1, Body::Control(Control::Start))),
        // On a cell key: another's plan, a gone notice (only world-sim says who is gone), a Done.
        (Channel::Plan, Some(2), msg("urban-7", Sender::Uav(2), 0.1, say(3))),
        (Channel::Plan, Some(2), msg("urban-7", Sender::Uav(2), 0.1, Body::Say(Broadcast::Gone { id: 2, t: 0.1 }))),
        (Channel::Plan, Some(2), msg("urban-7", Sender::Uav(2), 0.1, done_of(2, 1))),
        (Channel::Sense, None, msg("urban-7", Sender::Uav(2), 0.1, say(2))),
    ] {
        assert_eq!(gate.admit(channel, key, &e, 1.0), Err(Reject::Mismatched), "{e:?}");
    }
    // Dated after what the receiver accepts (or not a time at all).
    for t in [1.5, f64::NAN, f64::INFINITY] {
        let e = msg("urban-7", Sender::Uav(2), t, done_of(2, 1));
        assert_eq!(gate.admit(Channel::Done, Some(2), &e, 1.0), Err(Reject::Future), "{t}");
    }
    // A plan on its sender's cell key is taken, a replay too: only world-sim's naming counts.
    let e = msg("urban-7", Sender::Uav(2), 0.1, say(2));
    assert_eq!(gate.admit(Channel::Plan, Some(2), &e, 1.0), Ok(()));
    assert_eq!(gate.admit(Channel::Plan, Some(2), &e, 1.0), Ok(()));
    // None of the refusals moved the sequence: the real message is still taken.
    let e = msg("urban-7", Sender::World, 0.1, Body::Control(Control::Start));
    assert_eq!(gate.admit(Channel::Control, None, &e, 1.0), Ok(()));
    let mut counts = Rejected::default();
    for r in [Reject::Stale, Reject::Duplicate, Reject::Mismatched, Reject::Future, Reject::Stale] {
        r.count(&mut counts);
    }
    assert_eq!(counts, Rejected { stale: 2, duplicate: 1, mismatched: 1, future: 1 });
    assert_eq!(counts.total(), 5);
}

fn sense_body() -> Body {
    let sensed =
        Sensed { t: 0.1, p: DVec3::ZERO, v: DVec3::ZERO, target: None, points: Vec::new(), bodies: Vec::new() };
    Body::Sense(Sense {
        step: 1,
        sensed,
        heard: Vec::new(),
        named_since: 0.0,
        rebroadcast: planner::Rebroadcast::OnChange,
        delay_bound: 0.0,
        last: false,
    })
}

#[test]
fn a_mission_digest_names_the_first_setting_that_differs() {
    let s = |pairs: &[(&str, &str)]| -> Vec<(String, String)> {
        pairs.iter().map(|(p, v)| (p.to_string(), v.to_string())).collect()
    };
    let ours = MissionDigest::of("a.toml", &s(&[("params.v_max", "6.0"), ("uav", "[1, 2]"), ("--solver", "sqp")]));
    let same = MissionDigest::of("b.toml", &s(&[("params.v_max", "6.0"), ("uav", "[1, 2]"), ("--solver", "sqp")]));
    assert_eq!(ours.whole, same.whole, "the file's name is not the mission");
    assert_eq!(ours.first_difference(&same), None);
    assert_eq!(ours.hex().len(), 16);
    let other = MissionDigest::of("b.toml", &s(&[("params.v_max", "6.0"), ("uav", "[1, 3]"), ("--solver", "pso")]));
    assert_ne!(ours.whole, other.whole);
    assert_eq!(ours.first_difference(&other).as_deref(), Some("uav"));
    let more = MissionDigest::of(
        "b.toml",
        &s(&[("params.v_max", "6.0"), ("uav", "[1, 2]"), ("--solver", "sqp"), ("comm.loss", "0.1")]),
    );
    assert_eq!(ours.first_difference(&more).as_deref(), Some("comm.loss"));
    assert_eq!(more.first_difference(&ours).as_deref(), Some("comm.loss"));
    // A value moved to another setting is a difference: paths are hashed into the whole.
    let moved = MissionDigest::of("a.toml", &s(&[("params.a_max", "6.0")]));
    let unmoved = MissionDigest::of("a.toml", &s(&[("params.v_max", "6.0")]));
    assert_ne!(moved.whole, unmoved.whole);
}
