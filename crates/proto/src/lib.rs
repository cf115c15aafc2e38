//! Every message on the wire, its versioned postcard encoding, the checks a receiver applies
//! before believing one, and the key expressions.
//!
//! A payload is two bytes of protocol version (little endian) followed by the
//! postcard encoding of an [`Envelope`]: the mission id, the sender, a sequence
//! number that only grows per sender, the simulated time the message is valid
//! for, and the [`Body`]. Decoding never panics: a short, foreign,
//! other-version or malformed payload is a [`DecodeError`] for the receiver to
//! count and drop. A well-formed one then passes a [`Gate`], which drops
//! replays, duplicates, mismatched ids and messages dated in the future.

use std::collections::BTreeMap;

use brain::{Broadcast, Outcome, Rejected, Sensed};
use planner::Rebroadcast;
use serde::{Deserialize, Serialize};

/// Bumped whenever a message changes shape (2: `Sense` carries `Sensed`, `Done` an `Outcome`;
/// 3: `Sensed` carries the bodies seen, outcomes the unresolved and unmet reports; 4: outcomes
/// carry the tick's time; 5: the DMPC's miss reasons; 6: every body travels in an `Envelope`;
/// 7: world-sim is the radio: a `Sense` carries the broadcasts heard, no agent puts on `plan/*`;
/// 8: a `Sense` says how to rebroadcast, the radio hands plans over and says who is gone).
pub const PROTOCOL_VERSION: u16 = 8;

/// What one UAV senses at one lockstep instant, from world-sim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sense {
    /// The instant's index.
    pub step: u64,
    /// The planner's input, as the in-process runner passes it.
    pub sensed: Sensed,
    /// The broadcasts this UAV's radio heard since the previous instant (the channel model
    /// decides which, and when: see `world::Radio`), in sender order.
    pub heard: Vec<Broadcast>,
    /// How the planner broadcasts its plan again on world-sim's radio (a lossy one needs the
    /// plan in force every sampling instant): the same as the in-process runner tells it.
    pub rebroadcast: Rebroadcast,
    /// The instant's plans are the last: the mission ends after this instant.
    pub last: bool,
}

/// An agent's outcome of one instant, to world-sim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Done {
    pub id: u32,
    pub step: u64,
    /// Exactly what the in-process runner would apply; its broadcast goes on world-sim's radio.
    pub outcome: Outcome,
}

/// An agent is up and subscribed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Ready {
    pub id: u32,
    pub pid: u32,
}

/// World-sim to everyone.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Control {
    /// Start flying: every expected agent is ready.
    Start,
    /// The mission is over (completed, or stopped for `reason`): leave.
    Shutdown { reason: String },
}

/// Every message body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Body {
    Sense(Sense),
    Done(Done),
    Ready(Ready),
    Control(Control),
}

/// Why a payload was dropped.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("payload of {0} bytes is too short for a tauswarm message")]
    Short(usize),
    #[error("protocol version {got}, this build speaks {PROTOCOL_VERSION}")]
    Version { got: u16 },
    #[error("malformed payload: {0}")]
    Malformed(String),
}

/// Who sent a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Sender {
    World,
    Uav(u32),
}

impl std::fmt::Display for Sender {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Sender::World => f.write_str("world-sim"),
            Sender::Uav(id) => write!(f, "UAV {id}"),
        }
    }
}

/// What every payload carries around its body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// The mission id that names the keys.
    pub mission: String,
    pub sender: Sender,
    /// Strictly increasing over every message the sender sends, on every key.
    pub seq: u64,
    /// The simulated time the message is valid for, s.
    pub t: f64,
    pub body: Body,
}

pub fn encode(envelope: &Envelope) -> Vec<u8> {
    let mut out = PROTOCOL_VERSION.to_le_bytes().to_vec();
    // Serializing plain data into a Vec cannot fail.
    out.extend(postcard::to_stdvec(envelope).unwrap_or_default());
    out
}

pub fn decode(bytes: &[u8]) -> Result<Envelope, DecodeError> {
    let Some((head, rest)) = bytes.split_first_chunk::<2>() else { return Err(DecodeError::Short(bytes.len())) };
    let got = u16::from_le_bytes(*head);
    if got != PROTOCOL_VERSION {
        return Err(DecodeError::Version { got });
    }
    let (envelope, tail) =
        postcard::take_from_bytes::<Envelope>(rest).map_err(|e| DecodeError::Malformed(e.to_string()))?;
    if !tail.is_empty() {
        return Err(DecodeError::Malformed(format!("{} trailing bytes", tail.len())));
    }
    Ok(envelope)
}

/// A sender's side: seals each body with the mission, the sender and the next sequence number.
#[derive(Debug, Clone)]
pub struct Stamp {
    mission: String,
    sender: Sender,
    next: u64,
}

impl Stamp {
    /// `first` is the first sequence number. A restarted sender must start above the numbers it
    /// used before, or its messages are stale: the programs start from the wall clock's
    /// microseconds.
    pub fn new(mission: &str, sender: Sender, first: u64) -> Stamp {
        Stamp { mission: mission.to_string(), sender, next: first }
    }

    pub fn seal(&mut self, t: f64, body: Body) -> Vec<u8> {
        let seq = self.next;
        self.next = self.next.saturating_add(1);
        encode(&Envelope { mission: self.mission.clone(), sender: self.sender, seq, t, body })
    }
}

/// The key a message arrived on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Channel {
    /// `sense/<uav>`: world-sim to one agent.
    Sense,
    /// `done/<uav>`: one agent to world-sim.
    Done,
    /// `control`: world-sim to everyone.
    Control,
}

impl Channel {
    /// Who may send on this channel's key, given the UAV id the key ends in.
    fn owner(self, key_uav: Option<u32>) -> Option<Sender> {
        match self {
            Channel::Sense | Channel::Control => Some(Sender::World),
            Channel::Done => key_uav.map(Sender::Uav),
        }
    }

    /// The bodies that belong on this channel, and the UAV id a body names (if any).
    fn carries(self, body: &Body) -> Option<Option<u32>> {
        match (self, body) {
            (Channel::Sense, Body::Sense(_)) | (Channel::Control, Body::Control(_)) => Some(None),
            (Channel::Done, Body::Done(d)) => Some(Some(d.id)),
            (Channel::Done, Body::Ready(r)) => Some(Some(r.id)),
            _ => None,
        }
    }
}

/// Why a well-formed message was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, thiserror::Error)]
pub enum Reject {
    #[error("stale (older than the last message taken from this sender)")]
    Stale,
    #[error("duplicate (the same sequence number as the last message taken)")]
    Duplicate,
    #[error("mismatched (another mission, or a sender other than the key's)")]
    Mismatched,
    #[error("dated in the future")]
    Future,
}

impl Reject {
    /// Counts this refusal.
    pub fn count(self, into: &mut Rejected) {
        match self {
            Reject::Stale => into.stale += 1,
            Reject::Duplicate => into.duplicate += 1,
            Reject::Mismatched => into.mismatched += 1,
            Reject::Future => into.future += 1,
        }
    }
}

/// A receiver's side: admits a decoded message or says why not, remembering the last sequence
/// number taken per sender and channel (Zenoh orders one key's messages, not several keys').
#[derive(Debug, Clone)]
pub struct Gate {
    mission: String,
    last: BTreeMap<(Sender, Channel), u64>,
}

impl Gate {
    pub fn new(mission: &str) -> Gate {
        Gate { mission: mission.to_string(), last: BTreeMap::new() }
    }

    /// `key_uav` is the UAV id the key ends in (None on world-sim's keys); `latest` is the
    /// latest simulated time the receiver accepts a message for.
    pub fn admit(
        &mut self,
        channel: Channel,
        key_uav: Option<u32>,
        envelope: &Envelope,
        latest: f64,
    ) -> Result<(), Reject> {
        let owner = channel.owner(key_uav).ok_or(Reject::Mismatched)?;
        let named = channel.carries(&envelope.body).ok_or(Reject::Mismatched)?;
        let body_ok = match (named, owner) {
            (Some(id), Sender::Uav(k)) => id == k,
            (None, Sender::World) => true,
            _ => false,
        };
        if envelope.mission != self.mission || envelope.sender != owner || !body_ok {
            return Err(Reject::Mismatched);
        }
        // NaN is no time at all: refused with the future.
        if envelope.t.is_nan() || envelope.t > latest {
            return Err(Reject::Future);
        }
        match self.last.get(&(owner, channel)) {
            Some(&last) if envelope.seq < last => return Err(Reject::Stale),
            Some(&last) if envelope.seq == last => return Err(Reject::Duplicate),
            _ => {}
        }
        self.last.insert((owner, channel), envelope.seq);
        Ok(())
    }
}

/// Why a mission id cannot name keys.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("mission id {0:?}: use 1 to 64 of A-Z a-z 0-9 - _")]
pub struct BadMissionId(pub String);

/// The key expressions of one mission: `tauswarm/<mission>/<kind>/<uav>`.
///
/// Namespaced so several missions (and parallel tests) share a Zenoh network without crosstalk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    root: String,
}

impl Keys {
    pub fn new(mission: &str) -> Result<Keys, BadMissionId> {
        let ok = !mission.is_empty()
            && mission.len() <= 64
            && mission.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok {
            return Err(BadMissionId(mission.to_string()));
        }
        Ok(Keys { root: format!("tauswarm/{mission}") })
    }

    pub fn root(&self) -> &str {
        &self.root
    }

    /// World-sim to one agent.
    pub fn sense(&self, id: u32) -> String {
        format!("{}/sense/{id}", self.root)
    }

    /// One agent's outcomes and readiness, to world-sim.
    pub fn done(&self, id: u32) -> String {
        format!("{}/done/{id}", self.root)
    }

    pub fn dones(&self) -> String {
        format!("{}/done/*", self.root)
    }

    pub fn control(&self) -> String {
        format!("{}/control", self.root)
    }

    /// Liveliness tokens: `alive/<uav>` for agents, `alive/world` for world-sim.
    pub fn alive(&self, id: u32) -> String {
        format!("{}/alive/{id}", self.root)
    }

    pub fn alive_world(&self) -> String {
        format!("{}/alive/world", self.root)
    }

    pub fn alives(&self) -> String {
        format!("{}/alive/*", self.root)
    }

    /// The UAV id at the end of a key of this mission, e.g. `.../done/3` → 3.
    pub fn uav_of(&self, key: &str) -> Option<u32> {
        key.strip_prefix(&self.root)?.rsplit('/').next()?.parse().ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_namespaced_and_ids_parse() {
        let k = Keys::new("urban-42").unwrap();
        assert_eq!(k.done(3), "tauswarm/urban-42/done/3");
        assert_eq!(k.uav_of(&k.done(3)), Some(3));
        assert_eq!(k.uav_of("tauswarm/other/done/3"), None);
        assert_eq!(k.uav_of(&k.alive_world()), None);
        assert!(Keys::new("a/b").is_err() && Keys::new("").is_err() && Keys::new("x*").is_err());
    }
}
