//! Every message on the wire, its versioned postcard encoding, and the key expressions. No logic.
//!
//! A payload is two bytes of protocol version (little endian) followed by the
//! postcard encoding of a [`Body`]. Decoding never panics: a short, foreign,
//! other-version or malformed payload is a [`DecodeError`] for the receiver to
//! count and drop.

use brain::{Broadcast, Outcome, Sensed};
use serde::{Deserialize, Serialize};

/// Bumped whenever a message changes shape (2: `Sense` carries `Sensed`, `Done` an `Outcome`;
/// 3: `Sensed` carries the bodies seen, outcomes the unresolved and unmet reports; 4: outcomes
/// carry the tick's time; 5: the DMPC's miss reasons).
pub const PROTOCOL_VERSION: u16 = 5;

/// What one UAV senses at one lockstep instant, from world-sim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sense {
    /// The instant's index.
    pub step: u64,
    /// The planner's input, as the in-process runner passes it.
    pub sensed: Sensed,
    /// The UAVs that broadcast at the previous instant: wait for those broadcasts (their `t` is
    /// that instant's) before stepping.
    pub expect: Vec<u32>,
    /// The instant's plans are the last: the mission ends after this instant.
    pub last: bool,
}

/// An agent's outcome of one instant, to world-sim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Done {
    pub id: u32,
    pub step: u64,
    /// Exactly what the in-process runner would apply (its broadcast also went out on the plan key).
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
    /// A plan (tau-G) or a prediction (DMPC), on the sender's plan key.
    Broadcast(Broadcast),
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

pub fn encode(body: &Body) -> Vec<u8> {
    let mut out = PROTOCOL_VERSION.to_le_bytes().to_vec();
    // Serializing plain data into a Vec cannot fail.
    out.extend(postcard::to_stdvec(body).unwrap_or_default());
    out
}

pub fn decode(bytes: &[u8]) -> Result<Body, DecodeError> {
    let Some((head, rest)) = bytes.split_first_chunk::<2>() else { return Err(DecodeError::Short(bytes.len())) };
    let got = u16::from_le_bytes(*head);
    if got != PROTOCOL_VERSION {
        return Err(DecodeError::Version { got });
    }
    let (body, tail) = postcard::take_from_bytes::<Body>(rest).map_err(|e| DecodeError::Malformed(e.to_string()))?;
    if !tail.is_empty() {
        return Err(DecodeError::Malformed(format!("{} trailing bytes", tail.len())));
    }
    Ok(body)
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

    /// One agent's plans, to its neighbours.
    pub fn plan(&self, id: u32) -> String {
        format!("{}/plan/{id}", self.root)
    }

    pub fn plans(&self) -> String {
        format!("{}/plan/*", self.root)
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

    /// The UAV id at the end of a key of this mission, e.g. `.../plan/3` → 3.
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
        assert_eq!(k.plan(3), "tauswarm/urban-42/plan/3");
        assert_eq!(k.uav_of(&k.plan(3)), Some(3));
        assert_eq!(k.uav_of("tauswarm/other/plan/3"), None);
        assert_eq!(k.uav_of(&k.alive_world()), None);
        assert!(Keys::new("a/b").is_err() && Keys::new("").is_err() && Keys::new("x*").is_err());
    }
}
