//! What a run is asked to do, and everything it returns.

use brain::SolveSample;
use planner::{PlannerKind, SolverKind};
use results::Metrics;

use crate::record::Recorder;

/// How to run a mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Which planner every UAV runs.
    pub planner: PlannerKind,
    /// How many UAVs fly: the first N of the mission.
    pub uavs: usize,
    /// Override the config's solver (tau-G only).
    pub solver: Option<SolverKind>,
    /// Override the config's seed.
    pub seed: Option<u64>,
    /// Stop early at this simulated time (default: the mission's end).
    pub until: Option<f64>,
    /// One UAV's agent dies at a time (in process, as a killed agent process does): its vehicle
    /// holds where it is, its radio is silent, the others see only its body.
    pub fail: Option<AgentFailure>,
    /// Keep every local problem tau-G poses (`RunResult::problems`), to solve them again.
    pub record_problems: bool,
}

/// A UAV (its mission id) whose agent is gone from `at` s on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentFailure {
    pub uav: u32,
    pub at: f64,
}

impl RunOptions {
    /// The first `uavs` UAVs with `planner`, the config's solver and seed, to the mission's end.
    pub fn new(planner: PlannerKind, uavs: usize) -> RunOptions {
        RunOptions { planner, uavs, solver: None, seed: None, until: None, fail: None, record_problems: false }
    }
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub metrics: Metrics,
    pub recorder: Recorder,
    /// Every local problem solved, in order.
    pub solves: Vec<SolveSample>,
    /// With `RunOptions::record_problems`: every local problem as posed, in order.
    pub problems: Vec<planner::RecordedProblem>,
}
