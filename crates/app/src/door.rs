//! A receiver's door: every payload a program takes off the network is decoded and passed
//! through its `proto::Gate` here, and the first refusal of each sender and reason is logged
//! (the rest only counted by the caller), so world-sim and the agents refuse alike.

use std::collections::BTreeSet;

use proto::{Body, Channel, Gate, Keys, Reject, Sender, decode};

/// Why a payload was not let in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// It does not decode (`messages.malformed`).
    Malformed,
    /// It decodes but the gate refused it (`messages.rejected`).
    Rejected(Reject),
}

/// One program's door: its name for the logs, the mission's keys and the gate.
#[derive(Debug, Clone)]
pub struct Door {
    prog: String,
    keys: Keys,
    gate: Gate,
    /// The senders and reasons already logged.
    told: BTreeSet<(Sender, Reject)>,
}

impl Door {
    pub fn new(prog: &str, keys: &Keys, mission: &str) -> Door {
        Door { prog: prog.to_string(), keys: keys.clone(), gate: Gate::new(mission), told: BTreeSet::new() }
    }

    /// The body of a payload from `key` on `channel`, dated at most `latest`, or why not. Every
    /// malformed payload is logged (there is no sender to group by); a refusal once per sender
    /// and reason.
    pub fn admit(&mut self, channel: Channel, key: &str, bytes: &[u8], latest: f64) -> Result<Body, Refused> {
        let envelope = decode(bytes).map_err(|e| {
            eprintln!("{}: warning: dropped a malformed message on {key}: {e}", self.prog);
            Refused::Malformed
        })?;
        match self.gate.admit(channel, self.keys.uav_of(key), &envelope, latest) {
            Ok(()) => Ok(envelope.body),
            Err(why) => {
                if self.told.insert((envelope.sender, why)) {
                    eprintln!(
                        "{}: warning: dropped a message from {} on {key} (seq {}, t = {:.2} s): {why}; \
                         more like it are counted in metrics.json, not logged",
                        self.prog, envelope.sender, envelope.seq, envelope.t
                    );
                }
                Err(Refused::Rejected(why))
            }
        }
    }
}
