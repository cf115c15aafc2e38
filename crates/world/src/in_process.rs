//! The in-process runner: the world and one planner per UAV wired with plain calls, in simulated
//! time, on the lockstep schedule of `lockstep.rs`.

use brain::{Brain, Clock};
use results::{Progress, RunMode};
use scenario::Mission;

use crate::lockstep::Lockstep;
use crate::run::{RunOptions, RunResult};
use crate::world::WorldError;

/// Flies `mission` in this process with the planner `opts` names. Solve and wall times come from
/// `clock`; `progress` hears about every simulated second.
pub fn run(
    mission: Mission,
    opts: RunOptions,
    clock: &dyn Clock,
    progress: &mut dyn FnMut(&Progress),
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
    if opts.record_problems {
        brains.iter_mut().for_each(Brain::record_problems);
    }
    let mut next_progress = 0.0;
    loop {
        let t = ls.time();
        if let Some((i, at)) = fail
            && t >= at
        {
            ls.fail(i);
        }
        for (i, brain) in brains.iter_mut().enumerate() {
            if ls.failed(i).is_some() {
                continue;
            }
            let sensed = ls.sense(i);
            let heard = ls.heard(i);
            let outcome = brain.step(&sensed, &heard, clock);
            // A plan made by this process's own core always rebuilds from its parameters.
            let _ = ls.apply(i, outcome);
        }
        if t >= next_progress {
            next_progress = t + 1.0;
            progress(&ls.progress());
        }
        if !ls.advance() {
            break;
        }
    }
    Ok(ls.finish(RunMode::InProcess, clock.now() - wall0))
}
