//! The in-process runner: the world and one planner per UAV wired with plain calls, in simulated
//! time, on the lockstep schedule of `lockstep.rs`.
//!
//! Within an instant the planners are independent (each sees what it senses and heard, and its
//! outcome is applied after all have stepped, in id order), so they step across the threads of
//! the current rayon pool: the results are the same whatever the thread count.

use std::sync::Arc;

use brain::{Brain, Clock, Sensed, Shared};
use rayon::prelude::*;
use results::{Progress, RunMode};
use scenario::Mission;

use crate::lockstep::Lockstep;
use crate::run::{RunOptions, RunResult, Watch};
use crate::world::WorldError;

/// Flies `mission` in this process with the planner `opts` names. Solve and wall times come from
/// `clock`; `progress` hears about every simulated second.
pub fn run(
    mission: Mission,
    opts: RunOptions,
    clock: &dyn Clock,
    mut progress: &mut dyn FnMut(&Progress),
) -> Result<RunResult, WorldError> {
    run_watched(mission, opts, clock, &mut progress)
}

/// [`run`], with `watch` following it (progress, and the scene if it takes it).
pub fn run_watched(
    mission: Mission,
    opts: RunOptions,
    clock: &dyn Clock,
    watch: &mut dyn Watch,
) -> Result<RunResult, WorldError> {
    let wall0 = clock.now();
    let mut ls = Lockstep::new(mission, opts)?;
    let m = ls.world().mission().clone();
    let fail = match opts.fail {
        Some(f) => match m.uavs.iter().take(ls.world().len()).position(|u| u.id == f.uav) {
            Some(i) => Some((i, f.at)),
            None => return Err(WorldError::UnknownFailure { uav: f.uav, flying: ls.world().len() }),
        },
        None => None,
    };
    let seed = ls.seed();
    let mut brains: Vec<Brain> =
        (0..ls.world().len()).map(|i| Brain::new(opts.planner, &m, i, opts.solver, seed)).collect();
    let rebroadcast = ls.rebroadcast();
    brains.iter_mut().for_each(|b| b.set_rebroadcast(rebroadcast));
    let delay_bound = ls.delay_bound();
    brains.iter_mut().for_each(|b| b.set_delay_bound(delay_bound));
    if opts.record_problems {
        brains.iter_mut().for_each(Brain::record_problems);
    }
    if watch.wants_frames() {
        ls.watch();
        watch.map(ls.scene_map());
    }
    let mut next_progress = 0.0;
    loop {
        let t = ls.time();
        if let Some((i, at)) = fail
            && t >= at
        {
            ls.fail(i);
        }
        let inputs: Vec<(Option<Sensed>, Vec<Arc<Shared>>)> = ls.sense_all().into_iter().zip(ls.heard_all()).collect();
        // The inputs move into the threads, so that they are also dropped there.
        let outcomes: Vec<_> = brains
            .par_iter_mut()
            .zip(inputs.into_par_iter())
            .map(|(brain, (sensed, heard))| sensed.map(|s| brain.step(&s, &heard, clock)))
            .collect();
        for (i, outcome) in outcomes.into_iter().enumerate() {
            if let Some(outcome) = outcome {
                // A plan made by this process's own core always rebuilds from its parameters.
                let _ = ls.apply(i, outcome);
            }
        }
        if let Some(frame) = ls.frame() {
            watch.frame(frame);
        }
        watch.instant(t);
        if t >= next_progress {
            next_progress = t + 1.0;
            watch.progress(&ls.progress());
        }
        if !ls.advance() {
            break;
        }
    }
    Ok(ls.finish(RunMode::InProcess, clock.now() - wall0))
}
