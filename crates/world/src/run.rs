//! What a run is asked to do, and everything it returns.

use brain::SolveSample;
use planner::{PlannerKind, SolverKind};
use results::scene::{Frame, SceneMap};
use results::{Metrics, Progress};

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

/// Who follows a run as it goes: the progress bar, a recording, a live view.
pub trait Watch {
    /// About every simulated second.
    fn progress(&mut self, _progress: &Progress) {}
    /// Whether it takes the scene: then `map` hears once, `frame` at every sensing instant.
    fn wants_frames(&self) -> bool {
        false
    }
    fn map(&mut self, _map: SceneMap) {}
    fn frame(&mut self, _frame: Frame) {}
    /// After every sensing instant, at simulated time `t` (a paced run waits here).
    fn instant(&mut self, _t: f64) {}
}

/// A progress callback is a watch that takes no frames.
impl<F: FnMut(&Progress)> Watch for F {
    fn progress(&mut self, progress: &Progress) {
        self(progress)
    }
}
