//! A receiver's door: every payload a program takes off the network is decoded and passed
//! through its `proto::Gate` here, and the first refusal of each sender and reason is logged
//! (the rest only counted by the caller), so world-sim and the agents refuse alike.

use std::collections::BTreeSet;

use proto::{Body, Channel, Envelope, Gate, Keys, Reject, Sender, decode};
use tracing::warn;

use crate::log::Repeats;

/// Why a payload was not let in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// It does not decode (`messages.malformed`).
    Malformed,
    /// It decodes but the gate refused it (`messages.rejected`).
    Rejected(Reject),
}

/// One program's door: the mission's keys and the gate.
#[derive(Debug, Clone)]
pub struct Door {
    keys: Keys,
    gate: Gate,
    /// The senders and reasons already logged.
    told: BTreeSet<(Sender, Reject)>,
    /// Malformed payloads, per key: logged at the 1st, 10th, 100th, ... with the count.
    malformed: Repeats,
}

impl Door {
    pub fn new(keys: &Keys, mission: &str) -> Door {
        Door { keys: keys.clone(), gate: Gate::new(mission), told: BTreeSet::new(), malformed: Repeats::default() }
    }

    /// The body of a payload from `key` on `channel`, dated at most `latest`, or why not. A
    /// malformed payload is logged at the 1st, 10th, 100th, ... on its key (there is no sender to
    /// group by); a refusal once per sender and reason.
    pub fn admit(&mut self, channel: Channel, key: &str, bytes: &[u8], latest: f64) -> Result<Body, Refused> {
        self.admit_envelope(channel, key, bytes, latest).map(|e| e.body)
    }

    /// [`Door::admit`], the whole envelope: with the date the sender put on it (its mission time
    /// when it sent it) and its sequence number.
    pub fn admit_envelope(
        &mut self,
        channel: Channel,
        key: &str,
        bytes: &[u8],
        latest: f64,
    ) -> Result<Envelope, Refused> {
        let envelope = decode(bytes).map_err(|e| {
            if let Some(count) = self.malformed.tell(key) {
                warn!(key, count, "dropped a malformed message: {e}");
            }
            Refused::Malformed
        })?;
        match self.gate.admit(channel, self.keys.uav_of(key), &envelope, latest) {
            Ok(()) => Ok(envelope),
            Err(why) => {
                if self.told.insert((envelope.sender, why)) {
                    warn!(
                        key,
                        sender = %envelope.sender,
                        seq = envelope.seq,
                        t = envelope.t,
                        reason = ?why,
                        "dropped a message from {}: {why}; more like it are counted in metrics.json, not logged",
                        envelope.sender
                    );
                }
                Err(Refused::Rejected(why))
            }
        }
    }
}
