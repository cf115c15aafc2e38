//! What one step of a UAV's planner produced: what to fly and broadcast, the solves, the counters.
//!
//! The same values travel inside the agent's `Done` message, so nothing is converted between the
//! in-process runner and the programs.

use std::ops::AddAssign;
use std::sync::Arc;

use planner::{
    DelayCheck, DmpcSolve, DmpcTrack, PlanMessage, PredictionMessage, Rebuilt, SolveReport, Unmet, Unresolved,
    Violation,
};
use serde::{Deserialize, Serialize};

/// A broadcast as one process's radio hands it to all of its listeners: the plan in it is
/// rebuilt once for all of them ([`Rebuilt`]). The broadcast cannot change once shared.
#[derive(Debug)]
pub struct Shared {
    broadcast: Broadcast,
    rebuilt: Arc<Rebuilt>,
    /// Sent again by the radio ([`Shared::restamped`]), not as its sender put it.
    handed_over: bool,
}

impl Shared {
    pub fn new(broadcast: Broadcast) -> Shared {
        Shared { broadcast, rebuilt: Arc::default(), handed_over: false }
    }

    pub fn broadcast(&self) -> &Broadcast {
        &self.broadcast
    }

    /// Whether the radio made this one ([`Shared::restamped`]) rather than its sender: across
    /// processes it travels whole, as no sender put it on a key.
    pub fn handed_over(&self) -> bool {
        self.handed_over
    }

    /// The same plan as the sender would send it again at `t` from `position` (what a radio hands
    /// a UAV coming into range): its rebuilding is shared with this one. None for anything but a
    /// plan (a DMPC prediction goes out every period anyway).
    pub fn restamped(&self, t: f64, position: [f64; 3]) -> Option<Shared> {
        let Broadcast::Plan(msg) = &self.broadcast else { return None };
        let broadcast = Broadcast::Plan(PlanMessage { t, position, ..msg.clone() });
        Some(Shared { broadcast, rebuilt: Arc::clone(&self.rebuilt), handed_over: true })
    }
}

/// The same broadcast, whatever was rebuilt of it.
impl PartialEq for Shared {
    fn eq(&self, other: &Shared) -> bool {
        self.broadcast == other.broadcast
    }
}

/// What a brain's inbox holds: a broadcast this process decoded alone, or one it shares.
pub trait Inbound {
    fn broadcast(&self) -> &Broadcast;
    /// What the listeners of this broadcast share of its rebuilding, if they share it.
    fn rebuilt(&self) -> Option<&Rebuilt>;
}

impl Inbound for Broadcast {
    fn broadcast(&self) -> &Broadcast {
        self
    }
    fn rebuilt(&self) -> Option<&Rebuilt> {
        None
    }
}

impl Inbound for Shared {
    fn broadcast(&self) -> &Broadcast {
        &self.broadcast
    }
    fn rebuilt(&self) -> Option<&Rebuilt> {
        Some(&self.rebuilt)
    }
}

impl<T: Inbound> Inbound for Arc<T> {
    fn broadcast(&self) -> &Broadcast {
        (**self).broadcast()
    }
    fn rebuilt(&self) -> Option<&Rebuilt> {
        (**self).rebuilt()
    }
}

/// What a UAV broadcasts to its neighbours, or the radio says of one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Broadcast {
    Plan(PlanMessage),
    Prediction(PredictionMessage),
    /// UAV `id`'s agent is gone since `t` (the network's liveliness, not a radio broadcast: the
    /// lockstep saw it fail): what was heard of it until then no longer stands.
    Gone {
        id: u32,
        t: f64,
    },
}

impl Broadcast {
    pub fn sender(&self) -> u32 {
        match self {
            Broadcast::Plan(m) => m.id,
            Broadcast::Prediction(m) => m.id,
            Broadcast::Gone { id, .. } => *id,
        }
    }

    /// The instant it was sent at.
    pub fn t(&self) -> f64 {
        match self {
            Broadcast::Plan(m) => m.t,
            Broadcast::Prediction(m) => m.t,
            Broadcast::Gone { t, .. } => *t,
        }
    }
}

/// What the vehicle flies from now on; it is broadcast too.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Fly {
    /// A tau-G plan, as its segments' parameters (the world rebuilds it exactly from them).
    Plan(PlanMessage),
    /// A DMPC track, broadcast as the predicted positions.
    Dmpc { track: DmpcTrack, prediction: PredictionMessage },
}

impl Fly {
    /// What the neighbours hear.
    pub fn broadcast(&self) -> Broadcast {
        match self {
            Fly::Plan(m) => Broadcast::Plan(m.clone()),
            Fly::Dmpc { prediction, .. } => Broadcast::Prediction(prediction.clone()),
        }
    }
}

/// One local problem of either planner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Solve {
    /// A DRHO replan: the tau-G local problem.
    Drho(SolveReport),
    /// A DMPC period's QP.
    Dmpc(DmpcSolve),
}

impl Solve {
    /// The cost of the chosen plan (DMPC: the terminal distance to the goal); NaN when none was found.
    pub fn cost(&self) -> f64 {
        match self {
            Solve::Drho(r) => r.cost,
            Solve::Dmpc(d) => d.cost,
        }
    }

    /// What its best candidate broke, when it was infeasible (DMPC: a failed QP has no plan).
    pub fn violation(&self) -> Option<Violation> {
        match self {
            Solve::Drho(r) => r.violation,
            Solve::Dmpc(d) => (!d.ok).then_some(Violation::NoPlan),
        }
    }

    /// Cost evaluations (DRHO) or interior-point iterations (DMPC).
    pub fn evaluations(&self) -> u32 {
        match self {
            Solve::Drho(r) => r.evaluations,
            Solve::Dmpc(d) => d.iterations,
        }
    }
}

/// One local problem: who solved it, what it was, and its wall time (from the program's clock).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveSample {
    pub uav: u32,
    pub solve: Solve,
    pub wall_ms: f64,
}

/// Message counters, of one tick or of a whole run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Messages {
    /// Broadcasts sent.
    pub sent: u64,
    /// Broadcasts taken into account.
    pub received: u64,
    /// Broadcasts ignored because the sender was beyond R_c.
    pub out_of_range: u64,
    /// Payloads dropped as undecodable, or plans that could not be rebuilt.
    pub malformed: u64,
    /// Well-formed messages the receiver refused, by reason (see `proto::Gate`).
    pub rejected: Rejected,
}

impl AddAssign for Messages {
    fn add_assign(&mut self, o: Messages) {
        self.sent += o.sent;
        self.received += o.received;
        self.out_of_range += o.out_of_range;
        self.malformed += o.malformed;
        self.rejected += o.rejected;
    }
}

/// Well-formed messages dropped on arrival, by reason. Only a network makes any: in process
/// every count stays zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Rejected {
    /// Older than the last message taken from the same sender on the same key (a replay).
    pub stale: u64,
    /// The same sequence number as the last message taken from that sender on that key.
    pub duplicate: u64,
    /// Another mission's, or a sender other than the key's (or the body's) id, or a body that
    /// does not belong on its key.
    pub mismatched: u64,
    /// Dated later than the receiver's time allows.
    pub future: u64,
}

impl Rejected {
    pub fn total(&self) -> u64 {
        self.stale + self.duplicate + self.mismatched + self.future
    }
}

impl AddAssign for Rejected {
    fn add_assign(&mut self, o: Rejected) {
        self.stale += o.stale;
        self.duplicate += o.duplicate;
        self.mismatched += o.mismatched;
        self.future += o.future;
    }
}

/// What one UAV's step produced, for the world (and, inside `Done`, for world-sim).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// What to fly from now on and broadcast, when the step produced it.
    pub fly: Option<Fly>,
    pub solves: Vec<SolveSample>,
    /// Conflicts no plan within the limits avoided (the one with the most clearance flies).
    pub unresolved: Vec<Unresolved>,
    /// The UAV started flying a plan that misses its task's 4D goal, and why.
    pub unmet: Vec<Unmet>,
    pub messages: Messages,
    /// New plans that waited out the radio's delay, and those dropped (tau-G on a delayed radio).
    pub delay_check: DelayCheck,
    /// The whole step's time by the caller's clock (taking in what was sensed and heard, the
    /// conflict check, every solve), ms: what the planner cost this instant.
    pub tick_ms: f64,
    /// Every local problem as posed, when recording is on (in process only: never sent).
    #[serde(skip)]
    pub problems: Vec<planner::RecordedProblem>,
}

impl Outcome {
    /// What the neighbours hear from this step.
    pub fn broadcast(&self) -> Option<Broadcast> {
        self.fly.as_ref().map(Fly::broadcast)
    }
}
