//! The mission config as written in TOML: every section, its defaults, and unknown keys rejected.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use vehicle::{Gains, QuadParams};

use crate::building::BuildingSpec;
use crate::path::PathSpec;

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionConfig {
    pub mission: MissionSection,
    #[serde(default)]
    pub params: Params,
    #[serde(default)]
    pub planner: PlannerConfig,
    #[serde(default)]
    pub physics: Physics,
    #[serde(default)]
    pub disturbance: Disturbance,
    #[serde(default)]
    pub comm: Comm,
    #[serde(default)]
    pub sensor: Sensor,
    #[serde(default)]
    pub vehicle: QuadParams,
    #[serde(default)]
    pub controller: Gains,
    #[serde(default, rename = "building")]
    pub buildings: Vec<BuildingSpec>,
    pub leader: Option<PathSpec>,
    #[serde(default, rename = "target")]
    pub targets: Vec<TargetSpec>,
    #[serde(default, rename = "intruder")]
    pub intruders: Vec<IntruderSpec>,
    #[serde(default, rename = "formation")]
    pub formations: Vec<FormationSpec>,
    pub formation_schedule: Option<ScheduleSpec>,
    #[serde(rename = "uav")]
    pub uavs: Vec<UavSpec>,
}

impl MissionConfig {
    /// Every setting as (path, value as TOML text), sorted by path: a section's fields one
    /// by one (`params.v_max`), a list or a single value whole (`uav`, `leader`). What a program
    /// hashes to tell whether another flies the same mission, and where the two differ.
    pub fn settings(&self) -> Vec<(String, String)> {
        let Ok(toml::Value::Table(top)) = toml::Value::try_from(self) else {
            // Every field serializes (plain data, finite or not); a failure would lose nothing
            // but the detail of where two missions differ.
            return vec![("mission".into(), format!("{self:?}"))];
        };
        let mut out = Vec::new();
        for (section, value) in top {
            match value {
                toml::Value::Table(fields) => {
                    out.extend(fields.into_iter().map(|(k, v)| (format!("{section}.{k}"), v.to_string())))
                }
                other => out.push((section, other.to_string())),
            }
        }
        out
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionSection {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Seed for every random choice (PSO, tie-breaks); a run is reproducible from config and seed.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// When the mission ends, s; default: the last task's end plus 5 s.
    pub end_time: Option<f64>,
}

fn default_seed() -> u64 {
    1
}

/// The paper's common parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Radius of the protected airspace zone (PAZ), m.
    pub r_safe: f64,
    /// Distances below this are collisions, m.
    pub r_collision: f64,
    /// Communication range, m.
    pub r_comm: f64,
    /// Distance-sensor range, m.
    pub r_view: f64,
    /// Speed limit, m/s.
    pub v_max: f64,
    /// Acceleration limit, m/s² (the vehicle's thrust-to-weight ratio of 1.35 bounds it).
    pub a_max: f64,
    /// DRHO sampling time, s.
    pub ts: f64,
    /// Routes stay below this altitude, m (airspace above it is closed); none by default.
    pub ceiling: Option<f64>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            r_safe: 1.5,
            r_collision: 1.0,
            r_comm: 40.0,
            r_view: 15.0,
            v_max: 6.0,
            a_max: 3.0,
            ts: 0.5,
            ceiling: None,
        }
    }
}

/// Which optimizer solves the local problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    Sqp,
    Pso,
}

impl std::fmt::Display for Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Solver::Sqp => "sqp",
            Solver::Pso => "pso",
        })
    }
}

/// The local problem's settings (MATH.md section 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    pub solver: Solver,
    pub tolerance: f64,
    pub max_iterations: u32,
    pub particles: u32,
    pub k_min: f64,
    pub k_max: f64,
    /// Conflict look-ahead window, s.
    pub look_ahead: f64,
    /// Removed: the conflict alarm runs at every sensing instant (`physics.sense_rate`). Read
    /// only so that a config still setting it is told so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub conflict_period: Option<f64>,
    /// Sampling step of the cost integrals, s.
    pub sample_dt: f64,
    /// Replan when the vehicle is farther than this from its plan, m.
    pub tracking_error_bound: f64,
    /// Plans keep this much more than r_safe between each other and from obstacles, so that the
    /// vehicles' tracking errors stay outside the PAZ, m.
    pub separation_margin: f64,
    /// Moving targets are predicted this far ahead, s.
    pub target_horizon: f64,
    /// Plan with the building map as well as the sensed points (false: sensing only, as the paper).
    pub use_map: bool,
    /// A sensed body that is no heard neighbour is predicted at constant velocity with a radius
    /// growing this fast, m/s (how far it may stray from that), for at most `body_horizon` s
    /// ahead; and for `body_memory` s out of sight.
    pub body_growth: f64,
    pub body_horizon: f64,
    pub body_memory: f64,
    /// With sensing only, how many sensed obstacle points each UAV remembers (one per 0.5 m voxel,
    /// the oldest forgotten first); 0 plans with the latest scan alone. With the map it plans with
    /// the latest scan.
    pub memory: usize,
    /// A UAV whose plan misses its goal and that comes no nearer it (by a metre) for this long
    /// is reported stuck, s (`missed_arrivals`' reason `stuck`).
    pub stuck_after: f64,
    /// The longest a neighbour's plan may take to reach this UAV, s: a new plan waits this long
    /// (in whole sampling periods) before it is flown, and two plans made within it of each other
    /// were each made without the other (the delay check, MATH.md's DRHO notes). Default: the
    /// simulated radio's (`Comm::delay_bound`); set it for a real one.
    pub delay_bound: Option<f64>,
    pub weights: Weights,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            solver: Solver::Sqp,
            tolerance: 1e-3,
            max_iterations: 100,
            particles: 10,
            k_min: 0.05,
            k_max: 0.40,
            look_ahead: 8.0,
            conflict_period: None,
            sample_dt: 0.1,
            tracking_error_bound: 0.5,
            separation_margin: 0.1,
            target_horizon: 2.0,
            use_map: true,
            memory: 4000,
            stuck_after: 20.0,
            delay_bound: None,
            body_growth: 0.5,
            body_horizon: 3.0,
            body_memory: 2.0,
            weights: Weights::default(),
        }
    }
}

/// Weights of the cost terms of eq. 19.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Weights {
    pub length: f64,
    pub neighbours: f64,
    pub obstacles: f64,
    pub limits: f64,
    /// The acceleration steps a plan asks at its start (beyond 1 m/s² from what is flown) and
    /// into its segments' ends (beyond 0.3 m/s²): the vehicle's tracking error grows with them.
    /// 0 (the default): not counted; 10 halves the tracking errors of the sweep in BENCHMARKS.md
    /// ("Acceleration steps weighed"), at the cost it records.
    pub steps: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights { length: 1.0, neighbours: 50.0, obstacles: 50.0, limits: 10.0, steps: 0.0 }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Physics {
    /// Integration (and flight-control) step, s.
    pub step: f64,
    /// How often the world tells each UAV what it senses, Hz.
    pub sense_rate: f64,
}

impl Default for Physics {
    fn default() -> Self {
        Physics { step: 1e-3, sense_rate: 10.0 }
    }
}

/// Wind, sensor noise and model error, seeded by the mission's seed; all zero (the default) is
/// the ideal world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Disturbance {
    /// Mean wind, NED, m/s.
    pub wind_mean: [f64; 3],
    /// Gusts: an Ornstein-Uhlenbeck process per axis and per UAV with this standard deviation,
    /// m/s.
    pub gust_std: f64,
    /// The gusts' correlation time, s.
    pub gust_time: f64,
    /// Noise on the sensed own position and on the sensed bodies' positions, m (1 sigma).
    pub position_noise_std: f64,
    /// Noise on the sensed own velocity and on the sensed bodies' velocities, m/s.
    pub velocity_noise_std: f64,
    /// Noise on each obstacle point of the distance sensor, m.
    pub obstacle_noise_std: f64,
    /// The flight controller's mass is the vehicle's times 1 + this.
    pub mass_error: f64,
    /// The flight controller's inertia is the vehicle's times 1 + this.
    pub inertia_error: f64,
}

impl Default for Disturbance {
    fn default() -> Self {
        Disturbance {
            wind_mean: [0.0; 3],
            gust_std: 0.0,
            gust_time: 2.0,
            position_noise_std: 0.0,
            velocity_noise_std: 0.0,
            obstacle_noise_std: 0.0,
            mass_error: 0.0,
            inertia_error: 0.0,
        }
    }
}

/// What each UAV's sensor can see: the distance sensor's ring of rays and the body detector,
/// both limited to R_view and to the line of sight. Seeded by the mission's seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensor {
    /// Rays of the distance sensor's horizontal ring, evenly spread.
    pub rays: u32,
    /// Horizontal field of view, degrees, centred on the direction of flight (north while the
    /// UAV is nearly still): a ray, a building's nearest point or a body outside it is not seen.
    /// 360 sees all round.
    pub fov_deg: f64,
    /// The chance that one return (a ray's point, a building's nearest point, a body) is missed
    /// at a sensing instant, drawn independently for each.
    pub miss: f64,
}

impl Default for Sensor {
    fn default() -> Self {
        Sensor { rays: 36, fov_deg: 360.0, miss: 0.0 }
    }
}

/// The radio between the UAVs, seeded by the mission's seed: which broadcasts arrive, and when.
/// The default is the ideal channel: every broadcast reaches every UAV within `range` at the
/// next sensing instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Comm {
    /// Probability that one broadcast does not reach one receiver (the long-run fraction with
    /// bursts), in [0, 1).
    pub loss: f64,
    /// Fixed delay, s (rounded to whole physics steps; a broadcast is heard at the first sensing
    /// instant after it arrives).
    pub delay: f64,
    /// Extra delay drawn uniformly in [0, jitter] per broadcast and receiver, s.
    pub jitter: f64,
    /// Mean length of a run of losses on one link, in broadcasts (a two-state Gilbert-Elliott
    /// channel); none: every loss is independent.
    pub burst: Option<f64>,
    /// Radio range on the UAVs' true positions, m; default: `params.r_comm`.
    pub range: Option<f64>,
    /// Whether the radio hands a sender's latest plan to every UAV coming into its range, judged
    /// on the true positions: an oracle no real radio has, which lets a plan go out only when it
    /// changes. Without it (the default) every UAV sends its plan in force again at every
    /// sampling instant, so that a newcomer hears it within one, and a neighbour unheard for
    /// `neighbour_timeout` is forgotten.
    pub hand_over: bool,
}

impl Default for Comm {
    fn default() -> Self {
        Comm { loss: 0.0, delay: 0.0, jitter: 0.0, burst: None, range: None, hand_over: false }
    }
}

/// A `[comm]` value out of bounds: the field (as in the file, and the CLI flag's name) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {why}")]
pub struct CommError {
    pub field: &'static str,
    pub why: String,
}

impl Comm {
    /// The radio's range, m: `range` if given, else the mission's `r_comm`.
    pub fn range_or(&self, r_comm: f64) -> f64 {
        self.range.unwrap_or(r_comm)
    }

    /// The longest a broadcast takes on this radio, s: delay + jitter.
    pub fn longest_delay(&self) -> f64 {
        self.delay + self.jitter
    }

    /// The delay bound the planners assume on this radio unless told otherwise, s: the longest
    /// delay, and on a lossy radio one sensing period `tick` more for each broadcast of a mean
    /// run of losses (a plan waiting to fly goes out at every tick: a lost one arrives a tick
    /// later). On swaps of 60 UAVs at 30 % loss in runs of 3, the bare delay let plans cross
    /// unseen (BENCHMARKS.md, "The delay check").
    pub fn delay_bound(&self, tick: f64) -> f64 {
        let runs = if self.loss > 0.0 { self.burst.unwrap_or(1.0).ceil() } else { 0.0 };
        self.longest_delay() + runs * tick
    }

    /// Whether this is the ideal channel (no loss, no delay).
    pub fn is_ideal(&self) -> bool {
        self.loss == 0.0 && self.delay == 0.0 && self.jitter == 0.0
    }

    /// Every value within its bounds (the config and the CLI flags are checked alike).
    pub fn check(&self) -> Result<(), CommError> {
        let bad = |field, why: String| Err(CommError { field, why });
        if !(self.loss >= 0.0 && self.loss < 1.0) {
            return bad("loss", format!("{}: must lie in [0, 1) (1 would silence the radio)", self.loss));
        }
        for (field, v) in [("delay", self.delay), ("jitter", self.jitter)] {
            if !(0.0..=60.0).contains(&v) {
                return bad(field, format!("{v}: must lie in [0, 60] s"));
            }
        }
        if let Some(b) = self.burst {
            let least = (self.loss / (1.0 - self.loss)).max(1.0);
            if !(b.is_finite() && b >= least) {
                return bad(
                    "burst",
                    format!(
                        "{b}: a mean run of losses is at least 1 broadcast, and at least {least:.3} for loss = {}",
                        self.loss
                    ),
                );
            }
        }
        if let Some(r) = self.range
            && !(r > 0.0 && r.is_finite())
        {
            return bad("range", format!("{r}: must be positive"));
        }
        Ok(())
    }
}

impl Disturbance {
    /// Whether anything departs from the ideal world.
    pub fn is_calm(&self) -> bool {
        *self == Disturbance { gust_time: self.gust_time, ..Disturbance::default() }
    }
}

/// A named moving target with its own path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub id: String,
    pub path: PathSpec,
}

/// A body that moves through the mission without taking part in it: exactly one of `path`,
/// `waypoint` or `random_walk` says how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntruderSpec {
    pub id: String,
    /// The body's radius, m: UAVs keep R_safe from its surface.
    pub radius: f64,
    pub path: Option<PathSpec>,
    #[serde(default, rename = "waypoint")]
    pub waypoints: Vec<TimedPointSpec>,
    pub random_walk: Option<RandomWalkSpec>,
}

/// Be at `position` at absolute time `time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimedPointSpec {
    pub position: [f64; 3],
    pub time: f64,
}

/// A seeded random walk at constant speed and altitude inside the box [`min`, `max`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomWalkSpec {
    pub start: [f64; 3],
    #[serde(default)]
    pub heading_deg: f64,
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// m/s.
    pub speed: f64,
    /// The most the heading turns, degrees per second.
    pub turn_rate_deg: f64,
    #[serde(default)]
    pub seed: u64,
}

/// A formation: each UAV's slot as an offset (forward, right, down) from the leader, in its heading frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationSpec {
    pub name: String,
    /// Keyed by UAV id.
    pub slots: BTreeMap<String, [f64; 3]>,
}

/// Which formation is flown when.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleSpec {
    pub initial: String,
    #[serde(default, rename = "change")]
    pub changes: Vec<ChangeSpec>,
}

/// A change of formation, blended smoothly from `start` to `end`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChangeSpec {
    pub to: String,
    pub start: f64,
    pub end: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavSpec {
    /// A positive integer, the `agent --id`.
    pub id: u32,
    /// Start position, hovering, m.
    pub start: [f64; 3],
    #[serde(rename = "task")]
    pub tasks: Vec<TaskSpec>,
}

/// One task of a UAV's sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TaskSpec {
    /// Be at `position` with `velocity` at absolute time `time`.
    Waypoint { position: [f64; 3], velocity: [f64; 3], time: f64 },
    /// Reach this UAV's formation slot exactly at `arrive`, then keep it until `until` (default: the leader's end).
    Formation { arrive: f64, until: Option<f64> },
    /// Reach the moving `target` (plus `offset` in its heading frame) at `arrive`, then follow it until `until`.
    Follow {
        target: String,
        #[serde(default)]
        offset: [f64; 3],
        arrive: f64,
        until: Option<f64>,
    },
}
