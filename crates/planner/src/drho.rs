//! The DRHO core (MATH.md section 6): one UAV's planner as a state machine, events in, actions out.
//!
//! No I/O and no clock: the owner feeds it what the UAV senses and hears and
//! calls [`Core::tick`] with the simulated time. The same event sequence gives
//! the same actions, which is what makes the in-process runner and the
//! multi-process system agree.
//!
//! Choices (MATH.md leaves them open):
//! - Replans start from the plan's own state at the current time while the
//!   vehicle tracks it within `tracking_error_bound` (the reference stays
//!   continuous); from the sensed state otherwise.
//! - Priority by id: a conflict with a smaller id is this UAV's to resolve at
//!   once; one with a larger id is left to that UAV for one sampling period,
//!   then resolved here too (at once if it is predicted before that period ends: a
//!   yielding UAV boxed in by others may have no plan that resolves it). Only replans of smaller-id neighbours trigger a
//!   replan, so rounds settle instead of ping-ponging; and, while the vehicle is on its plan,
//!   only when its old or new plan comes within `REPLAN_REACH` plan clearances of the plan in force
//!   (`REPLAN_REACH_AMONG_OBSTACLES` among buildings)
//!   (BENCHMARKS.md: in a 50-UAV grid this cut the solves by 80 % at the same cost).
//! - The right of way to park ([`Neighbour::until`]): on its last task, a fixed arrival at rest, a
//!   UAV leaves a larger id's conflicts after its arrival to that UAV (and past its last task,
//!   those beyond a reaction horizon), so that it parks at its goal, late if it gave way, rather
//!   than hovering short of a goal that a larger id's route crosses later.
//! - A heard plan is as old as the radio made it: one older than the plan held from the same
//!   sender is ignored, and a conflict left to a larger id waits at least the round trip to it
//!   (twice the latency its newest plan arrived with) before this UAV resolves it too. Two plans
//!   made less than the radio's longest delay apart (`CoreConfig::delay_bound`) crossed on the
//!   radio, each made without the other: their conflict is the larger id's alone, even when it
//!   comes before the wait ends (both acting at once crossed again at every round trip).
//! - The delay check (RMADER's, adapted to DRHO's ticks). On a delayed radio a new plan among
//!   UAVs that talk is made from the plan in force's state one delay window ahead
//!   (`CoreConfig::delay_window`: the bound in whole ticks) and broadcast at once with the plan
//!   in force before it (`Plan::switched`), and again at every tick while it waits (on a lossy
//!   radio); the UAV flies the plan in force until then, and every neighbour hears the new one
//!   before it is flown. A listener plans round both
//!   until the switch is past by a window (the sender may still drop the new one). Until its
//!   switch the UAV checks the new plan against every plan heard that crossed it (made less than
//!   the bound apart): where one that comes first conflicts (made earlier; at the same instant,
//!   by a smaller id; or flown already), it drops its new plan and flies on the old one, which
//!   every neighbour planned round; one that comes later is left to its sender to drop. A wall,
//!   a body, a vehicle off its plan and a conflict sooner than the window are replanned at once,
//!   and so is a plan that waiting would leave in conflict (the wait narrows what resolves it),
//!   or, for a UAV that yielded, short of its goal.
//! - What the radio needs ([`Rebroadcast`]). By default the plan in force goes out every
//!   sampling instant, a new one three ticks running, and a plan unheard for
//!   `neighbour_timeout` is dropped. On a lossless radio that hands a sender's latest plan to a
//!   UAV coming into range (`[comm] hand_over`, an oracle) a plan goes out once, when it is
//!   made, and is held while it keeps its sender within `hold_within` (the radio's range and a
//!   margin where plan and true position never part). Either way the radio says when an agent
//!   is gone ([`Core::observe_gone`]). Either way a sender not
//!   where its plan puts it is dodged as a sensed body, whose margin grows with the sighting's
//!   age. Inflating merely late plans was measured and made
//!   things worse (BENCHMARKS.md, "The network"): it turns resolvable conflicts into unresolvable
//!   ones in dense traffic.
//! - Within `freeze` s of a fixed arrival only a conflict makes it replan:
//!   a short remaining duration makes any correction violent.
//! - Safety before deadlines. Every plan is checked, certified between samples
//!   (`conflict.rs`), against the neighbours' plans, the obstacles and the
//!   ground over the window, against the ground to the plan's end (it neither moves
//!   nor replans), and its exact peak speed and acceleration against v_max and
//!   a_max. A plan outside the limits is never flown. In order, the UAV flies:
//!   the cheapest feasible solution; else the plan in force, if it still
//!   reaches this goal and is feasible; else, when only the limits stood in the
//!   way, the same goal later (earlier than a later plan in force, which flies
//!   on while it is safe); else a braking-and-hold plan (straight ahead, or
//!   side-stepping) that is conflict-free. The last three miss the 4D goal and
//!   say why (`Action::Unmet`). When nothing within the limits is conflict-free,
//!   the one with the most clearance (counted up to R_safe) flies and the
//!   conflict is reported (`Action::Unresolved`) with its instant and party.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};

use glam::DVec3;
use serde::{Deserialize, Serialize};
use taug::{Trajectory, TrajectoryParams};

use crate::body::{Bodies, BodyModel, BodySeen};
use crate::conflict::{
    Certified, Conflict, Window, clear_until, clearance, first_conflict, ground_clearance, relevant,
};
use crate::goal::{Goal, GoalState, TargetSeen};
use crate::memory::Memory;
use crate::neighbour::{Inflation, Neighbour, Party, edge_weight};
use crate::obstacle::{Obstacles, Solid};
use crate::plan::{Plan, PlanError};
use crate::problem::{Evaluation, Prepared, Problem, Settings, Shape, Violation, k_range};
use crate::recorded::RecordedProblem;
use crate::sensed;
use crate::solve::{Solution, exact_limits, penalised, solve_prepared};

/// The core's parameters besides the local problem's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CoreConfig {
    pub id: u32,
    pub settings: Settings,
    /// Sampling time Ts, s.
    pub ts: f64,
    pub tracking_error_bound: f64,
    /// Moving targets are predicted this far ahead, s.
    pub target_horizon: f64,
    /// No replan (but for conflicts) this close to a fixed arrival, s.
    pub freeze: f64,
    /// How the plan goes out again, as the radio needs (set by the owner: [`Core::set_rebroadcast`]).
    pub rebroadcast: Rebroadcast,
    /// With [`Rebroadcast::EverySample`], neighbours not heard from for this long are forgotten, s.
    pub neighbour_timeout: f64,
    /// With [`Rebroadcast::OnChange`], a neighbour's plan is held while it puts the sender within
    /// this distance, m: beyond the radio's range by a margin its tracking error and the sensing
    /// cannot bridge, so the radio hands the plan over again when the sender comes back into range.
    pub hold_within: f64,
    /// How many sensed obstacle points it remembers (0: only the latest scan).
    pub memory: usize,
    /// How sensed bodies that are no heard neighbour are predicted.
    pub bodies: BodyModel,
    /// Routes stay below this altitude, m, if set.
    pub ceiling: Option<f64>,
    /// A UAV whose plan misses its goal and that comes no nearer it by `PROGRESS` for this long
    /// says it is stuck, s.
    pub stuck_after: f64,
    /// The radio's longest delay, s (0 on the ideal radio): two plans made less than this apart
    /// were each made without the other, and a conflict between them is the larger id's alone.
    #[serde(default)]
    pub delay_bound: f64,
    /// How often the owner ticks the core (its sensing period), s; 0: every sampling period.
    #[serde(default)]
    pub tick: f64,
    pub seed: u64,
}

impl CoreConfig {
    /// How long a new plan waits before it is flown, s: the radio's longest delay in whole ticks
    /// (0 on the ideal radio, where a plan is flown when it is made). A plan made at a tick
    /// switches at a tick, after everything sent by its switch less the bound has been heard.
    pub fn delay_window(&self) -> f64 {
        let tick = if self.tick > 0.0 { self.tick } else { self.ts };
        if self.delay_bound > 0.0 { (self.delay_bound / tick - 1e-9).ceil().max(1.0) * tick } else { 0.0 }
    }
}

/// When a plan was made, s: a plan that switches was made one delay window before its switch
/// (`CoreConfig::delay_window`), any other when it starts. Sender and listeners judge it alike.
fn made_at(plan: &Plan, delay_window: f64) -> f64 {
    plan.switch_time().map_or(plan.t_start(), |at| at - delay_window)
}

/// Whether the plan made at `a` by `a_id` comes first: the earlier, or at the same instant the
/// smaller id.
fn comes_first(a: f64, a_id: u32, b: f64, b_id: u32) -> bool {
    a < b - 1e-9 || ((a - b).abs() <= 1e-9 && a_id < b_id)
}

/// When a UAV broadcasts its plan, which its radio decides (`world::Radio`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Rebroadcast {
    /// A lossless radio that hands plans over (`[comm] hand_over`): a plan goes out once, when it
    /// is made. A UAV coming into range is handed the sender's latest plan by the radio, and one
    /// whose agent is gone is announced ([`Core::observe_gone`]); a plan is held while its sender
    /// is within `hold_within`.
    OnChange,
    /// Any other radio (the default): the plan in force goes out again at every sampling instant
    /// and a new one at the next `REPEATS` ticks too, and a neighbour unheard for
    /// `neighbour_timeout` is forgotten (silence means gone).
    EverySample,
}

impl Rebroadcast {
    /// What a radio that loses `loss` of its broadcasts needs, handing plans over to newcomers
    /// (`hand_over`) or not: only a lossless radio that hands them over lets a plan go out once.
    pub fn for_radio(loss: f64, hand_over: bool) -> Rebroadcast {
        if loss > 0.0 || !hand_over { Rebroadcast::EverySample } else { Rebroadcast::OnChange }
    }
}

/// A plan as broadcast: who, when, from where, which version, and the segments' 17 numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanMessage {
    pub id: u32,
    /// Increases by one with every replan.
    pub version: u32,
    /// When it was sent, s.
    pub t: f64,
    /// The sender's position when it sent it.
    pub position: [f64; 3],
    pub segments: Vec<TrajectoryParams>,
}

/// A neighbour's plan rebuilt from a [`PlanMessage`]'s segments, with its top speed: built at
/// most once, by whichever listener of the message asks first ([`Core::observe_shared`]).
#[derive(Debug, Default)]
pub struct Rebuilt(OnceLock<Result<(Arc<Plan>, f64), PlanError>>);

impl Rebuilt {
    fn get(&self, segments: &[TrajectoryParams]) -> Result<(Arc<Plan>, f64), PlanError> {
        self.0
            .get_or_init(|| {
                let plan = Plan::from_params(segments)?;
                let speed = plan.max_speed();
                Ok((Arc::new(plan), speed))
            })
            .clone()
    }
}

/// Why a replan happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reason {
    Initial,
    TargetChanged,
    Conflict,
    TrackingError,
    NeighbourReplanned,
    TaskChanged,
    /// The plan in force does not reach the goal (it yielded), or carries only the first part of
    /// a route too long for one plan and runs out soon: plan on towards the goal.
    Resume,
    /// A conflict with a sensed body (an intruder, a silent UAV).
    Body,
}

/// A conflict no plan within the limits avoided: when it was planned, and the chosen plan's first
/// predicted conflict (its party, instant and certified distance).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Unresolved {
    pub t: f64,
    pub conflict: Conflict,
}

/// From `t` the UAV, at `at` (NED, m), flies a plan that misses task `task`'s 4D goal, for `reason`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Unmet {
    pub task: usize,
    pub t: f64,
    pub reason: UnmetReason,
    pub at: [f64; 3],
}

/// Why a UAV flies a plan that misses its 4D goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnmetReason {
    /// A neighbour or an obstacle is in the way of every plan to the goal.
    InTheWay(Party),
    /// The goal is too far for v_max and a_max in the time left.
    Limits,
    /// No valid plan to the goal exists from this state.
    NoPlan,
    /// The planner does not plan arrival times (DMPC as in the paper): it heads for the
    /// position and gets there when it gets there.
    Untimed,
    /// The goal is a cost term, not a constraint (the timed DMPC), and the optimum traded it off
    /// against the others, within the limits and with nothing in the way.
    Soft,
    /// Its plans have missed the goal, and it has come no nearer it, for `stuck_after` s: held
    /// `by` what was in the way (None: no plan within the limits reached the goal).
    Stuck { by: Option<Party> },
}

/// What the core asks its owner to do.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Action {
    /// Fly this plan and broadcast it.
    Publish(PlanMessage),
    /// One local problem was solved.
    Solved(SolveReport),
    /// Nothing within the limits was conflict-free: the plan with the most clearance flies.
    Unresolved(Unresolved),
    /// The UAV flies a plan that does not meet its task's 4D goal.
    Unmet(Unmet),
    /// Task `index` ended at `t`.
    TaskDone { index: usize, t: f64 },
    /// A local problem as posed, when recording is on (`Core::record_problems`); never written.
    #[serde(skip)]
    Problem(Box<RecordedProblem>),
    /// A new plan made at `t` waits out the radio's delay, to be flown from `at` (the delay check).
    Waits { t: f64, at: f64 },
    /// The new plan waiting out its delay window was dropped at `t`: the plan in force flies on.
    Dropped { t: f64 },
}

/// What the delay check did (`Action::Waits`, `Action::Dropped`), over a tick or a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DelayCheck {
    /// New plans that waited out the radio's delay before they were flown.
    pub waited: u64,
    /// ... of which were dropped before they were flown, for a plan that crossed them on the
    /// radio and came first, for a body or a wall, or for a vehicle off its plan.
    pub dropped: u64,
}

impl std::ops::AddAssign for DelayCheck {
    fn add_assign(&mut self, o: DelayCheck) {
        self.waited += o.waited;
        self.dropped += o.dropped;
    }
}

/// Statistics of one local problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    pub t: f64,
    pub reason: Reason,
    pub shape: Shape,
    pub evaluations: u32,
    pub iterations: u32,
    pub cost: f64,
    pub feasible: bool,
    /// What the solvers' best candidate broke, when it was not feasible.
    pub violation: Option<Violation>,
}

/// A route and the exact bits of what it was searched for: its ends and the map's revision.
#[derive(Debug, Clone)]
struct RouteMemo {
    key: [u64; 7],
    route: Result<route::Route, route::RouteError>,
}

impl RouteMemo {
    fn key(from: DVec3, to: DVec3, revision: u64) -> [u64; 7] {
        let mut key = [revision; 7];
        for (slot, x) in key.iter_mut().zip(from.to_array().into_iter().chain(to.to_array())) {
            *slot = x.to_bits();
        }
        key
    }
}

/// The limits a point mass gets in [`may_reach`]: the evaluation's peaks are sampled (within a
/// fraction of a percent of the exact ones), so a plan it passes may exceed the limits a little.
const REACH_SLACK: f64 = 1.1;

/// Whether a plan within the limits could go from (`p0`, `v0`) at `t` to `to` in time: a point
/// mass with [`REACH_SLACK`] on the limits can ([`route::bound::least_time`]). When it cannot,
/// no solve finds a feasible plan there.
fn may_reach(s: &Settings, t: f64, p0: DVec3, v0: DVec3, to: &GoalState) -> bool {
    let lim = route::bound::PointMass {
        v_max: s.v_max * REACH_SLACK,
        a_max: s.a_max * REACH_SLACK,
        a_climb: s.a_climb * REACH_SLACK,
    };
    route::bound::least_time(p0, v0, to.p, to.v, &lim) <= to.time - t
}

/// How a neighbour's message was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Heard {
    Accepted,
    /// The sender was farther than R_c: ignored (and counted by the owner).
    OutOfRange,
    /// Its own id.
    Own,
    /// Older than the plan already held from that sender: ignored.
    Old,
}

/// The UAV's own state as last sensed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Observed {
    p: DVec3,
    v: DVec3,
}

#[derive(Debug, Clone)]
struct Known {
    plan: Arc<Plan>,
    /// The plan's highest speed.
    speed: f64,
    position: DVec3,
    /// When it was sent, s.
    heard: f64,
    /// Whether its sender was within R_c when last looked at (when heard, then every sampling
    /// instant): only those are planned around, as the paper's neighbour set. A plan beyond it
    /// is still held (`hold_within`) but may be stale: the radio no longer carries its changes.
    near: bool,
    version: u32,
    /// How old it was when the first tick after it saw it, s (None until then).
    latency: Option<f64>,
    /// Since when and until when this plan is certified clear of the plan in force (which
    /// `own` names), for the conflict alarm (`conflict::clear_until`).
    clear: Option<Clear>,
    /// When the plan was made (`made_at`).
    made: f64,
    /// While the plan's switch is not known to have happened: the plan its sender flies if it
    /// drops the new one (the committed one), planned around as well.
    alternative: Option<Alternative>,
}

/// How a replan ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Replanned {
    /// Nothing within the limits from here: the plan in force flies on, nothing is said.
    Kept,
    /// A conflict-free plan flies (or the plan in force, which is).
    Resolved,
    /// The plan with the most clearance flies, and the conflict is reported.
    Unresolved,
}

/// Which of two plans made without each other stands where they conflict (`Core::crossing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Crossing {
    /// Theirs: a new plan of ours is dropped for it.
    Theirs,
    /// Ours: they drop theirs (it waits out its delay window still).
    Ours,
}

/// A neighbour's committed plan, while its new one waits out the delay window.
#[derive(Debug, Clone)]
struct Alternative {
    plan: Arc<Plan>,
    speed: f64,
    /// Past this, s, the sender has flown its new plan: a drop would have been heard by then.
    until: f64,
}

/// A new plan waiting out the radio's delay before it is flown (the delay check): what the UAV
/// flies on if it drops it.
#[derive(Debug, Clone)]
struct Pending {
    /// When the new plan is flown (the switch), s.
    at: f64,
    committed: Committed,
}

/// The plan in force and what the core keeps of it, to fly on when a new plan is dropped.
#[derive(Debug, Clone)]
struct Committed {
    plan: Option<Plan>,
    plan_speed: f64,
    planned_goal: Option<GoalState>,
    unmet: Option<UnmetReason>,
    route_nodes: Vec<f64>,
    route_rest: Vec<Trajectory>,
    route_map_revision: u64,
    late_until: f64,
}

/// A neighbour's plan certified clear of the own plan of version `own` from `from` on against
/// the alarm clearance (`conflict::clear_until`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Clear {
    own: u32,
    from: f64,
    span: Certified,
}

/// How far past the conflict window a neighbour's clearance is certified at once, s: it then
/// stands for this long at every tick instead of being checked again.
const CLEAR_AHEAD: f64 = 8.0;

/// A plan that could be flown, with how it rates on the local problem and its certified clearance.
#[derive(Debug, Clone)]
struct Candidate {
    plan: Plan,
    /// Its exact peak speed (the certificate's Lipschitz constant).
    speed: f64,
    evaluation: Evaluation,
    shape: Shape,
    /// Whether it meets the goal being planned for.
    reaches_goal: bool,
    /// Where it came from: what it keeps of a route depends on it.
    source: Source,
}

/// Where a candidate plan came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    /// The local problem of this replan's leg (with its route's tail, if any).
    Solved,
    /// The plan in force.
    InForce,
    /// Anything else: a later goal, braking.
    Other,
}

/// What one replan's local problem plans to: the goal, or a route's first node with the route's
/// fixed tail from there to the goal.
#[derive(Debug, Clone)]
struct Leg {
    goal: GoalState,
    tail: Vec<Trajectory>,
    /// Whether it meets the task's goal on time (a route too long for the time left is flown at
    /// its fastest and arrives late).
    on_time: bool,
    /// When the route is too long for the time left: the route at its fastest, late, flown if
    /// the straight line (this leg) finds no plan.
    late: Option<Box<Leg>>,
    /// The route's chain beyond `tail`, when it is too long for one plan (`windowed`).
    rest: Vec<Trajectory>,
}

/// At most this many of a route's segments ride on a plan, after the local problem's one or two
/// pieces; the rest is kept by the core and planned on towards as the plan runs out (a maze route
/// can have more corners than a plan can carry).
const TAIL_MAX: usize = Plan::MAX_SEGMENTS - 2;

impl Leg {
    /// A leg to `goal` along `chain`, its first `TAIL_MAX` segments carried and the rest kept.
    fn windowed(goal: GoalState, mut tail: Vec<Trajectory>, on_time: bool) -> Leg {
        let rest = if tail.len() > TAIL_MAX { tail.split_off(TAIL_MAX) } else { Vec::new() };
        Leg { goal, tail, on_time, late: None, rest }
    }
}

/// A replan keeps the plan in force's route from its first node at least this far ahead, s (a
/// nearer node is flown through as planned).
const ROUTE_LEAD: f64 = 1.0;

/// A route at most this much longer than the straight line is a slight detour: when it cannot be
/// flown in time the straight line is tried first (a via point round one obstacle).
const SLIGHT_DETOUR: f64 = 1.15;

/// A hold past the last task is renewed this far ahead at a time, s.
const HOLD_RENEW: f64 = 60.0;

/// A parked neighbour is routed round as a post this wide (its radius, m), besides the
/// clearance; one that moves less than this over the look-ahead is parked.
const PARKED_RADIUS: f64 = 0.5;

/// Coming this much nearer the goal is progress, m.
const PROGRESS: f64 = 1.0;

/// How far a UAV was from its current task's goal when it last made progress (came
/// `PROGRESS` nearer than before), and when.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Progress {
    task: usize,
    nearest: f64,
    since: f64,
    /// Whether it said it is stuck since.
    said: bool,
}

/// One UAV's DRHO planner.
#[derive(Debug, Clone)]
pub struct Core {
    cfg: CoreConfig,
    goals: Vec<Goal>,
    task: usize,
    state: Option<Observed>,
    target: Option<TargetSeen>,
    neighbours: BTreeMap<u32, Known>,
    /// The sensed obstacle points planned with now: the remembered ones near the UAV.
    obstacles: Vec<DVec3>,
    memory: Memory,
    /// The bodies the sensor sees.
    bodies: Bodies,
    /// The latest scan (planned with even when the memory is off).
    scan: Vec<DVec3>,
    /// Report every local problem as posed (`Action::Problem`).
    record: bool,
    solids: Vec<Solid>,
    /// The buildings of `solids` as the route layer's prisms.
    known: Vec<route::Prism>,
    known_map: route::Map,
    /// What routes are searched in: the known buildings and what the sensor saw besides
    /// (`sensed::prisms`), rebuilt when that changes.
    map: route::Map,
    /// The buildings the UAV was given (the map, or only the ground); `solids` adds the walls.
    known_solids: Vec<Solid>,
    /// The walls the sensor saw beyond the known buildings (`sensed::walls`), in `map` and
    /// `solids`.
    walls: Vec<sensed::Wall>,
    /// The memory's revision `sensed` was last built from.
    sensed_from: Option<u64>,
    /// A plan flown late along its route is kept until its route's first node, s, unless a
    /// new plan meets the goal (`replan`).
    late_until: f64,
    /// The task whose plan in force the "same goal later" ladder made, and the later goal's
    /// time it arrives at (`replan`).
    later_for: Option<(usize, f64)>,
    /// Since when the UAV has come no nearer its goal (`watch_progress`).
    progress: Option<Progress>,
    /// Counts the changes of `map`; the route in force was searched in `route_map_revision`.
    map_revision: u64,
    route_map_revision: u64,
    /// The couplings of the route chains timed so far (`route::Memo`: exact, only faster).
    chain_memo: RefCell<route::Memo>,
    /// The last route searched on the map as it stands, by the exact bits of its ends: the first
    /// leg's route, found by [`Core::preflight`] before the first instant, is found again there.
    route_memo: RefCell<Option<RouteMemo>>,
    /// How many routes were searched (the memo's misses and the parked neighbours' maps).
    route_searches: std::cell::Cell<u64>,
    /// Past the last task: where and until when the UAV holds (`renew_hold`).
    hold: Option<GoalState>,
    /// When the plan in force passes its route's nodes (its tail's segment starts), s; empty when
    /// it follows no route.
    route_nodes: Vec<f64>,
    /// The route's chain beyond the plan in force, when it was too long for one plan.
    route_rest: Vec<Trajectory>,
    plan: Option<Plan>,
    /// The plan's highest speed.
    plan_speed: f64,
    version: u32,
    /// The goal the plan in force meets; None when it yielded (it misses the goal).
    planned_goal: Option<GoalState>,
    /// Why the plan in force misses its goal, as last reported.
    unmet: Option<UnmetReason>,
    next_sample: f64,
    neighbour_replanned: bool,
    /// ... and one of those replans came near this UAV's plan (`comes_near`).
    neighbour_replanned_near: bool,
    /// Since when a conflict with a larger id has been waiting for that UAV to resolve it.
    deferred_since: Option<f64>,
    /// How many more instants a new plan is broadcast again before the sampling rhythm resumes.
    repeats: u32,
    solves: u64,
    /// A new plan waiting out the delay window (`CoreConfig::delay_window`), if one is.
    pending: Option<Pending>,
}

/// On a lossy radio ([`Rebroadcast::EverySample`]) a new plan goes out at the instant it is made
/// and at the next `REPEATS` ones: a neighbour misses all of them with probability
/// loss^(REPEATS + 1) (2.7 % at 30 %) instead of loss, and otherwise learns it within a tick or
/// two instead of a sampling period.
const REPEATS: u32 = 2;

/// Sampling periods a larger id is given to plan round a UAV parked at its goal
/// (`Core::parks_from`), besides the radio's delay and a stop from v_max.
const PARK_HORIZON: f64 = 2.0;

/// A smaller id's replan makes this UAV replan when either of its plans comes within this many
/// plan clearances (R_safe plus the margin) of the plan in force: nearer, it shapes this UAV's
/// cost or constraints, or did (a detour around its old plan); farther, it touches neither
/// (BENCHMARKS.md, "Replans that matter": 4 m rather than 10 m at the defaults cut grid200's
/// solves 11 431 -> 1 650 at the same flown cost)...
const REPLAN_REACH: f64 = 2.5;
/// ...or this many among buildings (10 m at the defaults): there the plan in force may be a poor
/// local optimum between walls, and re-solving when a neighbour moves nearby was measured to get
/// UAVs out of dead ends that the nearer reach left them in (configs/stress/forest_dense.toml)...
const REPLAN_REACH_AMONG_OBSTACLES: f64 = 6.25;
/// ...or whenever the vehicle is farther from its plan than this fraction of the tracking error
/// bound: off its plan (in wind), a replan re-anchors it, and skipping those was measured to
/// crash vehicles in strong wind (BENCHMARKS.md, "Scale").
const ON_PLAN: f64 = 0.2;

impl Core {
    /// A core for these goals, knowing the map `solids` (empty: sensing only, as the paper).
    pub fn new(cfg: CoreConfig, goals: Vec<Goal>, solids: Vec<Solid>) -> Self {
        let known = crate::obstacle::route_prisms(&solids);
        let map = route_map(&known, &cfg);
        Core {
            known,
            known_map: map.clone(),
            map,
            known_solids: solids.clone(),
            walls: Vec::new(),
            sensed_from: None,
            map_revision: 0,
            route_map_revision: 0,
            chain_memo: RefCell::default(),
            route_memo: RefCell::default(),
            route_searches: std::cell::Cell::new(0),
            progress: None,
            late_until: f64::NEG_INFINITY,
            later_for: None,
            hold: None,
            route_nodes: Vec::new(),
            route_rest: Vec::new(),
            cfg,
            goals,
            task: 0,
            state: None,
            target: None,
            neighbours: BTreeMap::new(),
            obstacles: Vec::new(),
            memory: Memory::new(cfg.memory),
            bodies: Bodies::default(),
            scan: Vec::new(),
            record: false,
            solids,
            plan: None,
            plan_speed: 0.0,
            unmet: None,
            version: 0,
            planned_goal: None,
            next_sample: f64::NEG_INFINITY,
            neighbour_replanned: false,
            neighbour_replanned_near: false,
            deferred_since: None,
            repeats: 0,
            solves: 0,
            pending: None,
        }
    }

    pub fn id(&self) -> u32 {
        self.cfg.id
    }

    /// How many times this core has searched its map for a route.
    pub fn route_searches(&self) -> u64 {
        self.route_searches.get()
    }

    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// The senders whose plans it holds, by id.
    pub fn heard_from(&self) -> Vec<u32> {
        self.neighbours.keys().copied().collect()
    }

    /// The task being worked on (index into the goals), or `None` when all are done.
    pub fn task(&self) -> Option<usize> {
        (self.task < self.goals.len()).then_some(self.task)
    }

    /// The UAV's own sensed position and velocity.
    pub fn observe_state(&mut self, p: DVec3, v: DVec3) {
        self.state = Some(Observed { p, v });
    }

    /// The current state of the moving target of a task.
    pub fn observe_target(&mut self, seen: TargetSeen) {
        self.target = Some(seen);
    }

    /// The obstacle points the distance sensor reports now.
    /// From now on, every local problem is also reported as posed, to be solved again elsewhere.
    pub fn record_problems(&mut self) {
        self.record = true;
    }

    /// The bodies the distance sensor sees now, at `t`.
    pub fn observe_bodies(&mut self, t: f64, bodies: &[BodySeen]) {
        self.bodies.observe(t, bodies, &self.cfg.bodies);
    }

    /// The obstacle points the distance sensor reports now, at `t`; they join what it saw before.
    pub fn observe_obstacles(&mut self, t: f64, points: &[DVec3]) {
        self.memory.insert(points, t);
        self.scan.clear();
        self.scan.extend_from_slice(points);
    }

    /// A neighbour's broadcast plan; rebuilt exactly from its parameters.
    pub fn observe_neighbour(&mut self, msg: &PlanMessage) -> Result<Heard, PlanError> {
        self.observe_shared(msg, &Rebuilt::default())
    }

    /// [`Core::observe_neighbour`] with `rebuilt` shared by every listener of this same `msg`
    /// (the in-process radio): the plan and its top speed are pure functions of the segments, so
    /// whichever listener builds them first builds them for all, and each sees what it would
    /// have built alone.
    pub fn observe_shared(&mut self, msg: &PlanMessage, rebuilt: &Rebuilt) -> Result<Heard, PlanError> {
        if msg.id == self.cfg.id {
            return Ok(Heard::Own);
        }
        let sender = DVec3::from_array(msg.position);
        // Once sent, a plan is not sent again on a lossless radio: one the radio delivered on
        // the true positions is kept if it is anywhere near (`hold_within`).
        let hears = match self.cfg.rebroadcast {
            Rebroadcast::EverySample => self.cfg.settings.r_comm,
            Rebroadcast::OnChange => self.cfg.hold_within,
        };
        if let Some(me) = self.state
            && me.p.distance(sender) > hears
        {
            return Ok(Heard::OutOfRange);
        }
        let known = self.neighbours.get(&msg.id);
        if known.is_some_and(|k| msg.t < k.heard) {
            // Older than what it holds (a radio can reorder): the newer plan stands.
            return Ok(Heard::Old);
        }
        let changed = known.is_none_or(|k| k.version != msg.version);
        // The same plan again (its rebroadcast) is not rebuilt; anything else is, and validated.
        let (plan, speed) = match known {
            Some(k) if !changed && k.plan.segments().iter().map(|x| x.params()).eq(msg.segments.iter()) => {
                (k.plan.clone(), k.speed)
            }
            _ => rebuilt.get(&msg.segments)?,
        };
        let old = known.map(|k| (k.plan.clone(), k.speed, k.clear));
        if changed && msg.id < self.cfg.id {
            self.neighbour_replanned = true;
            if !self.neighbour_replanned_near {
                let old = old.as_ref().map(|(plan, speed, _)| (plan.clone(), *speed));
                self.neighbour_replanned_near = self.comes_near(msg.t, (plan.clone(), speed), old);
            }
        }
        // A rebroadcast keeps what was certified of its plan.
        let clear = old.filter(|(was, _, _)| Arc::ptr_eq(was, &plan)).and_then(|(_, _, clear)| clear);
        let near = self.state.is_none_or(|me| me.p.distance(sender) <= self.cfg.settings.r_comm);
        let window = self.cfg.delay_window();
        let made = made_at(&plan, window);
        // Sent before its switch: its sender may still drop it and fly on its committed plan.
        let alternative = match plan.switch_time() {
            Some(at) if msg.t < at - 1e-9 => {
                match known.filter(|k| Arc::ptr_eq(&k.plan, &plan)).and_then(|k| k.alternative.clone()) {
                    Some(alt) => Some(alt),
                    None => plan.committed().map(|c| {
                        let speed = c.max_speed();
                        Alternative { plan: Arc::new(c), speed, until: at + window }
                    }),
                }
            }
            _ => None,
        };
        let known = Known {
            plan,
            speed,
            position: sender,
            heard: msg.t,
            near,
            version: msg.version,
            latency: None,
            clear,
            made,
            alternative,
        };
        self.neighbours.insert(msg.id, known);
        Ok(Heard::Accepted)
    }

    /// The radio says UAV `id`'s agent is gone at `t`: its plans sent until then are forgotten
    /// (its vehicle holds where it is; the sensor sees it as a body).
    pub fn observe_gone(&mut self, id: u32, t: f64) {
        if self.neighbours.get(&id).is_some_and(|k| k.heard <= t) {
            self.neighbours.remove(&id);
        }
    }

    /// How the plan goes out again from now on (the radio's owner knows whether it loses any).
    pub fn set_rebroadcast(&mut self, rebroadcast: Rebroadcast) {
        self.cfg.rebroadcast = rebroadcast;
    }

    /// The radio's longest delay, s, as its owner knows it (`CoreConfig::delay_bound`).
    pub fn set_delay_bound(&mut self, delay_bound: f64) {
        self.cfg.delay_bound = delay_bound;
    }

    /// Whether a smaller id's replan (from `old` to `new`, sent at `t`, each with its top speed)
    /// can change this UAV's best plan: either plan comes within `REPLAN_REACH` of the plan in
    /// force at a sample of the plan window. Farther, the local problem's cost and constraints
    /// near the plan in force are what they were, and a replan from it would find it again;
    /// safety never rests on this (every tick's conflict check sees every neighbour). The
    /// conflict check's coarse pass (`relevant`) first leaves out a plan it certifies beyond the
    /// reach over the whole window: no sample of it can be nearer.
    fn comes_near(&self, t: f64, new: (Arc<Plan>, f64), old: Option<(Arc<Plan>, f64)>) -> bool {
        let Some(mine) = &self.plan else { return true };
        let s = &self.cfg.settings;
        let steps = (s.plan_window() / s.sample_dt).ceil() as usize;
        let at = |k: usize| t + k as f64 * s.sample_dt;
        let others: Vec<Neighbour> = [Some(new), old]
            .into_iter()
            .flatten()
            .map(|(plan, speed)| Neighbour {
                id: 0,
                plan,
                weight: 1.0,
                speed,
                inflation: Inflation::NONE,
                until: f64::INFINITY,
            })
            .collect();
        let window = Window { t0: t, length: steps as f64 * s.sample_dt, dt: s.sample_dt };
        let reach =
            if self.among_obstacles() { REPLAN_REACH_AMONG_OBSTACLES } else { REPLAN_REACH } * s.plan_clearance();
        relevant(mine, self.plan_speed, &others, window, reach)
            .into_iter()
            .any(|n| (0..=steps).any(|k| others[n].plan.state(at(k)).p.distance(mine.state(at(k)).p) < reach))
    }

    /// Whether a building was sensed within a plan's reach at the last tick, or the map has one there.
    fn among_obstacles(&self) -> bool {
        if !self.obstacles.is_empty() {
            return true;
        }
        let s = &self.cfg.settings;
        let reach = s.v_max * s.plan_window() + 2.0 * s.plan_clearance();
        self.state.is_some_and(|me| self.solids.iter().any(|x| *x != Solid::Ground && x.signed_distance(me.p) <= reach))
    }

    /// Sets or renews the hold past the last task: where the plan in force comes to rest (or, if
    /// it does not, where braking from its end stops), due when braking there can be done and
    /// renewed a minute at a time before the checks' window reaches it. Returns whether the plan in
    /// force meets it already (it ends at rest there), so that nothing needs replanning.
    fn renew_hold(&mut self, t: f64) -> bool {
        let Some(plan) = &self.plan else { return false };
        let s = &self.cfg.settings;
        let end = plan.state(plan.t_end());
        let at_rest = end.v.length() < 1e-6;
        let hold = match self.hold {
            Some(h) if t < h.time - s.plan_window() - self.cfg.ts => return self.planned_goal == Some(h),
            Some(h) => GoalState { time: t + HOLD_RENEW, ..h },
            None => {
                let speed = end.v.length();
                let braking = 2.0 * ((2.0 * speed / s.a_max).max(1.5));
                let p = end.p + end.v * (0.5 * braking);
                GoalState { time: plan.t_end().max(t) + braking.max(HOLD_RENEW), p, v: DVec3::ZERO }
            }
        };
        self.hold = Some(hold);
        // A plan at rest at the hold meets it at any later time.
        let meets = at_rest && end.p.distance(hold.p) < 1e-6;
        if meets {
            self.planned_goal = Some(hold);
            self.unmet = None;
        }
        meets
    }

    /// How far ahead from `t` a plan for `goal` is checked: to one sampling period past the goal's
    /// time, within the plan window (all of it for a plan that misses a waypoint). Past its goal a
    /// segment goes straight on, which is not what will be flown: a waypoint's next task takes
    /// over, and a tracking UAV replans towards its target every sampling period (its slot may be
    /// turning). Checking that straight tail would see conflicts that cannot happen and miss none
    /// that can.
    fn horizon(&self, t: f64, goal: GoalState) -> f64 {
        let s = &self.cfg.settings;
        // A plan that misses a waypoint (late, or yielding) flies on past the waypoint's time:
        // checked over the whole window, not to that time (past it, 0.1 s: a late UAV flew into
        // a block it had seen, checked that far ahead). A moving goal's plan is replanned towards
        // the target every sampling period, so its straight tail stays unchecked: checked, it
        // saw conflicts that could not happen and urban's formation change lagged 1.5 m.
        let waypoint = matches!(self.goals.get(self.task), Some(Goal::Fixed { .. }));
        if waypoint && (self.planned_goal.is_none() || goal.time < t) {
            return s.plan_window();
        }
        s.plan_window().min(goal.time - t + self.cfg.ts).max(s.sample_dt)
    }

    /// The goal state and its time at `t` for the current task, if it can be known.
    fn goal(&self, t: f64) -> Option<GoalState> {
        self.goals.get(self.task)?.state_at(self.task, self.target, t, self.cfg.target_horizon)
    }

    /// The heard plans, each weighed (for the local problem's cost) by the distance to where it
    /// puts its sender at `t` once [`Core::weigh`] is asked: until then the weight is 1.
    /// A neighbour whose new plan may still be dropped is planned around with its committed plan
    /// too, which it then flies on.
    fn neighbour_list(&self, t: f64) -> Vec<Neighbour> {
        let mut out = Vec::with_capacity(self.neighbours.len());
        let parks = self.parks_from(t);
        for (id, k) in self.neighbours.iter().filter(|(_, k)| self.still_heard(t, k)) {
            let until = match parks {
                Some(from) if *id > self.cfg.id => from,
                _ => f64::INFINITY,
            };
            let entry = |plan: &Arc<Plan>, speed| Neighbour {
                id: *id,
                plan: plan.clone(),
                weight: 1.0,
                speed,
                inflation: Inflation::NONE,
                until,
            };
            out.push(entry(&k.plan, k.speed));
            if let Some(alt) = k.alternative.as_ref().filter(|alt| t <= alt.until + 1e-9) {
                out.push(entry(&alt.plan, alt.speed));
            }
        }
        out
    }

    /// The right of way to park: from when on a conflict with a larger id is that UAV's alone.
    /// On its last task (a fixed arrival at rest) a UAV parks at its goal from the goal's time to the
    /// mission's end, and past its last task it holds where it is. Priority by id gives the
    /// larger id such a conflict, but a plan to the goal that a larger id's route crosses after
    /// the arrival was never flown, so the larger id never saw it: both planned round the other's
    /// plan and the smaller stopped short of its goal (a 24-UAV maze, seed 23). Only conflicts
    /// later than the reaction horizon (`PARK_HORIZON` sampling periods, the delay bound and a
    /// stop from v_max) are left out: a larger id that does not move is planned round in time.
    fn parks_from(&self, t: f64) -> Option<f64> {
        let s = &self.cfg.settings;
        let horizon = t + PARK_HORIZON * self.cfg.ts + self.cfg.delay_bound + s.v_max / s.a_max;
        match self.goals.len().checked_sub(1) {
            Some(last) if self.task == last => match self.goals[last] {
                Goal::Fixed { v, time, .. } if v == [0.0; 3] => Some(time.max(horizon)),
                _ => None,
            },
            _ if self.task >= self.goals.len() => Some(horizon),
            _ => None,
        }
    }

    /// When the plan in force was made (`made_at`).
    fn own_made(&self) -> Option<f64> {
        self.plan.as_ref().map(|plan| made_at(plan, self.cfg.delay_window()))
    }

    /// What `nb` is to the plan in force on a delayed radio: a heard plan (not a committed
    /// alternative) made less than the radio's longest delay from it, so that neither was made
    /// knowing the other; and, if so, whether it comes first (it was made earlier, or at the
    /// same instant by a smaller id, or it is flown already and cannot be dropped).
    fn crossing(&self, t: f64, nb: &Neighbour) -> Option<Crossing> {
        let Party::Neighbour(j) = nb.party() else { return None };
        let k = self.neighbours.get(&j).filter(|k| Arc::ptr_eq(&k.plan, &nb.plan))?;
        let own = self.own_made()?;
        if self.cfg.delay_bound <= 0.0 || (k.made - own).abs() >= self.cfg.delay_bound - 1e-9 {
            return None;
        }
        // Theirs waits until its switch; past it, its sender did not drop it in time (a radio
        // slower than the bound), or said so on the way: taken as flying either way.
        let waits = k.alternative.is_some() && k.plan.switch_time().is_some_and(|at| t <= at + 1e-9);
        Some(if !waits || comes_first(k.made, j, own, self.cfg.id) { Crossing::Theirs } else { Crossing::Ours })
    }

    /// Weighs each heard plan by the distance from `here` to where it puts its sender at `t`
    /// (rather than where it was sent from: with [`Rebroadcast::OnChange`] that can be long ago).
    fn weigh(&self, t: f64, here: DVec3, neighbours: &mut [Neighbour]) {
        let s = &self.cfg.settings;
        for nb in neighbours.iter_mut().filter(|nb| matches!(nb.party(), Party::Neighbour(_))) {
            nb.weight = edge_weight(nb.plan.state(t).p.distance(here), s.r_safe, s.r_comm).max(0.05);
        }
    }

    /// Whether a held plan is planned around at `t`.
    fn still_heard(&self, t: f64, k: &Known) -> bool {
        match self.cfg.rebroadcast {
            Rebroadcast::EverySample => t - k.heard <= self.cfg.neighbour_timeout,
            Rebroadcast::OnChange => k.near,
        }
    }

    /// Advances to time `t`: moves through the tasks, detects conflicts, replans when needed.
    pub fn tick(&mut self, t: f64) -> Vec<Action> {
        let mut actions = Vec::new();
        let Some(Observed { p, v }) = self.state else { return actions };
        match self.cfg.rebroadcast {
            Rebroadcast::EverySample => self.neighbours.retain(|_, k| t - k.heard <= self.cfg.neighbour_timeout),
            // Checked once a sampling period: the radio hands the plan over again on the way back.
            Rebroadcast::OnChange if t >= self.next_sample - 1e-9 => {
                let (hold, r_comm) = (self.cfg.hold_within, self.cfg.settings.r_comm);
                self.neighbours.retain(|_, k| {
                    let d = k.plan.state(t).p.distance(p);
                    k.near = d <= r_comm;
                    d <= hold
                });
            }
            Rebroadcast::OnChange => {}
        }
        for k in self.neighbours.values_mut() {
            k.latency.get_or_insert((t - k.heard).max(0.0));
        }
        // What a plan over the window could reach of what was seen.
        let s = self.cfg.settings;
        let reach = s.v_max * s.plan_window() + 2.0 * s.plan_clearance();
        self.obstacles = if self.cfg.memory > 0 { self.memory.near(p, reach) } else { self.scan.clone() };
        let mut reason = None;
        while self.task < self.goals.len() && t >= self.goals[self.task].end_time() - 1e-9 {
            actions.push(Action::TaskDone { index: self.task, t });
            self.task += 1;
            self.unmet = None;
            reason = Some(Reason::TaskChanged);
        }
        // Past its last task a UAV holds where its plan stops, and keeps checking and yielding
        // like any other: it must not fly on unchecked.
        let holding = self.task >= self.goals.len() && self.plan.is_some();
        if holding && self.renew_hold(t) && reason == Some(Reason::TaskChanged) {
            reason = None;
        }
        let goal = if holding { self.hold } else { self.goal(t) };
        let Some(goal) = goal else {
            if self.pending.as_ref().is_some_and(|pending| t >= pending.at - 1e-9) {
                self.pending = None;
            }
            if t >= self.next_sample - 1e-9 {
                self.next_sample = t + self.cfg.ts;
                if self.cfg.rebroadcast == Rebroadcast::EverySample {
                    self.publish(t, p, &mut actions);
                }
            }
            return actions;
        };
        let mut neighbours = self.neighbour_list(t);
        let last_heard: Vec<DVec3> =
            neighbours.iter().map(|n| self.neighbours.get(&n.id).map_or(DVec3::NAN, |k| k.position)).collect();
        let bodies = self.bodies.moving_obstacles(t, &neighbours, &last_heard, &self.cfg.bodies);
        neighbours.extend(bodies);
        let s = self.cfg.settings;
        let sampling = t >= self.next_sample - 1e-9;
        if sampling {
            self.next_sample = t + self.cfg.ts;
            self.update_sensed_map();
            if !holding {
                self.watch_progress(t, p, goal, &mut actions);
            }
        }
        let fixed_arrival = match self.goals.get(self.task) {
            Some(Goal::Fixed { .. }) | None => true,
            Some(Goal::Moving { arrive, .. }) => t < *arrive,
        };
        let frozen = fixed_arrival && goal.time - t < self.cfg.freeze;
        // Conflict alarm, at every tick, certified between samples.
        let window = Window { t0: t, length: s.look_ahead.min(self.horizon(t, goal)), dt: s.sample_dt };
        let (mut checked, mut conflict) = self.alarm(t, &neighbours, window);
        // The delay check: a new plan waiting out the delay window is dropped for a plan that it
        // crossed on the radio and that comes first, or for what does not talk (a body, a wall);
        // it is flown once the window is over.
        let mut dropped = false;
        if let Some(at) = self.pending.as_ref().map(|p| p.at) {
            let first: Vec<Neighbour> =
                checked.iter().filter(|nb| self.crossing(t, nb) == Some(Crossing::Theirs)).cloned().collect();
            let crossed = !first.is_empty()
                && self.plan.as_ref().is_some_and(|plan| {
                    first_conflict(plan, self.plan_speed, &first, &[], &[], window, s.alarm_clearance()).is_some()
                });
            let silent = matches!(conflict, Some(Conflict { with: Party::Body | Party::Obstacle, .. }));
            if crossed || silent {
                self.drop_pending(t, &mut actions);
                dropped = true;
                (checked, conflict) = self.alarm(t, &neighbours, window);
            } else if t >= at - 1e-9 {
                self.pending = None;
            }
        }
        drop(checked);
        let mine = match conflict {
            Some(Conflict { with: Party::Neighbour(j), t: at, .. }) if j > self.cfg.id => {
                // Theirs to resolve first; ours if it persists for a sampling period, or for the
                // round trip to them when the radio is slower than that, or at once if it comes
                // before that wait is over (they may be unable to: waiting would only waste it).
                // Not at once when the two plans crossed on the radio (each made without the
                // other): both acting at once, each against the other's abandoned plan, crossed
                // again at every round trip and came within 1.09 m (80 UAVs, 0.2 s + 0.05 s).
                let since = *self.deferred_since.get_or_insert(t);
                let latency = self.neighbours.get(&j).and_then(|k| k.latency).unwrap_or(0.0);
                let wait = self.cfg.ts.max(2.0 * latency).max(2.0 * self.cfg.delay_bound);
                t - since >= wait || (at <= since + wait && !self.crossed(j))
            }
            Some(_) => true,
            None => {
                self.deferred_since = None;
                false
            }
        };
        if self.plan.is_none() {
            reason = Some(Reason::Initial);
        } else if mine {
            reason = Some(if matches!(conflict, Some(Conflict { with: Party::Body, .. })) {
                Reason::Body
            } else {
                Reason::Conflict
            });
        } else if reason.is_none() && sampling && !frozen {
            let off = self.plan.as_ref().map_or(f64::INFINITY, |pl| (pl.state(t).p - p).length());
            if off > self.cfg.tracking_error_bound {
                reason = Some(Reason::TrackingError);
            } else if self.planned_goal.is_none() || self.route_runs_out(t) {
                reason = Some(Reason::Resume);
            } else if self.goal_changed(goal) {
                reason = Some(Reason::TargetChanged);
            } else if self.neighbour_replanned_near
                || (self.neighbour_replanned && off > ON_PLAN * self.cfg.tracking_error_bound)
            {
                reason = Some(Reason::NeighbourReplanned);
            }
        }
        // While a new plan waits out its delay window nothing else is replanned, but a vehicle off
        // its plan: what it would replan for is seen again once the window is over.
        if self.pending.is_some() {
            if reason == Some(Reason::TrackingError) {
                self.drop_pending(t, &mut actions);
                dropped = true;
            } else {
                reason = None;
            }
        }
        if sampling && self.pending.is_none() {
            self.neighbour_replanned = false;
            self.neighbour_replanned_near = false;
        }
        let mut published = false;
        let replanned = match reason {
            Some(reason) if goal.time - t >= 0.2 => {
                // A body that does not talk is dodged where it will be: the via point at the
                // predicted closest approach rather than at mid-time.
                let via_at = match conflict {
                    Some(c) if reason == Reason::Body => ((c.t - t) / (goal.time - t)).clamp(0.15, 0.85),
                    _ => 0.5,
                };
                self.weigh(t, p, &mut neighbours);
                let at = t + self.cfg.delay_window();
                // A plan that waits and still conflicts is made from now instead: the window's
                // wait would only narrow what can resolve it.
                let waited = if self.defers(t, at, p, reason, conflict, goal) {
                    self.replan_deferred(at, goal, reason, via_at, &neighbours, &mut actions)
                } else {
                    None
                };
                let outcome = match waited {
                    Some(outcome) => outcome,
                    None => self.replan(t, p, v, goal, reason, via_at, &neighbours, &mut actions),
                };
                if outcome != Replanned::Kept {
                    self.publish(t, p, &mut actions);
                    published = true;
                }
                true
            }
            // Too near the arrival to replan (under 0.2 s): a conflict there is said, not hidden.
            Some(Reason::Conflict | Reason::Body) => {
                if let Some(c) = conflict {
                    actions.push(Action::Unresolved(Unresolved { t, conflict: c }));
                }
                false
            }
            _ => false,
        };
        // On a lossy radio the plan in force is broadcast again every sampling instant, replanned
        // or not: a lost broadcast is made good, a neighbour coming into range learns it, and
        // silence means the sender is gone. A new plan is repeated at the next instants too
        // (`REPEATS`). On a lossless one the radio does the last two (`Rebroadcast::OnChange`).
        // A plan waiting out the delay goes out at every tick until it flies, so that a run of
        // losses shorter than the window's slack still lets it through in time.
        let waiting = self.pending.is_some();
        if self.cfg.rebroadcast == Rebroadcast::EverySample && !replanned && (sampling || waiting || self.repeats > 0) {
            self.repeats = self.repeats.saturating_sub(1);
            self.publish(t, p, &mut actions);
        } else if dropped && !published {
            // Its neighbours plan round the dropped plan until they hear it is off.
            self.publish(t, p, &mut actions);
        }
        actions
    }

    /// The conflict alarm over `window`: the neighbours it looks at (`not_clear`), less the plans
    /// that crossed the plan in force on the radio and drop themselves for it, and the plan in
    /// force's first conflict.
    fn alarm(&mut self, t: f64, neighbours: &[Neighbour], window: Window) -> (Vec<Neighbour>, Option<Conflict>) {
        let r = self.cfg.settings.alarm_clearance();
        let mut checked = self.not_clear(neighbours, window, r);
        checked.retain(|nb| self.crossing(t, nb) != Some(Crossing::Ours));
        let conflict = self
            .plan
            .as_ref()
            .and_then(|plan| first_conflict(plan, self.plan_speed, &checked, &self.obstacles, &self.solids, window, r));
        (checked, conflict)
    }

    /// Whether a replan at `t` for `reason` waits out the delay window, to be flown from `at`:
    /// on a delayed radio, among UAVs that talk, when the plan in force reaches `at` on the
    /// vehicle's side and nothing comes before it. A wall or a body is dodged at once, and so
    /// is a conflict that comes before the window is over.
    fn defers(&self, t: f64, at: f64, p: DVec3, reason: Reason, conflict: Option<Conflict>, goal: GoalState) -> bool {
        let Some(plan) = &self.plan else { return false };
        let among_talkers = matches!(
            reason,
            Reason::Conflict
                | Reason::NeighbourReplanned
                | Reason::Resume
                | Reason::TargetChanged
                | Reason::TaskChanged
        );
        at > t + 1e-9
            && self.pending.is_none()
            && among_talkers
            && conflict.is_none_or(|c| matches!(c.with, Party::Neighbour(_)) && c.t >= at)
            && goal.time - at >= 0.2
            && at < plan.t_end() - 1e-6
            && plan.switch_time().is_none_or(|sw| sw <= t + 1e-9)
            && (plan.state(t).p - p).length() <= self.cfg.tracking_error_bound
    }

    /// A replan from the plan in force's state at `at`, flown from then if it is not dropped
    /// before (the delay check): until `at` the UAV flies the plan in force, which every
    /// neighbour has heard, and the plan it broadcasts carries both. None, with nothing changed
    /// or said, when it found nothing conflict-free, or (yielded before) nothing that meets its
    /// goal.
    fn replan_deferred(
        &mut self,
        at: f64,
        goal: GoalState,
        reason: Reason,
        via_fraction: f64,
        neighbours: &[Neighbour],
        actions: &mut Vec<Action>,
    ) -> Option<Replanned> {
        let committed_plan = self.plan.clone()?;
        let start = committed_plan.state(at);
        let committed = self.committed();
        let (version, said, solves) = (self.version, actions.len(), self.solves);
        let outcome = self.replan(at, start.p, start.v, goal, reason, via_fraction, neighbours, actions);
        // A UAV that yielded and still misses its goal from a window ahead tries from now: each
        // try made from its braking plan a window ahead started slower, and one stopped 40 m
        // short among trees (configs/stress/forest.toml on 30 % loss, 0.2 s + 0.05 s), where
        // replanning every such try at once took circle swaps inside R_safe (100 UAVs: 0.71 m).
        let still_short = reason == Reason::Resume && self.planned_goal.is_none();
        if outcome == Replanned::Unresolved || still_short {
            self.restore(committed);
            self.version = version;
            self.solves = solves;
            actions.truncate(said);
            return None;
        }
        if self.version != version
            && let Some(candidate) = &self.plan
        {
            match Plan::switched(&committed_plan, candidate) {
                Ok(both) => {
                    self.plan_speed = self.plan_speed.max(committed.plan_speed);
                    self.plan = Some(both);
                    self.pending = Some(Pending { at, committed });
                    actions.push(Action::Waits { t: at - self.cfg.delay_window(), at });
                }
                // Each run is within `Plan::MAX_SEGMENTS`: not expected; the plan in force stands.
                Err(_) => self.restore(committed),
            }
        }
        Some(outcome)
    }

    /// The plan in force and what is kept of it (`Committed`).
    fn committed(&self) -> Committed {
        Committed {
            plan: self.plan.clone(),
            plan_speed: self.plan_speed,
            planned_goal: self.planned_goal,
            unmet: self.unmet,
            route_nodes: self.route_nodes.clone(),
            route_rest: self.route_rest.clone(),
            route_map_revision: self.route_map_revision,
            late_until: self.late_until,
        }
    }

    /// Back to `c` as the plan in force, as a new version (its neighbours hold another).
    fn restore(&mut self, c: Committed) {
        self.plan = c.plan;
        self.plan_speed = c.plan_speed;
        self.planned_goal = c.planned_goal;
        self.unmet = c.unmet;
        self.route_nodes = c.route_nodes;
        self.route_rest = c.route_rest;
        self.route_map_revision = c.route_map_revision;
        self.late_until = c.late_until;
        self.version += 1;
        self.repeats = REPEATS;
    }

    /// Drops the new plan waiting out its delay window, if one is: the plan in force before it
    /// flies on.
    fn drop_pending(&mut self, t: f64, actions: &mut Vec<Action>) {
        if let Some(pending) = self.pending.take() {
            self.restore(pending.committed);
            actions.push(Action::Dropped { t });
        }
    }

    /// The neighbours the conflict alarm must look at over `window` against `r`: every sensed
    /// body, and each heard plan not certified clear of the plan in force there. A certificate
    /// covers `CLEAR_AHEAD` s past the window and stands until either plan changes, so a far
    /// neighbour costs a check every few seconds instead of every tick; leaving it out gives
    /// the alarm's answer exactly (`conflict::clear_until`).
    fn not_clear(&mut self, neighbours: &[Neighbour], window: Window, r: f64) -> Vec<Neighbour> {
        let Some(plan) = &self.plan else { return neighbours.to_vec() };
        let (from, end) = (window.t0, window.t0 + window.length + 1e-6);
        let mut out = Vec::new();
        for nb in neighbours {
            let known = match nb.party() {
                Party::Neighbour(id) => self.neighbours.get_mut(&id).filter(|k| Arc::ptr_eq(&k.plan, &nb.plan)),
                _ => None,
            };
            let Some(known) = known else {
                out.push(nb.clone());
                continue;
            };
            let own = self.version;
            let covers = |c: &Clear| c.own == own && c.from <= from && end <= c.span.until;
            // Asked again only once the window has moved past what stood in the way.
            let stale = |c: &Clear| c.own != own || (!covers(c) && from >= c.span.retry);
            if known.clear.is_none_or(|c| stale(&c)) {
                let span = clear_until(plan, self.plan_speed, nb, from, window.length + CLEAR_AHEAD, window.dt, r);
                known.clear = Some(Clear { own, from, span });
            }
            if !known.clear.is_some_and(|c| covers(&c)) {
                out.push(nb.clone());
            }
        }
        out
    }

    /// Whether the plan in force and neighbour `j`'s were made less than the radio's longest
    /// delay apart, so that neither was made knowing the other. Both sides judge it alike
    /// (`made_at`), and both hold the same two plans.
    fn crossed(&self, j: u32) -> bool {
        let (Some(own), Some(theirs)) = (self.own_made(), self.neighbours.get(&j)) else { return false };
        self.cfg.delay_bound > 0.0 && (own - theirs.made).abs() < self.cfg.delay_bound
    }

    fn publish(&self, t: f64, p: DVec3, actions: &mut Vec<Action>) {
        if let Some(plan) = &self.plan {
            actions.push(Action::Publish(PlanMessage {
                id: self.cfg.id,
                version: self.version,
                t,
                position: p.to_array(),
                segments: plan.params(),
            }));
        }
    }

    fn goal_changed(&self, goal: GoalState) -> bool {
        match self.planned_goal {
            None => true,
            Some(was) => {
                (was.time - goal.time).abs() > 1e-6
                    || (was.p - goal.p).length() > 1e-3
                    || (was.v - goal.v).length() > 1e-3
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn replan(
        &mut self,
        t: f64,
        p: DVec3,
        v: DVec3,
        goal: GoalState,
        reason: Reason,
        via_fraction: f64,
        neighbours: &[Neighbour],
        actions: &mut Vec<Action>,
    ) -> Replanned {
        let s = self.cfg.settings;
        let (p0, v0) = self.anchor(t, p, v, goal);
        let route_solids = self.reachable_solids(t, p0, goal);
        // Straight to the goal, or along a route round the buildings in the way.
        let leg = self.leg(t, p0, v0, goal, &route_solids);
        let lateral = (0.5 * (leg.goal.p - p0).length()).clamp(5.0, 25.0);
        // The local problem and its checks look one window ahead, and a plan within v_max gets no
        // farther than this in it: the solids beyond cannot matter to a feasible plan (a city's
        // hundred blocks cost every evaluation a hundred distance queries).
        let window = self.horizon(t, goal);
        let near = s.v_max * window + s.plan_clearance() + 2.0;
        let solids: Vec<Solid> = route_solids.iter().copied().filter(|x| x.signed_distance(p0) <= near).collect();
        let problem = Problem {
            t0: t,
            p0,
            v0,
            a0: self.plan.as_ref().map_or(DVec3::ZERO, |pl| pl.state(t).a),
            t_goal: leg.goal.time,
            p_goal: leg.goal.p,
            v_goal: leg.goal.v,
            neighbours,
            obstacles: &self.obstacles,
            solids: &solids,
            settings: &s,
            shape: Shape::Single,
            via_range: DVec3::new(lateral, lateral, 3.0),
            window,
            via_fraction,
            tail: &leg.tail,
        };
        let checker = Checker {
            settings: s,
            neighbours,
            obstacles: &self.obstacles,
            solids: &solids,
            ground: self.solids.contains(&Solid::Ground),
            t,
            window: problem.window,
        };
        // Sampled once: every solve and every candidate of this replan shares the window.
        let prepared = problem.prepare();
        let warm = self.warm_start();
        self.solves += 1;
        let seed = self.cfg.seed ^ (u64::from(self.cfg.id) << 32) ^ self.solves.wrapping_mul(0x9E37_79B9);
        let mut effort = (0u32, 0u32);
        let mut candidates: Vec<Candidate> = Vec::new();
        let take = |sol: Solution, shape: Shape, effort: &mut (u32, u32)| {
            effort.0 += sol.evaluations;
            effort.1 += sol.iterations;
            checker.candidate(sol.plan, shape, leg.on_time, Source::Solved, &prepared)
        };
        if self.record {
            actions.push(Action::Problem(Box::new(RecordedProblem::of(self.cfg.id, &problem, &warm, seed))));
        }
        if let Some(sol) = solve_prepared(&prepared, &warm, seed) {
            candidates.push(take(sol, Shape::Single, &mut effort));
        }
        if !candidates.first().is_some_and(|c| c.evaluation.feasible(&s)) {
            // The via problem from the plan in force, then, if that ends in conflict, from a via
            // point nudged to either side: a body that moved can leave the old detour's side
            // the wrong one, and SQP does not cross the obstacle to the other.
            let via = Problem { shape: Shape::Via, ..problem.clone() };
            let via_prepared = prepared.for_problem(&via);
            let first = self.via_warm_start(&via, &warm);
            let nudged = via_start(&warm, self.cfg.id);
            let mut mirrored = nudged.clone();
            mirrored[7] = -mirrored[7];
            let mut tried: Vec<Vec<f64>> = Vec::new();
            // Only among bodies: elsewhere the old side is the known one (on sensing alone a fresh side
            // leads into walls not yet seen).
            let starts = if neighbours.iter().any(|n| n.inflation.is_body()) { 3 } else { 1 };
            for (k, x0) in [first, nudged, mirrored].into_iter().enumerate().take(starts) {
                if tried.contains(&x0) || candidates.iter().any(|c| c.evaluation.feasible(&s)) {
                    continue;
                }
                // Another side helps against a conflict, not against the limits.
                let last = candidates.last().filter(|c| c.shape == Shape::Via);
                if last.is_some_and(|c| {
                    !matches!(c.evaluation.violation(&s), Some(Violation::Neighbours | Violation::Obstacles))
                }) {
                    break;
                }
                if self.record {
                    let r = RecordedProblem::of(self.cfg.id, &via, &x0, seed ^ (1 + k as u64));
                    actions.push(Action::Problem(Box::new(r)));
                }
                if let Some(sol) = solve_prepared(&via_prepared, &x0, seed ^ (1 + k as u64)) {
                    candidates.push(take(sol, Shape::Via, &mut effort));
                }
                tried.push(x0);
            }
        }
        // The leg's own plans, one coupling on every axis: from rest (or moving along the chord)
        // that is the chord itself, which the route layer found clear of the buildings, so it is
        // there when the solvers end in a poor optimum between walls.
        if !candidates.iter().any(|c| c.evaluation.feasible(&s))
            && !self.map.is_empty()
            && let Some(bounds) = problem.bounds()
        {
            let (lo, hi) = bounds.iter().fold((s.k_min, s.k_max), |(lo, hi), b| (lo.max(b.0), hi.min(b.1)));
            for share in [0.5, 0.25, 0.75] {
                let k = lo + (hi - lo) * share;
                if hi >= lo
                    && let Some(plan) = problem.plan(&[k; 3])
                {
                    let c = checker.candidate(plan, Shape::Single, leg.on_time, Source::Solved, &prepared);
                    let feasible = c.evaluation.feasible(&s);
                    candidates.push(c);
                    if feasible {
                        break;
                    }
                }
            }
        }
        // The solvers' best, by the penalised cost with the certified separations.
        let best = candidates
            .iter()
            .min_by(|a, b| penalised(&problem, &a.evaluation).total_cmp(&penalised(&problem, &b.evaluation)));
        let violation = match best {
            None => Some(Violation::NoPlan),
            Some(c) => c.evaluation.violation(&s),
        };
        let report_cost = best.map_or(f64::NAN, |c| c.evaluation.cost);
        let mut chosen = best.filter(|c| c.evaluation.feasible(&s)).cloned();
        // A late plan in force is flown to its route's first node while no plan meets the goal:
        // replanned late from its own slow start at every instant, a UAV stood still (a 32-UAV
        // maze, seed 5).
        if chosen.as_ref().is_none_or(|c| !c.reaches_goal)
            && self.planned_goal.is_none()
            && t < self.late_until
            && let Some(current) = &self.plan
        {
            let c = checker.candidate(current.clone(), Shape::Single, false, Source::InForce, &prepared);
            if c.evaluation.feasible(&s) {
                chosen = Some(c);
            }
        }
        // The plan in force, if it still meets this goal safely (or no plan to it exists from here,
        // as when a tracking UAV rides its target with a different velocity: it keeps riding).
        let keeps_goal =
            self.planned_goal == Some(goal) || (violation == Some(Violation::NoPlan) && self.planned_goal.is_some());
        if chosen.is_none()
            && keeps_goal
            && let Some(current) = &self.plan
        {
            let c = checker.candidate(current.clone(), Shape::Single, true, Source::InForce, &prepared);
            if c.evaluation.feasible(&s) {
                chosen = Some(c);
            }
        }
        // The route at its fastest, late, when the straight line found nothing.
        let mut late_route: Vec<f64> = Vec::new();
        let mut late_rest: Vec<Trajectory> = Vec::new();
        if chosen.is_none()
            && let Some(late) = &leg.late
        {
            let lp = Problem {
                t_goal: late.goal.time,
                p_goal: late.goal.p,
                v_goal: late.goal.v,
                tail: &late.tail,
                ..problem.clone()
            };
            for shape in [Shape::Single, Shape::Via] {
                let x0 = if shape == Shape::Single { warm.clone() } else { via_start(&warm, self.cfg.id) };
                let lp = Problem { shape, ..lp.clone() };
                if let Some(sol) = solve_prepared(&prepared.for_problem(&lp), &x0, seed ^ 3) {
                    let c = take(sol, shape, &mut effort);
                    if c.evaluation.feasible(&s) {
                        late_route = late.tail.iter().map(|x| x.t_start()).collect();
                        late_rest = late.rest.clone();
                        chosen = Some(Candidate { reaches_goal: false, source: Source::Other, ..c });
                        break;
                    }
                }
            }
        }
        // Why a plan that misses the goal flies, if one does (a route too long for the time left
        // is flown at its fastest: the limits).
        let mut unmet = match violation {
            None if !leg.on_time || !late_route.is_empty() => UnmetReason::Limits,
            Some(Violation::Neighbours) => UnmetReason::InTheWay(
                best.and_then(|c| checker.closest(&c.plan, c.speed)).unwrap_or(Party::Neighbour(0)),
            ),
            Some(Violation::Obstacles) => UnmetReason::InTheWay(Party::Obstacle),
            Some(Violation::Speed | Violation::Acceleration) => UnmetReason::Limits,
            Some(Violation::NoPlan) | None => UnmetReason::NoPlan,
        };
        // Only the limits stood in the way: the same goal, later.
        let mut late_nodes: Vec<f64> = late_route;
        // A plan this ladder made at an earlier instant, still safe, arrives at its later goal's
        // time: a later goal no earlier than that is not solved again (the plan in force flies,
        // by the rung below). A tracking UAV behind its target solved up to six later goals at
        // every instant, 45 ms; earlier ones are still tried, so lateness still shrinks.
        let later_in_force = self
            .plan
            .as_ref()
            .filter(|_| chosen.is_none() && self.later_for.is_some_and(|(task, _)| task == self.task))
            .map(|current| checker.candidate(current.clone(), Shape::Single, false, Source::InForce, &prepared))
            .filter(|c| c.evaluation.feasible(&s));
        let kept_until = later_in_force.as_ref().and(self.later_for).map(|(_, arrive)| arrive);
        let mut from_ladder: Option<f64> = None;
        if chosen.is_none() && matches!(violation, Some(Violation::Speed | Violation::Acceleration)) {
            'later: for factor in [1.5, 2.0, 3.0] {
                let time = t + (goal.time - t) * factor;
                if kept_until.is_some_and(|arrive| time >= arrive - 1e-9) {
                    continue;
                }
                let Some(later) = self.goals.get(self.task).and_then(|g| g.met_at(self.task, self.target, time)) else {
                    break;
                };
                // Along the route again, timed to the later goal, when there is one.
                let late_leg = if leg.tail.is_empty() { None } else { Some(self.leg(t, p0, v0, later, &route_solids)) };
                let (to, tail, rest) = match &late_leg {
                    Some(l) => (l.goal, l.tail.as_slice(), l.rest.as_slice()),
                    None => (later, &[][..], &[][..]),
                };
                // Beyond what a point mass within the limits could reach by then: no solve would
                // find a plan (a tracking UAV behind its target tried six, 45 ms, every instant).
                if !may_reach(&s, t, p0, v0, &to) {
                    continue;
                }
                let late = Problem { t_goal: to.time, p_goal: to.p, v_goal: to.v, tail, ..problem.clone() };
                for shape in [Shape::Single, Shape::Via] {
                    let x0 = if shape == Shape::Single { warm.clone() } else { via_start(&warm, self.cfg.id) };
                    let late = Problem { shape, ..late.clone() };
                    if let Some(sol) = solve_prepared(&prepared.for_problem(&late), &x0, seed ^ 2) {
                        let c = take(sol, shape, &mut effort);
                        if c.evaluation.feasible(&s) {
                            late_nodes = tail.iter().map(|x| x.t_start()).collect();
                            late_rest = rest.to_vec();
                            chosen = Some(Candidate { reaches_goal: false, source: Source::Other, ..c });
                            unmet = UnmetReason::Limits;
                            from_ladder = Some(time);
                            break 'later;
                        }
                    }
                }
            }
        }
        // The plan in force, safe though it no longer meets the goal exactly (a moving target's
        // prediction moved): better than braking.
        if chosen.is_none() {
            chosen = later_in_force;
        }
        if chosen.is_none()
            && let Some(current) = &self.plan
        {
            let c = checker.candidate(current.clone(), Shape::Single, false, Source::InForce, &prepared);
            if c.evaluation.feasible(&s) {
                chosen = Some(c);
            }
        }
        // Yield: brake and hold, straight ahead or stepping aside, if that is conflict-free.
        let mut last_resort: Vec<Candidate> = Vec::new();
        if chosen.is_none() {
            last_resort = braking_plans(t, p0, v0, &s)
                .into_iter()
                .map(|pl| checker.candidate(pl, Shape::Single, false, Source::Other, &prepared))
                .collect();
            chosen = last_resort
                .iter()
                .filter(|c| c.evaluation.feasible(&s))
                .min_by(|a, b| penalised(&problem, &a.evaluation).total_cmp(&penalised(&problem, &b.evaluation)))
                .cloned();
        }
        let effort_report = |feasible: bool| SolveReport {
            t,
            reason,
            shape: best.map_or(Shape::Single, |c| c.shape),
            evaluations: effort.0,
            iterations: effort.1,
            cost: report_cost,
            feasible,
            violation,
        };
        let mut resolved = true;
        let chosen = match chosen {
            Some(c) => c,
            None => {
                // Nothing within the limits is conflict-free: the most clearance, counted up to
                // R_safe (gains under 5 cm give way to the penalised cost: a centimetre's graze is
                // not worth a wild detour), among everything within the limits.
                let margin = |e: &Evaluation| e.min_neighbour_distance.min(e.min_obstacle_distance).min(s.r_safe);
                let better = |c: &Candidate, than: &Candidate| {
                    let gain = margin(&c.evaluation) - margin(&than.evaluation);
                    gain > 0.05
                        || (gain > -0.05 && penalised(&problem, &c.evaluation) < penalised(&problem, &than.evaluation))
                };
                let mut pool: Vec<Candidate> =
                    candidates.iter().chain(&last_resort).filter(|c| c.evaluation.within_limits(&s)).cloned().collect();
                if let Some(current) = &self.plan {
                    pool.push(checker.candidate(
                        current.clone(),
                        Shape::Single,
                        self.planned_goal == Some(goal),
                        Source::InForce,
                        &prepared,
                    ));
                }
                let mut pick: Option<Candidate> = None;
                for c in pool {
                    if pick.as_ref().is_none_or(|p| better(&c, p)) {
                        pick = Some(c);
                    }
                }
                let Some(pick) = pick else {
                    // Nothing at all within the limits from here: keep flying the plan in force.
                    actions.push(Action::Solved(effort_report(false)));
                    return Replanned::Kept;
                };
                let window = checker.window();
                if let Some(conflict) = first_conflict(
                    &pick.plan,
                    pick.speed,
                    neighbours,
                    &self.obstacles,
                    &solids,
                    window,
                    s.alarm_clearance(),
                ) {
                    actions.push(Action::Unresolved(Unresolved { t, conflict }));
                    resolved = false;
                }
                pick
            }
        };
        actions.push(Action::Solved(effort_report(violation.is_none())));
        // Said once per task and reason, not at every retry.
        let missing = (!chosen.reaches_goal).then_some(unmet);
        if missing.is_some()
            && missing != self.unmet
            && let Some(task) = self.task()
        {
            actions.push(Action::Unmet(Unmet { task, t, reason: unmet, at: p0.to_array() }));
        }
        self.unmet = missing;
        self.planned_goal = chosen.reaches_goal.then_some(goal);
        match chosen.source {
            Source::Solved => {
                self.route_nodes = leg.tail.iter().map(|x| x.t_start()).collect();
                self.route_rest = leg.rest;
                self.route_map_revision = self.map_revision;
            }
            Source::InForce => {}
            // A later goal's route, or none (braking).
            Source::Other => {
                self.route_nodes = late_nodes;
                self.route_rest = late_rest;
            }
        }
        // Only a plan along a route too long for the time left (the solvers' own, `leg.on_time`
        // false) is kept so; a fallback's late plan (round a trunk, or braking) is not: kept, it
        // stalled in a forest where trying the goal again at the next instant got through.
        self.later_for = match chosen.source {
            Source::InForce => self.later_for,
            _ => from_ladder.map(|arrive| (self.task, arrive)),
        };
        self.late_until = match (chosen.reaches_goal, chosen.source) {
            (true, _) => f64::NEG_INFINITY,
            (false, Source::InForce) => self.late_until,
            (false, Source::Solved) => self.route_nodes.first().copied().unwrap_or(f64::NEG_INFINITY),
            (false, Source::Other) => f64::NEG_INFINITY,
        };
        self.deferred_since = None;
        if self.plan.as_ref() != Some(&chosen.plan) {
            self.version += 1;
            self.plan = Some(chosen.plan);
            self.plan_speed = chosen.speed;
            self.repeats = REPEATS;
        }
        if resolved { Replanned::Resolved } else { Replanned::Unresolved }
    }

    /// The via problem's start: the plan in force's couplings and, when it passes off the
    /// straight Hermite path, the offset that puts the via point where it is at the new mid-time
    /// (a conflict replan usually moves a via plan only a little); otherwise the nudged default.
    fn via_warm_start(&self, via: &Problem, warm: &[f64]) -> Vec<f64> {
        let mut x0 = via_start(warm, self.cfg.id);
        // The segments the plan in force's local problem decided (before its route's tail).
        if let Some(plan) = &self.plan
            && let decided = self.decided(plan)
            && decided.len() == 2
        {
            let (base, _, tm) = via.via(DVec3::ZERO);
            let offset = plan.state(tm).p - base;
            let first = decided[0].params().k;
            let last = decided[1].params().k;
            x0 = [first.as_slice(), last.as_slice(), &offset.to_array()].concat();
        }
        x0
    }

    /// The segments of `plan` (the plan in force) that its local problem decided: those before its
    /// route's tail.
    fn decided<'p>(&self, plan: &'p Plan) -> &'p [Trajectory] {
        let run = plan.last_run();
        let n = run.iter().take_while(|x| self.route_nodes.first().is_none_or(|r| x.t_start() < *r)).count();
        &run[..n.max(1)]
    }

    /// Where a replan at `t` starts: on the plan in force where the vehicle is near it, else
    /// where it is (`p`, `v`).
    fn anchor(&self, t: f64, p: DVec3, v: DVec3, goal: GoalState) -> (DVec3, DVec3) {
        let (mut p0, mut v0) = match self.plan.as_ref().map(|pl| pl.state(t)) {
            Some(ps) if (ps.p - p).length() <= self.cfg.tracking_error_bound => (ps.p, ps.v),
            _ => (p, v),
        };
        // An axis within a micrometre of riding its goal (a tracking UAV's altitude, say) is made to
        // ride it exactly: rounding noise there would make the axis degenerate, with no plan at all.
        let duration = goal.time - t;
        for a in 0..3 {
            let chi = goal.p[a] - p0[a] - goal.v[a] * duration;
            if chi.abs() < 1e-6 && ((goal.v[a] - v0[a]) * duration).abs() < 1e-6 {
                p0[a] = goal.p[a] - goal.v[a] * duration;
                v0[a] = goal.v[a];
            }
        }
        (p0, v0)
    }

    /// The known solids a plan from `p0` at `t` to `goal` can reach: only those matter.
    fn reachable_solids(&self, t: f64, p0: DVec3, goal: GoalState) -> Vec<Solid> {
        let s = &self.cfg.settings;
        let reach = s.v_max * (goal.time - t).min(s.plan_window()) + (goal.p - p0).length() + s.r_safe;
        self.solids.iter().copied().filter(|x| x.signed_distance(p0) <= reach).collect()
    }

    /// Routes the first leg before the first instant, at `t` from a hover at `start` (the
    /// mission's start): the route and the chain's couplings are remembered (`route_memo`,
    /// `chain_memo`), so the first instant, if it starts there, finds them again and only solves.
    /// Exact: the memos give what searching again would.
    pub fn preflight(&mut self, t: f64, start: DVec3) {
        let Some(goal) = self.goal(t) else { return };
        if self.map.is_empty() || self.plan.is_some() {
            return;
        }
        let (p0, v0) = self.anchor(t, start, DVec3::ZERO, goal);
        let solids = self.reachable_solids(t, p0, goal);
        let _ = self.leg(t, p0, v0, goal, &solids);
    }

    /// [`route::Map::route`] on the map as it stands, remembered for the last ends asked.
    fn route_on_map(&self, from: DVec3, to: DVec3) -> Result<route::Route, route::RouteError> {
        let key = RouteMemo::key(from, to, self.map_revision);
        let mut memo = self.route_memo.borrow_mut();
        if let Some(m) = memo.as_ref().filter(|m| m.key == key) {
            return m.route.clone();
        }
        self.route_searches.set(self.route_searches.get() + 1);
        let route = self.map.route(from, to);
        *memo = Some(RouteMemo { key, route: route.clone() });
        route
    }

    /// What the local problem plans to from (`p0`, `v0`) at `t` for `goal`: the goal itself when
    /// the straight line keeps clear of the known buildings; else the first node of a route
    /// round them, with the route's tail timed to the goal. A replan keeps the route of the plan
    /// in force (from its first node at least `ROUTE_LEAD` s ahead) while that plan meets the
    /// goal, so the times of the route's corners stand; a new route is searched otherwise.
    fn leg(&self, t: f64, p0: DVec3, v0: DVec3, goal: GoalState, solids: &[Solid]) -> Leg {
        let direct = Leg { goal, tail: Vec::new(), on_time: true, late: None, rest: Vec::new() };
        if self.map.is_empty() {
            return direct;
        }
        if self.planned_goal == Some(goal)
            && let Some(plan) = &self.plan
            && !self.route_nodes.is_empty()
            && self.route_map_revision == self.map_revision
        {
            let ahead = self.route_nodes.iter().copied().find(|n| *n >= t + ROUTE_LEAD);
            let from = match ahead {
                Some(node) => {
                    let run = plan.last_run();
                    run.iter().position(|x| x.t_start() == node).map(|i| &run[i..])
                }
                // Past the plan's last node: on to the part of the route it did not carry.
                None => (!self.route_rest.is_empty()).then_some(&[][..]),
            };
            match from {
                Some(carried) => {
                    let tail: Vec<Trajectory> = carried.iter().chain(&self.route_rest).copied().collect();
                    let first = &tail[0];
                    let st = first.state(first.t_start());
                    let node = GoalState { time: first.t_start(), p: st.p, v: st.v };
                    return Leg::windowed(node, tail, true);
                }
                None if ahead.is_none() => return direct,
                None => {}
            }
        }
        // A neighbour parked on the way (holding past its last task, or hovering) stands in a
        // street like a post: routes go round it, or the fixed tail would run into it for good.
        let parked = self.parked(t);
        let routed = if parked.is_empty() {
            self.route_on_map(p0, goal.p)
        } else {
            let all: Vec<route::Prism> = self
                .known
                .iter()
                .copied()
                .chain(self.walls.iter().map(|w| w.prism()))
                .chain(parked.iter().map(|q| route::Prism {
                    footprint: route::Footprint::Circle { center: [q.x, q.y], radius: PARKED_RADIUS },
                    top: -q.z + PARKED_RADIUS,
                }))
                .collect();
            self.route_searches.set(self.route_searches.get() + 1);
            route_map(&all, &self.cfg).route(p0, goal.p)
        };
        let Ok(route) = routed else { return direct };
        if route.is_direct() {
            return direct;
        }
        let s = &self.cfg.settings;
        let lim = s.route_limits();
        let field = Obstacles::new(&self.obstacles, solids);
        let clear = s.plan_clearance();
        let keeps_clear = |x: &Trajectory| {
            (0..=16)
                .all(|i| field.distance(x.state(x.t_start() + x.duration() * i as f64 / 16.0).p, clear + 1.0) >= clear)
        };
        let arrival = |g: GoalState| route::Arrival { time: g.time, p: g.p, v: g.v };
        let node = |a: route::Arrival| GoalState { time: a.time, p: a.p, v: a.v };
        let memo = &mut *self.chain_memo.borrow_mut();
        match memo.chain(&route.points, t, v0, arrival(goal), &lim, keeps_clear) {
            Ok(c) => Leg::windowed(node(c.node), c.tail, true),
            Err(route::ChainError::TooLate { least, .. }) => {
                // The route at its fastest: late, but along the route rather than held in front
                // of the first wall. Where the route is only a slight detour (a trunk in a
                // forest), the straight line first: a via point may bend round what the chain's
                // slow turns cannot make in time.
                let late = GoalState { time: t + least * 1.05 + 0.5, ..goal };
                let late = memo
                    .chain(&route.points, t, v0, arrival(late), &lim, keeps_clear)
                    .ok()
                    .map(|c| Box::new(Leg::windowed(node(c.node), c.tail, false)));
                match late {
                    Some(late) if route.length() > SLIGHT_DETOUR * p0.distance(goal.p) => *late,
                    late => Leg { late, ..direct },
                }
            }
            Err(route::ChainError::NoFit) => direct,
        }
    }

    /// Whether the plan in force carries only part of its route and ends within the look-ahead
    /// (and a sampling period): time to plan on along the rest.
    fn route_runs_out(&self, t: f64) -> bool {
        let ahead = self.cfg.settings.look_ahead + self.cfg.ts;
        !self.route_rest.is_empty() && self.plan.as_ref().is_some_and(|p| p.t_end() < t + ahead)
    }

    /// Liveness: a UAV whose plan misses its goal and that has come no nearer it for
    /// `stuck_after` s says it is stuck, where, and held by what (once, until it makes progress).
    fn watch_progress(&mut self, t: f64, p: DVec3, goal: GoalState, actions: &mut Vec<Action>) {
        let Some(task) = self.task() else { return };
        let d = p.distance(goal.p);
        let g = match &mut self.progress {
            Some(g) if g.task == task && d > g.nearest - PROGRESS => g,
            _ => {
                self.progress = Some(Progress { task, nearest: d, since: t, said: false });
                return;
            }
        };
        if g.said || t - g.since < self.cfg.stuck_after {
            return;
        }
        if let Some(why) = self.unmet {
            let by = match why {
                UnmetReason::InTheWay(party) | UnmetReason::Stuck { by: Some(party) } => Some(party),
                _ => None,
            };
            g.said = true;
            actions.push(Action::Unmet(Unmet { task, t, reason: UnmetReason::Stuck { by }, at: p.to_array() }));
        }
    }

    /// Rebuilds the walls, and with them the route map and the solids planned with, when what the
    /// sensor saw beyond the known buildings changed: the remembered points (or, with the memory
    /// off, the latest scan).
    fn update_sensed_map(&mut self) {
        let walls = if self.cfg.memory > 0 {
            if self.sensed_from == Some(self.memory.revision()) {
                return;
            }
            self.sensed_from = Some(self.memory.revision());
            sensed::walls(self.memory.points(), &self.known_map)
        } else {
            sensed::walls(self.scan.iter().copied(), &self.known_map)
        };
        if walls != self.walls {
            let all: Vec<route::Prism> = self.known.iter().copied().chain(walls.iter().map(|w| w.prism())).collect();
            self.map = route_map(&all, &self.cfg);
            self.solids = self.known_solids.iter().copied().chain(walls.iter().map(|w| w.solid())).collect();
            self.walls = walls;
            self.map_revision += 1;
        }
    }

    /// Where the neighbours still heard that stay put over the look-ahead are (in id order).
    fn parked(&self, t: f64) -> Vec<DVec3> {
        let horizon = self.cfg.settings.look_ahead;
        self.neighbours
            .values()
            .filter(|k| self.still_heard(t, k))
            .filter_map(|k| {
                let (a, b) = (k.plan.state(t), k.plan.state(t + horizon));
                (a.p.distance(b.p) < PARKED_RADIUS && a.v.length() < 0.1 && b.v.length() < 0.1).then_some(a.p)
            })
            .collect()
    }

    /// The current plan's couplings, or the middle of the box.
    fn warm_start(&self) -> Vec<f64> {
        match &self.plan {
            Some(plan) => plan.last_run()[0].params().k.to_vec(),
            None => vec![0.5 * (self.cfg.settings.k_min + self.cfg.settings.k_max); 3],
        }
    }
}

/// `prisms` grown by the plans' clearance, for the route layer.
fn route_map(prisms: &[route::Prism], cfg: &CoreConfig) -> route::Map {
    let clear = cfg.settings.plan_clearance();
    let clearance = route::Clearance { clearance: clear, pad: route::PAD, ceiling: cfg.ceiling, lane: 2.0 * clear };
    route::Map::new(prisms, clearance)
}

/// The via-point problem's start: both segments with the single segment's couplings, the via point
/// nudged sideways (by id, so two UAVs head-on go different ways) so that a symmetric head-on
/// start is not a saddle.
fn via_start(warm: &[f64], id: u32) -> Vec<f64> {
    let mut x0 = vec![warm[0], warm[1], warm[2], warm[0], warm[1], warm[2], 0.0, 0.0, 0.0];
    x0[7] = if id.is_multiple_of(2) { 1.0 } else { -1.0 };
    x0
}

/// What one replan checks candidates against.
struct Checker<'a> {
    settings: Settings,
    neighbours: &'a [Neighbour],
    obstacles: &'a [DVec3],
    solids: &'a [Solid],
    /// Whether the ground is known: then it is kept clear of over the whole plan.
    ground: bool,
    t: f64,
    /// How long separation is checked, s.
    window: f64,
}

impl Checker<'_> {
    fn window(&self) -> Window {
        let s = &self.settings;
        Window { t0: self.t, length: self.window, dt: s.sample_dt }
    }

    /// A plan rated by the local problem, with its exact limits and certified clearance: from
    /// everything over the window, and from the ground to the plan's end.
    fn candidate(
        &self,
        plan: Plan,
        shape: Shape,
        reaches_goal: bool,
        source: Source,
        prepared: &Prepared,
    ) -> Candidate {
        let evaluation = exact_limits(prepared.evaluate_plan(&plan), &plan, &self.settings);
        let speed = evaluation.max_speed;
        let r = self.settings.plan_clearance();
        let c = clearance(&plan, speed, self.neighbours, self.obstacles, self.solids, self.window(), r);
        let later = if self.ground {
            ground_clearance(&plan, speed, self.t + self.window, plan.t_end(), r)
        } else {
            f64::INFINITY
        };
        let evaluation = Evaluation {
            min_neighbour_distance: c.neighbour,
            min_obstacle_distance: c.obstacle.min(later),
            ..evaluation
        };
        Candidate { plan, speed, evaluation, shape, reaches_goal, source }
    }

    /// The neighbour or body a plan comes closest to.
    fn closest(&self, plan: &Plan, speed: f64) -> Option<Party> {
        clearance(plan, speed, self.neighbours, &[], &[], self.window(), self.settings.plan_clearance()).closest
    }
}

/// Braking-and-hold plans from (p0, v0) at t: to rest straight ahead, or stepping 2 m or 4 m to
/// either side, or 2 m up or down, each slow enough to stay within the limits.
fn braking_plans(t: f64, p0: DVec3, v0: DVec3, s: &Settings) -> Vec<Plan> {
    let speed = v0.length();
    let ahead = if speed > 1e-6 { v0 / speed } else { DVec3::X };
    let side = DVec3::new(-ahead.y, ahead.x, 0.0).normalize_or(DVec3::Y);
    let up = DVec3::new(0.0, 0.0, -1.0);
    let offsets = [DVec3::ZERO, side * 2.0, -side * 2.0, up * 2.0, -up * 2.0, side * 4.0, -side * 4.0];
    let mut out = Vec::new();
    for off in offsets {
        // At least 1.5 s, and slow enough for a uniform braking at half of a_max; the stop half of
        // `v0 duration` ahead (uniform braking) or, failing that, a third: at a half tau-G first
        // speeds up (for k < 0.29), past v_max from within 4 % of it.
        let duration = (2.0 * speed / s.a_max).max(1.5) + off.length() / s.v_max.max(1e-6);
        'found: for ahead in [0.5, 1.0 / 3.0] {
            let mut duration = duration;
            for _ in 0..4 {
                if let Some(plan) = braking(t, p0, v0, p0 + v0 * (ahead * duration) + off, duration, s)
                    && plan.within_limits(s, 1e-12)
                {
                    out.push(plan);
                    break 'found;
                }
                duration *= 2.0;
            }
        }
    }
    out
}

/// One tau-G segment from (p0, v0) to rest at `stop` in `duration` s, the couplings in the middle
/// of each axis's valid range.
fn braking(t: f64, p0: DVec3, v0: DVec3, stop: DVec3, duration: f64, s: &Settings) -> Option<Plan> {
    let mut k = [0.0; 3];
    for a in 0..3 {
        let (lo, hi) = k_range(p0[a], v0[a], stop[a], 0.0, duration, s)?;
        k[a] = 0.5 * (lo + hi);
    }
    let seg = Trajectory::new(TrajectoryParams {
        t_start: t,
        duration,
        p0: p0.to_array(),
        v0: v0.to_array(),
        p_goal: stop.to_array(),
        v_goal: [0.0; 3],
        k,
    })
    .ok()?;
    Some(Plan::single(seg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::SolverKind;
    use crate::rng::Rng;

    /// The last resort is never empty: from any speed up to v_max, in any direction, braking
    /// straight ahead to rest stays within the limits.
    #[test]
    fn braking_straight_ahead_is_within_the_limits_from_any_speed() {
        let s = Settings::paper(SolverKind::Sqp);
        let mut rng = Rng::new(7);
        for i in 0..2000 {
            let dir =
                DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-0.5, 0.5)).normalize_or(DVec3::X);
            let speed = if i % 4 == 0 { s.v_max } else { rng.range(0.0, s.v_max) };
            let (p0, v0) = (DVec3::new(0.0, 0.0, -20.0), dir * speed);
            let plans = braking_plans(3.0, p0, v0, &s);
            let ahead = plans.first().map(|pl| (pl.state(pl.t_end()).p - p0).cross(dir).length());
            assert!(ahead.is_some_and(|off| off < 1e-6), "not straight ahead from v0 = {v0:?}: {ahead:?}");
            for pl in &plans {
                assert!(pl.within_limits(&s, 1e-12), "v0 = {v0:?}");
                assert!(pl.state(pl.t_end()).v.length() < 1e-9);
            }
        }
    }
}
