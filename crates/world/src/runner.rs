//! The in-process runner: the world and N DRHO cores wired with plain calls, in simulated time.
//!
//! The schedule is the lockstep contract the multi-process system keeps too:
//! every `1 / sense_rate` s each UAV, in id order, gets what it senses and the
//! plans published at the previous instant, then ticks; the plans it
//! publishes fly at once and reach the others at the next instant.

use planner::{Action, Core, Heard, PlanMessage, SolverKind};
use scenario::Mission;

use crate::metrics::{Metrics, SolveSample};
use crate::record::Recorder;
use crate::setup;
use crate::world::{World, WorldError};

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
    let seed = opts.seed.unwrap_or(mission.config.mission.seed);
    let mut world = World::new(mission, opts.uavs)?;
    let n = world.len();
    let m = world.mission().clone();
    let mut cores: Vec<Core> = (0..n)
        .map(|i| Core::new(setup::core_config(&m, i, opts.solver, seed), setup::goals(&m, i), setup::solids(&m)))
        .collect();
    let mut recorder = Recorder::new(&world);
    let end = opts.until.unwrap_or(m.end_time).min(m.end_time);
    let steps = (end / world.dt()).round() as u64;
    let sense_every = ((1.0 / m.config.physics.sense_rate) / world.dt()).round().max(1.0) as u64;
    let mut mailbox: Vec<PlanMessage> = Vec::new();
    let mut solves: Vec<SolveSample> = Vec::new();
    let mut unresolved = 0u64;
    let mut counts = crate::metrics::Messages::default();
    let mut replans = vec![0u64; n];
    let mut next_progress = 0.0;
    for step in 0..=steps {
        if step % sense_every == 0 {
            let t = world.time();
            let inbox = std::mem::take(&mut mailbox);
            for i in 0..n {
                let sensed = world.sense(i);
                let core = &mut cores[i];
                core.observe_state(t, sensed.p, sensed.v);
                if let Some((task, p, v)) = sensed.target {
                    core.observe_target(t, task, p, v);
                }
                core.observe_obstacles(&sensed.points);
                for msg in &inbox {
                    match core.observe_neighbour(msg) {
                        Ok(Heard::Accepted) => counts.received += 1,
                        Ok(Heard::OutOfRange) => counts.out_of_range += 1,
                        Ok(Heard::Own) => {}
                        Err(_) => counts.malformed += 1,
                    }
                }
                let before = clock.now();
                let actions = core.tick(t);
                let elapsed = clock.now() - before;
                for a in actions {
                    match a {
                        Action::Publish(msg) => {
                            if let Some(plan) = core.plan() {
                                world.set_plan(i, plan.clone());
                            }
                            counts.sent += 1;
                            mailbox.push(msg);
                        }
                        Action::Solved(r) => {
                            replans[i] += 1;
                            solves.push(SolveSample { uav: m.uavs[i].id, report: r, wall_ms: elapsed * 1e3 });
                        }
                        Action::Unresolved(_) => unresolved += 1,
                        Action::TaskDone { .. } => {}
                    }
                }
            }
            recorder.sample(&world, sense_every as f64 * world.dt());
            if t >= next_progress {
                next_progress = t + 1.0;
                progress(&Progress { t, end, replans: replans.iter().sum(), min_separation: recorder.min_separation });
            }
        }
        if step == steps {
            break;
        }
        world.step();
        recorder.after_step(&world);
    }
    let metrics =
        Metrics::build(&world, &recorder, &solves, &replans, counts, unresolved, seed, opts, clock.now() - wall0);
    Ok(RunResult { metrics, recorder, solves })
}
