//! The DMPC baseline flown in process, on the same lockstep schedule and world as DRHO.

use planner::{DmpcAction, DmpcConfig, DmpcCore, PredictionMessage, Reason, Shape, SolveReport};
use scenario::Mission;

use crate::lockstep::{Lockstep, TickOutcome};
use crate::metrics::SolveSample;
use crate::runner::{Clock, Progress, RunOptions, RunResult};
use crate::setup;
use crate::world::WorldError;

/// The baseline's tuning from the mission: MATH.md 7's horizons and weights, the mission's limits.
/// Per-axis boxes: acceleration a_max, velocity v_max / √2 (level flight keeps |v| ≤ v_max).
pub fn dmpc_config(m: &Mission) -> DmpcConfig {
    let p = &m.config.params;
    DmpcConfig { a_max: p.a_max, v_max: p.v_max / std::f64::consts::SQRT_2, r_min: p.r_safe, ..DmpcConfig::default() }
}

/// Flies `mission` with one DMPC core per UAV.
pub fn run_dmpc(
    mission: Mission,
    opts: RunOptions,
    clock: &dyn Clock,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunResult, WorldError> {
    let wall0 = clock.now();
    let mut ls = Lockstep::new(mission, opts)?;
    let m = ls.world().mission().clone();
    let n = ls.world().len();
    let cfg = dmpc_config(&m);
    let mut cores: Vec<DmpcCore> = (0..n)
        .map(|i| DmpcCore::new(m.uavs[i].id, cfg, m.config.params.r_comm, setup::goals(&m, i), setup::solids(&m)))
        .collect();
    let mut mailbox: Vec<PredictionMessage> = Vec::new();
    let mut next_progress = 0.0;
    loop {
        let t = ls.time();
        let inbox = std::mem::take(&mut mailbox);
        for (i, core) in cores.iter_mut().enumerate() {
            let sensed = ls.sense(i);
            let mut out = TickOutcome::default();
            core.observe_state(t, sensed.p, sensed.v);
            if let Some((task, p, v)) = sensed.target {
                core.observe_target(t, task, p, v);
            }
            core.observe_obstacles(&sensed.points);
            for msg in &inbox {
                if msg.id == core.id() {
                    continue;
                }
                if core.observe_neighbour(msg) {
                    out.messages.received += 1;
                } else {
                    out.messages.out_of_range += 1;
                }
            }
            let before = clock.now();
            let actions = core.tick(t);
            let wall_ms = (clock.now() - before) * 1e3;
            for a in actions {
                match a {
                    DmpcAction::Fly(track, msg) => {
                        out.dmpc = Some(track);
                        out.messages.sent += 1;
                        mailbox.push(msg);
                    }
                    DmpcAction::Solved { t, iterations, ok, cost, .. } => {
                        let report = SolveReport {
                            t,
                            reason: Reason::TargetChanged,
                            shape: Shape::Single,
                            evaluations: iterations,
                            iterations,
                            cost,
                            feasible: ok,
                        };
                        out.solves.push(SolveSample { uav: m.uavs[i].id, report, wall_ms });
                    }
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
    let mut result = ls.finish("in-process", clock.now() - wall0);
    result.metrics.planner = "dmpc".to_string();
    result.metrics.solver = "clarabel-qp".to_string();
    Ok(result)
}
