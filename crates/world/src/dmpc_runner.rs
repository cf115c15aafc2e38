//! The DMPC baseline's tuning from a mission, and flying it in process (same schedule and world as DRHO).

use planner::DmpcConfig;
use scenario::Mission;

use crate::brain::PlannerKind;
use crate::runner::{Clock, Progress, RunOptions, RunResult, run_planner};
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
    run_planner(PlannerKind::Dmpc, mission, opts, clock, progress)
}
