//! The in-process runner: the world and N DRHO cores wired with plain calls, in simulated time,
//! on the lockstep schedule of `lockstep.rs`.

use planner::{Action, Core, Heard, PlanMessage, SolverKind};
use scenario::Mission;

use crate::lockstep::{Lockstep, TickOutcome};
use crate::metrics::{Messages, Metrics, SolveSample};
use crate::record::Recorder;
use crate::setup;
use crate::world::{Sensed, WorldError};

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

/// Flies `mission` in this process.
pub fn run(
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
    let mut cores: Vec<Core> = (0..n)
        .map(|i| Core::new(setup::core_config(&m, i, opts.solver, seed), setup::goals(&m, i), setup::solids(&m)))
        .collect();
    let mut mailbox: Vec<PlanMessage> = Vec::new();
    let mut next_progress = 0.0;
    loop {
        let t = ls.time();
        let inbox = std::mem::take(&mut mailbox);
        for (i, core) in cores.iter_mut().enumerate() {
            let sensed = ls.sense(i);
            let mut out = TickOutcome::default();
            feed(core, &sensed, &inbox, &mut out.messages);
            let before = clock.now();
            let actions = core.tick(t);
            let wall_ms = (clock.now() - before) * 1e3;
            for a in actions {
                match a {
                    Action::Publish(msg) => {
                        out.plan = core.plan().cloned();
                        out.messages.sent += 1;
                        mailbox.push(msg);
                    }
                    Action::Solved(report) => out.solves.push(SolveSample { uav: m.uavs[i].id, report, wall_ms }),
                    Action::Unresolved(_) => out.unresolved += 1,
                    Action::TaskDone { .. } => {}
                }
            }
            ls.apply(i, out);
        }
        if t >= next_progress {
            next_progress = t + 1.0;
            progress(&ls.progress());
        }
        if !ls.advance() {
            break;
        }
    }
    Ok(ls.finish("in-process", clock.now() - wall0))
}

/// Hands a core what its UAV senses and the plans heard since the last instant (in sender order).
pub fn feed(core: &mut Core, sensed: &Sensed, inbox: &[PlanMessage], counts: &mut Messages) {
    core.observe_state(sensed.t, sensed.p, sensed.v);
    if let Some((task, p, v)) = sensed.target {
        core.observe_target(sensed.t, task, p, v);
    }
    core.observe_obstacles(&sensed.points);
    for msg in inbox {
        match core.observe_neighbour(msg) {
            Ok(Heard::Accepted) => counts.received += 1,
            Ok(Heard::OutOfRange) => counts.out_of_range += 1,
            Ok(Heard::Own) => {}
            Err(_) => counts.malformed += 1,
        }
    }
}
