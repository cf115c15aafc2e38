//! One point of a scale curve: a generated mission flown with N UAVs, in process or as processes
//! (`launcher scale` writes them to `scale.json` and reads them back for the figure).

use serde::{Deserialize, Serialize};

use crate::metrics::{Metrics, RunMode};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScalePoint {
    pub uavs: usize,
    pub mode: RunMode,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    pub solve_median_ms: f64,
    pub solve_p99_ms: f64,
    /// Broadcasts taken per agent over the run.
    pub heard_per_agent: f64,
    pub sent_per_agent: f64,
    /// As processes: broadcasts taken off the cell keys per agent (what the subscriptions brought,
    /// of which the radio let through `heard_per_agent`).
    #[serde(default)]
    pub on_cell_keys_per_agent: Option<f64>,
    /// As processes: world-sim's start to every agent ready, s.
    #[serde(default)]
    pub startup_s: Option<f64>,
    /// The peak resident memory of the launcher (in process) or world-sim (as processes), MB.
    #[serde(default)]
    pub world_peak_rss_mb: Option<f64>,
    /// As processes: the largest agent's peak resident memory, MB.
    #[serde(default)]
    pub agent_peak_rss_mb: Option<f64>,
    pub collisions: u32,
    pub min_separation_m: Option<f64>,
    /// The worst error at any 4D arrival.
    pub max_arrival_error_m: f64,
    pub max_arrival_error_mps: f64,
}

impl ScalePoint {
    pub fn new(m: &Metrics) -> ScalePoint {
        let n = m.uavs.max(1) as f64;
        let c = &m.collisions;
        let worst = |f: fn(&crate::ArrivalMetric) -> f64| m.arrivals.iter().map(f).fold(0.0, f64::max);
        ScalePoint {
            uavs: m.uavs,
            mode: m.mode,
            sim_time_s: m.sim_time_s,
            wall_time_s: m.wall_time_s,
            real_time_factor: if m.wall_time_s > 0.0 { m.sim_time_s / m.wall_time_s } else { 0.0 },
            solve_median_ms: m.local_solve_ms.median,
            solve_p99_ms: m.local_solve_ms.p99,
            heard_per_agent: m.messages.received as f64 / n,
            sent_per_agent: m.messages.sent as f64 / n,
            on_cell_keys_per_agent: (!m.agents.is_empty())
                .then(|| m.agents.iter().map(|a| a.keys.received).sum::<u64>() as f64 / m.agents.len() as f64),
            startup_s: m.startup_s,
            world_peak_rss_mb: m.world_peak_rss_mb,
            agent_peak_rss_mb: m.agent_memory().map(|a| a.largest_mb),
            collisions: c.uav_uav + c.uav_obstacle + c.uav_ground + c.uav_intruder,
            min_separation_m: m.min_separation_m,
            max_arrival_error_m: worst(|a| a.max_position_error_m),
            max_arrival_error_mps: worst(|a| a.max_velocity_error_mps),
        }
    }
}
