//! The in-process runners: the world and one planner per UAV wired with plain calls, in simulated
//! time, on the lockstep schedule of `lockstep.rs`.

use planner::SolverKind;
use scenario::Mission;

use crate::brain::{Brain, Broadcast, PlannerKind};
use crate::lockstep::Lockstep;
use crate::metrics::{Metrics, SolveSample};
use crate::record::Recorder;
use crate::world::WorldError;

/// Wall-clock time supplied by the program (libraries read no clocks), in seconds.
pub trait Clock {
    fn now(&self) -> f64;
}

/// A clock that never moves: for tests that need no timings.
pub struct NoClock;

impl Clock for NoClock {
    fn now(&self) -> f64 {
        0.0
    }
}

/// How to run a mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    pub uavs: usize,
    pub solver: Option<SolverKind>,
    pub seed: Option<u64>,
    /// Stop early at this simulated time (default: the mission's end).
    pub until: Option<f64>,
}

/// Progress reported about once per simulated second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub t: f64,
    pub end: f64,
    pub replans: u64,
    pub min_separation: f64,
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub metrics: Metrics,
    pub recorder: Recorder,
    /// Every local problem solved, in order.
    pub solves: Vec<SolveSample>,
}

/// Flies `mission` in this process with tau-G DRHO.
pub fn run(
    mission: Mission,
    opts: RunOptions,
    clock: &dyn Clock,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunResult, WorldError> {
    run_planner(PlannerKind::TauG, mission, opts, clock, progress)
}

/// Flies `mission` in this process with the given planner.
pub fn run_planner(
    kind: PlannerKind,
    mission: Mission,
    opts: RunOptions,
    clock: &dyn Clock,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunResult, WorldError> {
    let wall0 = clock.now();
    let mut ls = Lockstep::new(mission, opts)?;
    let m = ls.world().mission().clone();
    let n = ls.world().len();
    let seed = ls.seed();
    let mut brains: Vec<Brain> = (0..n).map(|i| Brain::new(kind, &m, i, opts.solver, seed)).collect();
    let mut mailbox: Vec<Broadcast> = Vec::new();
    let mut next_progress = 0.0;
    loop {
        let t = ls.time();
        let inbox = std::mem::take(&mut mailbox);
        for (i, brain) in brains.iter_mut().enumerate() {
            let sensed = ls.sense(i);
            let (outcome, sent) = brain.step(&sensed, &inbox, clock);
            mailbox.extend(sent);
            ls.apply(i, outcome);
        }
        if t >= next_progress {
            next_progress = t + 1.0;
            progress(&ls.progress());
        }
        if !ls.advance() {
            break;
        }
    }
    Ok(ls.finish("in-process", kind, clock.now() - wall0))
}
