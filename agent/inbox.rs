//! The agent's lockstep inbox: the instant world-sim asked it to step, and the broadcasts heard,
//! until that instant is ready (every broadcast it expects has arrived).
//!
//! No clock here: the event loop decides when waiting has lasted long enough and forces the step.

use std::collections::BTreeMap;

use brain::Broadcast;
use proto::Sense;

/// Broadcasts older than this before the instant being stepped are dropped, s: a broadcast is
/// only ever used at the instant after its own.
const KEEP: f64 = 1.0;

/// An instant ready to step.
#[derive(Debug, Clone, PartialEq)]
pub struct Ready {
    pub sense: Sense,
    /// What was broadcast at the previous instant, in sender order (as in process).
    pub inbox: Vec<Broadcast>,
    /// Expected senders whose broadcasts had not arrived when the step was forced.
    pub missing: Vec<u32>,
}

#[derive(Debug, Clone, Default)]
pub struct Inbox {
    /// This UAV's id: its own broadcast is never waited for.
    id: u32,
    /// Broadcasts heard, by sender and the bits of the instant they were sent at.
    heard: BTreeMap<(u32, u64), Broadcast>,
    pending: Option<Sense>,
    /// The time of the last instant stepped.
    prev_t: Option<f64>,
}

impl Inbox {
    pub fn new(id: u32) -> Inbox {
        Inbox { id, ..Inbox::default() }
    }

    /// world-sim asks for a step; a newer request replaces one still waiting.
    pub fn sense(&mut self, s: Sense) {
        self.pending = Some(s);
    }

    pub fn hear(&mut self, b: Broadcast) {
        self.heard.insert((b.sender(), b.t().to_bits()), b);
    }

    pub fn is_waiting(&self) -> bool {
        self.pending.is_some()
    }

    /// The expected senders whose broadcasts of the previous instant have not arrived.
    pub fn missing(&self) -> Vec<u32> {
        let (Some(s), Some(pt)) = (&self.pending, self.prev_t) else { return Vec::new() };
        s.expect.iter().copied().filter(|j| *j != self.id && !self.heard.contains_key(&(*j, pt.to_bits()))).collect()
    }

    /// The pending instant with its inbox, once nothing is missing or when `force`d.
    pub fn take(&mut self, force: bool) -> Option<Ready> {
        self.pending.as_ref()?;
        let missing = self.missing();
        if !missing.is_empty() && !force {
            return None;
        }
        let sense = self.pending.take()?;
        let inbox: Vec<Broadcast> = match self.prev_t {
            Some(pt) => self.heard.iter().filter(|((_, b), _)| *b == pt.to_bits()).map(|(_, m)| m.clone()).collect(),
            None => Vec::new(),
        };
        let t = sense.sensed.t;
        self.heard.retain(|(_, b), _| f64::from_bits(*b) > t - KEEP);
        self.prev_t = Some(t);
        Some(Ready { sense, inbox, missing })
    }
}

#[cfg(test)]
mod tests {
    use brain::Sensed;
    use glam::DVec3;
    use planner::PlanMessage;

    use super::*;

    fn sense(step: u64, t: f64, expect: &[u32]) -> Sense {
        let sensed = Sensed { t, p: DVec3::ZERO, v: DVec3::ZERO, target: None, points: Vec::new(), bodies: Vec::new() };
        Sense { step, sensed, expect: expect.to_vec(), last: false }
    }

    fn plan(id: u32, t: f64) -> Broadcast {
        Broadcast::Plan(PlanMessage { id, version: 1, t, position: [0.0; 3], segments: Vec::new() })
    }

    #[test]
    fn the_first_instant_waits_for_nobody() {
        let mut inbox = Inbox::new(1);
        inbox.sense(sense(0, 0.0, &[1, 2, 3]));
        let r = inbox.take(false).unwrap();
        assert!(r.inbox.is_empty() && r.missing.is_empty());
        assert!(inbox.take(false).is_none(), "nothing pending any more");
    }

    #[test]
    fn an_instant_waits_for_the_expected_broadcasts_of_the_previous_one() {
        let mut inbox = Inbox::new(2);
        inbox.sense(sense(0, 0.0, &[]));
        inbox.take(false).unwrap();
        inbox.sense(sense(1, 0.1, &[1, 2, 3]));
        inbox.hear(plan(3, 0.0));
        assert_eq!(inbox.missing(), vec![1], "its own broadcast is not waited for");
        assert!(inbox.take(false).is_none());
        inbox.hear(plan(1, 0.0));
        inbox.hear(plan(4, 0.1)); // early for the next instant: kept, not delivered now
        let r = inbox.take(false).unwrap();
        assert_eq!(r.inbox.iter().map(Broadcast::sender).collect::<Vec<_>>(), vec![1, 3], "sender order");
        inbox.sense(sense(2, 0.2, &[4]));
        assert_eq!(inbox.take(false).unwrap().inbox, vec![plan(4, 0.1)]);
    }

    #[test]
    fn a_forced_step_names_what_did_not_arrive() {
        let mut inbox = Inbox::new(1);
        inbox.sense(sense(0, 0.0, &[]));
        inbox.take(false).unwrap();
        inbox.sense(sense(1, 0.1, &[2, 3]));
        inbox.hear(plan(2, 0.0));
        let r = inbox.take(true).unwrap();
        assert_eq!((r.missing, r.inbox.len()), (vec![3], 1));
    }

    #[test]
    fn old_broadcasts_are_forgotten() {
        let mut inbox = Inbox::new(1);
        inbox.hear(plan(2, 0.0));
        inbox.sense(sense(20, 2.0, &[]));
        inbox.take(false).unwrap();
        assert!(inbox.heard.is_empty());
    }
}
