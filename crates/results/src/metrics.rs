//! The `metrics.json` schema: everything the project reports about one run.

use std::fmt;

use brain::Messages;
use planner::{Party, PlannerKind, SolverKind, UnmetReason};
use scenario::{LegKind, TaskKind};
use serde::{Deserialize, Serialize};

/// Bumped whenever a field of [`Metrics`] changes name, type or meaning. Version 19 added whether
/// the radio hands plans over (`setup.radio.hand_over`). Version 18 added what the
/// delay check did (`delay_check`). Version 14 added the
/// reason `stuck` and where each miss was said (`missed_arrivals[].said_at`). Version 13 added what
/// each agent did on the cell keys (`agents[].keys`). Version 12 added the
/// radio's hand-overs and gone notices (`radio.handed_over`, `radio.gone_notices`). Version 9 added the
/// radio's counts (`radio`). Version 5 added the
/// planners' time on every tick (`planner_cpu`). Version 4 added the
/// intruders (`collisions.uav_intruder`, `min_intruder_*`, `replans_for_bodies`) and the agents
/// that failed (`failed_agents`). Version 3 added ground
/// contacts, the missed arrivals, the unresolved conflicts one by one and the infeasible solves;
/// version 2 typed the closest approaches (`min_separation_at`, `min_obstacle_at`) as objects,
/// `null` when there is nothing to measure; version 1 (no `schema_version` key) wrote them as
/// arrays.
pub const SCHEMA_VERSION: u32 = 19;

/// An arrival further than this from its goal position is missed, m.
pub const ARRIVAL_TOLERANCE_M: f64 = 0.01;
/// An arrival further than this from its goal velocity is missed, m/s.
pub const ARRIVAL_TOLERANCE_MPS: f64 = 0.01;

/// How the run's clock went.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockMode {
    /// As fast as possible, every instant waiting for every planner: reproducible bit for bit.
    Lockstep,
    /// Paced to the wall clock, `speed` times real time.
    RealTime { speed: f64 },
}

/// How the planners and the world talked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Transport {
    /// Plain calls in one process.
    InProcess,
    /// Zenoh over plain TCP.
    Tcp,
    /// Zenoh over mutual TLS (with `launcher certs`' access control).
    Tls,
}

/// Who flew the vehicles, and so who was the radio.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Vehicles {
    /// The world flew each vehicle on its planner's outcome and carried the broadcasts (its radio
    /// model on the true positions).
    #[default]
    Simulated,
    /// Each agent flew its vehicle through PX4 offboard setpoints over MAVLink, and the agents
    /// heard each other over Zenoh alone (world-sim only simulated the vehicles).
    Mavlink,
}

/// How a run was flown, beyond the mission and the planner: the clock, the transport, the
/// radio's channel model (the config's `[comm]` with the command line's overrides), the vehicles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSetup {
    pub clock: ClockMode,
    pub transport: Transport,
    pub radio: scenario::Comm,
    #[serde(default)]
    pub vehicles: Vehicles,
}

impl fmt::Display for RunSetup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.clock {
            ClockMode::Lockstep => f.write_str("lockstep")?,
            ClockMode::RealTime { speed } => write!(f, "real time at {speed}x")?,
        }
        f.write_str(match self.transport {
            Transport::InProcess => ", in one process",
            Transport::Tcp => ", over Zenoh in plain TCP",
            Transport::Tls => ", over Zenoh in mutual TLS",
        })?;
        let r = &self.radio;
        if self.vehicles == Vehicles::Mavlink {
            return f.write_str("; vehicles flown over MAVLink, the agents' radio over Zenoh");
        }
        if r.loss == 0.0 && r.delay == 0.0 && r.jitter == 0.0 {
            f.write_str("; radio lossless and instant")?;
        } else {
            write!(f, "; radio loss {}", r.loss)?;
            if let Some(b) = r.burst {
                write!(f, " in bursts of {b}")?;
            }
            write!(f, ", delay {} s + up to {} s jitter", r.delay, r.jitter)?;
        }
        if let Some(range) = r.range {
            write!(f, ", range {range} m")?;
        }
        if r.hand_over {
            f.write_str(", plans handed over to newcomers")?;
        }
        Ok(())
    }
}

/// Where the run's planners ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunMode {
    /// The world and every planner in one process, wired with plain calls.
    InProcess,
    /// world-sim and one agent process per UAV over Zenoh.
    MultiProcess,
}

impl RunMode {
    pub fn as_str(self) -> &'static str {
        match self {
            RunMode::InProcess => "in-process",
            RunMode::MultiProcess => "multi-process",
        }
    }
}

impl fmt::Display for RunMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.as_str())
    }
}

/// Which optimizer solved the local problems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Optimizer {
    /// tau-G's local problem by SQP (SLSQP).
    Sqp,
    /// tau-G's local problem by particle swarm optimization.
    Pso,
    /// DMPC's QP by Clarabel's interior-point method.
    ClarabelQp,
}

impl Optimizer {
    pub fn as_str(self) -> &'static str {
        match self {
            Optimizer::Sqp => "sqp",
            Optimizer::Pso => "pso",
            Optimizer::ClarabelQp => "clarabel-qp",
        }
    }
}

impl From<SolverKind> for Optimizer {
    fn from(s: SolverKind) -> Self {
        match s {
            SolverKind::Sqp => Optimizer::Sqp,
            SolverKind::Pso => Optimizer::Pso,
        }
    }
}

impl fmt::Display for Optimizer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.as_str())
    }
}

/// Encounters closer than `r_collision`, each counted once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Collisions {
    pub uav_uav: u32,
    /// With buildings.
    pub uav_obstacle: u32,
    /// Lower than r_collision above the ground.
    pub uav_ground: u32,
    /// Closer than r_collision to an intruder's surface.
    pub uav_intruder: u32,
}

impl Collisions {
    pub fn total(&self) -> u32 {
        self.uav_uav + self.uav_obstacle + self.uav_ground + self.uav_intruder
    }
}

/// When and between which two UAVs the smallest separation happened.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairAt {
    pub t_s: f64,
    /// The two UAVs' ids; the first is "the most dangerous UAV" of the separation figure.
    pub uavs: [u32; 2],
}

/// When, which UAV and which building, for the closest approach to a building.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuildingAt {
    pub t_s: f64,
    pub uav: u32,
    pub building: String,
}

/// When, which UAV and which intruder, for the closest approach to an intruder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntruderAt {
    pub t_s: f64,
    pub uav: u32,
    pub intruder: String,
}

/// A UAV whose agent was gone from `t_s` on: its vehicle held there, its radio silent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FailedAgent {
    pub uav: u32,
    pub t_s: f64,
    /// When an agent restarted with the same id took over again, if one did.
    pub rejoined_s: Option<f64>,
}

impl FailedAgent {
    /// Whether UAV `uav`'s agent was gone at time `t`.
    pub fn absent(&self, uav: u32, t: f64) -> bool {
        self.uav == uav && self.t_s <= t && self.rejoined_s.is_none_or(|r| r > t)
    }
}

/// When and which UAV, for the lowest altitude flown.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UavAt {
    pub t_s: f64,
    pub uav: u32,
}

/// Why an arrival was missed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissReason {
    /// The planner yielded: a neighbour or an obstacle was in the way of every plan to the goal.
    InTheWay(Party),
    /// The goal was too far for v_max and a_max in the time left: it flew there late.
    Limits,
    /// No valid plan to the goal existed from the UAV's state.
    NoPlan,
    /// The planner does not plan arrival times (DMPC as in the paper).
    Untimed,
    /// The goal was a cost term the planner traded off against its others (the timed DMPC).
    Soft,
    /// The plan met the goal, the vehicle did not follow it closely enough.
    Tracking,
    /// Its agent was gone at the arrival (and had not rejoined): the vehicle held where it was.
    AgentFailed,
    /// It came no nearer its goal for `planner.stuck_after` s while its plans missed it, held
    /// `by` what was in the way (None: no plan within the limits reached the goal).
    Stuck { by: Option<Party> },
}

impl From<UnmetReason> for MissReason {
    fn from(r: UnmetReason) -> Self {
        match r {
            UnmetReason::InTheWay(p) => MissReason::InTheWay(p),
            UnmetReason::Limits => MissReason::Limits,
            UnmetReason::NoPlan => MissReason::NoPlan,
            UnmetReason::Untimed => MissReason::Untimed,
            UnmetReason::Soft => MissReason::Soft,
            UnmetReason::Stuck { by } => MissReason::Stuck { by },
        }
    }
}

impl fmt::Display for MissReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MissReason::InTheWay(Party::Neighbour(id)) => write!(f, "U{id} was in the way"),
            MissReason::InTheWay(Party::Obstacle) => f.write_str("an obstacle was in the way"),
            MissReason::InTheWay(Party::Body) => f.write_str("a body that does not talk was in the way"),
            MissReason::Limits => f.write_str("too far for v_max and a_max in the time left"),
            MissReason::NoPlan => f.write_str("no valid plan from its state"),
            MissReason::Untimed => f.write_str("the planner does not plan arrival times"),
            MissReason::Soft => f.write_str("the planner traded the goal off against its other costs"),
            MissReason::Tracking => f.write_str("the vehicle did not follow its plan"),
            MissReason::AgentFailed => f.write_str("its agent was gone"),
            MissReason::Stuck { by: Some(Party::Neighbour(id)) } => write!(f, "stuck, U{id} in the way"),
            MissReason::Stuck { by: Some(Party::Obstacle) } => f.write_str("stuck, an obstacle in the way"),
            MissReason::Stuck { by: Some(Party::Body) } => f.write_str("stuck, a body in the way"),
            MissReason::Stuck { by: None } => f.write_str("stuck, no plan reached the goal"),
        }
    }
}

/// One UAV's arrival further than [`ARRIVAL_TOLERANCE_M`] or [`ARRIVAL_TOLERANCE_MPS`] from its goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissedArrival {
    pub uav: u32,
    /// 1-based task number.
    pub task: usize,
    pub time_s: f64,
    pub position_error_m: f64,
    pub velocity_error_mps: f64,
    pub reason: MissReason,
    /// Where the UAV was when the planner said it would miss (NED, m; none for `tracking` and
    /// `agent_failed`): for `stuck`, where it got no nearer.
    pub said_at: Option<[f64; 3]>,
}

/// A conflict no plan within the limits avoided.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UnresolvedConflict {
    /// When the UAV planned.
    pub t_s: f64,
    pub uav: u32,
    pub with: Party,
    /// When the plan it flew was predicted to come closest, and the certified distance then.
    pub predicted_at_s: f64,
    pub distance_m: f64,
}

/// Local problems whose best candidate was not feasible, by what it broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Infeasible {
    pub total: u64,
    pub neighbours: u64,
    pub obstacles: u64,
    pub speed: u64,
    pub acceleration: u64,
    pub no_plan: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LocalSolve {
    pub infeasible: Infeasible,
}

/// Errors at one arrival time, over the UAVs that arrive then.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArrivalMetric {
    /// 1-based task number in the UAVs' task lists, and its kind.
    pub task: usize,
    pub kind: TaskKind,
    pub time_s: f64,
    pub uavs: Vec<u32>,
    pub mean_position_error_m: f64,
    pub max_position_error_m: f64,
    pub mean_velocity_error_mps: f64,
    pub max_velocity_error_mps: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FormationMetric {
    pub mean_position_error_m: f64,
    /// Divided by the formation's smallest slot spacing.
    pub mean_normalized_error: f64,
    /// 10 Hz samples of UAVs keeping a slot (0: the mission keeps no formation).
    pub samples: u64,
}

/// Eq. 19 over one leg of a tracking task (paper Fig. 12), summed over the UAVs that tracked it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LegCost {
    /// 1-based task number and 1-based leg of the path the task follows.
    pub task: usize,
    pub leg: usize,
    pub kind: LegKind,
    pub t0_s: f64,
    pub t1_s: f64,
    pub uavs: usize,
    pub cost: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cost {
    /// Eq. 19 on the flown tracks (weights of the config), summed over UAVs.
    pub total: f64,
    /// The same while keeping formation slots (the tracking tasks), the length normalized by the slot's own
    /// path: the sum of `tracking_legs`.
    pub tracking: f64,
    pub tracking_legs: Vec<LegCost>,
    /// Mean cost of the local problems' chosen plans.
    pub mean_local: f64,
}

/// The planners' time on every tick of every UAV (solving or not), by the thread CPU clock of
/// the process that ran them, ms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerCpu {
    /// All UAVs' ticks together, ms.
    pub total_ms: f64,
    /// Per UAV and simulated second, averaged over the UAVs, ms/s.
    pub ms_per_sim_s: f64,
    /// One tick of one UAV.
    pub tick_ms: SolveTimes,
    pub per_uav: Vec<UavCpu>,
}

/// One UAV's planner time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UavCpu {
    pub uav: u32,
    pub ticks: u64,
    pub total_ms: f64,
    pub ms_per_sim_s: f64,
    pub tick_median_ms: f64,
    pub tick_p99_ms: f64,
}

/// Wall time per local problem, ms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveTimes {
    pub count: u64,
    pub mean: f64,
    pub median: f64,
    pub p99: f64,
    pub max: f64,
}

impl SolveTimes {
    /// The time of all of them together, ms.
    pub fn total(&self) -> f64 {
        self.mean * self.count as f64
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UavMetric {
    pub uav: u32,
    pub replans: u64,
    pub flown_length_m: f64,
    pub max_speed_mps: f64,
    /// The farthest the vehicle was from the plan (or hold) it was flying, at the 10 Hz samples,
    /// m: its tracking error, which the plans' separation margin must cover.
    pub max_plan_deviation_m: f64,
}

/// The radio's fate of every broadcast, counted once per receiver it could reach.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadioCounts {
    /// Heard by a UAV within range.
    pub delivered: u64,
    /// Drawn lost on the way (the `[comm]` loss, in bursts or not).
    pub lost: u64,
    /// Beyond the radio's range, on the true positions at the sending instant.
    pub out_of_range: u64,
    /// Arrived after a newer broadcast of the same sender (jitter reorders): not heard, as any
    /// receiver would drop it.
    pub late: u64,
    /// Of the delivered and the lost: a sender's latest plan handed to a UAV coming into range.
    pub handed_over: u64,
    /// Told a UAV that another's agent is gone (not in `delivered`).
    pub gone_notices: u64,
}

/// What one agent did on the cell keys (`plan/<x>/<y>/<z>/<uav>`), as processes only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellKeys {
    /// Broadcasts it put on its cell's key.
    pub put: u64,
    /// Broadcasts taken off the cells it subscribed to (its own radio decides which it hears).
    pub received: u64,
    /// Broadcasts its `Sense`s named (what its radio heard of the puts).
    pub named: u64,
    /// Of the named: fetched from world-sim, as its subscriptions had not brought them.
    pub fetched: u64,
    /// Cell subscriptions declared, the first ones and those on moving.
    pub declared: u64,
}

impl std::ops::AddAssign for CellKeys {
    fn add_assign(&mut self, o: CellKeys) {
        self.put += o.put;
        self.received += o.received;
        self.named += o.named;
        self.fetched += o.fetched;
        self.declared += o.declared;
    }
}

/// One UAV's agent process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AgentEntry {
    pub uav: u32,
    pub pid: u32,
    /// Its peak resident memory, MB, as the launcher last read it while the agent ran (Linux's
    /// /proc); None where world-sim ran without the launcher or the system does not say.
    #[serde(default)]
    pub peak_rss_mb: Option<f64>,
    /// What it did on the cell keys, as its `Done`s reported it.
    #[serde(default)]
    pub keys: CellKeys,
}

/// Everything the project reports about one run (the `metrics.json` file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Metrics {
    pub schema_version: u32,
    pub planner: PlannerKind,
    pub solver: Optimizer,
    pub uavs: usize,
    /// The mission's name.
    pub config: String,
    pub mode: RunMode,
    /// The clock, the transport and the radio the run was flown with.
    pub setup: RunSetup,
    pub seed: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// As processes: from world-sim's start to every agent ready, s (not in `wall_time_s`);
    /// None in process.
    pub startup_s: Option<f64>,
    /// The peak resident memory of the process that ran the world (the launcher in process,
    /// world-sim as processes), MB; None where the system does not say (Linux's /proc does).
    pub world_peak_rss_mb: Option<f64>,
    pub collisions: Collisions,
    /// None with a single UAV.
    pub min_separation_m: Option<f64>,
    pub min_separation_at: Option<PairAt>,
    /// None without buildings.
    pub min_obstacle_distance_m: Option<f64>,
    pub min_obstacle_at: Option<BuildingAt>,
    /// The closest approach to an intruder's surface, and where; None without intruders.
    pub min_intruder_distance_m: Option<f64>,
    pub min_intruder_at: Option<IntruderAt>,
    /// The lowest altitude flown, m.
    pub min_altitude_m: f64,
    pub min_altitude_at: Option<UavAt>,
    pub arrivals: Vec<ArrivalMetric>,
    /// Every UAV's arrival that missed its goal, with why.
    pub missed_arrivals: Vec<MissedArrival>,
    pub formation: FormationMetric,
    pub replans_per_uav_mean: f64,
    /// Replans a conflict with a sensed body (an intruder, a silent UAV) caused, over all UAVs.
    pub replans_for_bodies: u64,
    pub unresolved_conflicts: u64,
    /// Each of them.
    pub unresolved: Vec<UnresolvedConflict>,
    /// Agents that died during the run, in UAV order.
    pub failed_agents: Vec<FailedAgent>,
    pub cost: Cost,
    pub local_solve_ms: SolveTimes,
    pub local_solve_evaluations_mean: f64,
    /// Everything either planner did on every tick, not only its solves.
    pub planner_cpu: PlannerCpu,
    pub local_solve: LocalSolve,
    pub messages: Messages,
    /// What tau-G's delay check did: new plans that waited out the radio's delay before they
    /// were flown, and those dropped (all zero on the ideal radio, and for the DMPC).
    #[serde(default)]
    pub delay_check: planner::DelayCheck,
    /// What the radio between the UAVs did with their broadcasts (the `[comm]` channel model).
    pub radio: RadioCounts,
    pub per_uav: Vec<UavMetric>,
    /// The agent processes (empty in process).
    pub agents: Vec<AgentEntry>,
    /// Each vehicle's MAVLink link, as the simulated vehicle saw it (empty unless flown over MAVLink).
    #[serde(default)]
    pub links: Vec<LinkStats>,
}

/// One vehicle's offboard link over a run flown over MAVLink, as its simulated autopilot saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkStats {
    pub uav: u32,
    /// Offboard setpoints received over the mission (from t = 0 on).
    pub setpoints: u64,
    /// Their rate, per second of mission.
    pub rate_hz: f64,
    /// The gaps between two setpoints: median, 99th percentile, largest, ms.
    pub gap_median_ms: f64,
    pub gap_p99_ms: f64,
    pub gap_max_ms: f64,
    /// When the vehicle went into OFFBOARD and armed, mission time, s (None: it never did).
    pub offboard_at_s: Option<f64>,
    /// How many times the offboard stream stopped for `COM_OF_LOSS_T` and the vehicle held.
    pub offboard_lost: u32,
}

/// The agents' peak resident memory over a run, MB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentMemory {
    pub median_mb: f64,
    pub largest_mb: f64,
}

impl Metrics {
    /// The agents' peak memory, where the launcher reported it for any.
    pub fn agent_memory(&self) -> Option<AgentMemory> {
        let mut mb: Vec<f64> = self.agents.iter().filter_map(|a| a.peak_rss_mb).collect();
        mb.sort_by(f64::total_cmp);
        let largest = *mb.last()?;
        Some(AgentMemory { median_mb: mb[mb.len() / 2], largest_mb: largest })
    }

    /// The UAVs' ids, in the order of every track sample.
    pub fn ids(&self) -> Vec<u32> {
        self.per_uav.iter().map(|u| u.uav).collect()
    }

    /// Whether the run ended without any collision.
    pub fn safe(&self) -> bool {
        self.collisions.total() == 0
    }

    /// The worst position error over every arrival, m; None without arrivals.
    pub fn worst_arrival_position_m(&self) -> Option<f64> {
        self.arrivals.iter().map(|a| a.max_position_error_m).reduce(f64::max)
    }

    /// The worst velocity error over every arrival, m/s; None without arrivals.
    pub fn worst_arrival_velocity_mps(&self) -> Option<f64> {
        self.arrivals.iter().map(|a| a.max_velocity_error_mps).reduce(f64::max)
    }
}
