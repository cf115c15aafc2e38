//! From a mission to what each core needs: the local problem's settings, goals, the map, the DMPC tuning.

use planner::{BodyModel, CoreConfig, DmpcConfig, Goal, Rebroadcast, Settings, Solid, SolverKind, Weights};
use scenario::{BuildingSpec, Mission, Solver, Task};

/// The local problem's settings from the config, with the solver possibly overridden.
pub fn settings(m: &Mission, solver: Option<SolverKind>) -> Settings {
    let c = &m.config;
    let p = &c.params;
    let pl = &c.planner;
    Settings {
        r_safe: p.r_safe,
        margin: pl.separation_margin,
        r_comm: p.r_comm,
        v_max: p.v_max,
        a_max: p.a_max,
        a_climb: m.limits().a_climb,
        k_min: pl.k_min,
        k_max: pl.k_max,
        look_ahead: pl.look_ahead,
        sample_dt: pl.sample_dt,
        weights: Weights {
            length: pl.weights.length,
            neighbours: pl.weights.neighbours,
            obstacles: pl.weights.obstacles,
            limits: pl.weights.limits,
            steps: pl.weights.steps,
        },
        solver: solver.unwrap_or(match pl.solver {
            Solver::Sqp => SolverKind::Sqp,
            Solver::Pso => SolverKind::Pso,
        }),
        tolerance: pl.tolerance,
        max_iterations: pl.max_iterations,
        particles: pl.particles,
    }
}

/// UAV `i`'s tasks as planner goals.
pub fn goals(m: &Mission, i: usize) -> Vec<Goal> {
    m.uavs[i]
        .tasks
        .iter()
        .map(|t| match *t {
            Task::Waypoint { position, velocity, time } => {
                Goal::Fixed { p: position.to_array(), v: velocity.to_array(), time }
            }
            Task::Formation { arrive, until } | Task::Follow { arrive, until, .. } => Goal::Moving { arrive, until },
        })
        .collect()
}

/// The core configuration of UAV `i`.
pub fn core_config(m: &Mission, i: usize, solver: Option<SolverKind>, seed: u64) -> CoreConfig {
    let c = &m.config;
    CoreConfig {
        id: m.uavs[i].id,
        settings: settings(m, solver),
        ts: c.params.ts,
        tracking_error_bound: c.planner.tracking_error_bound,
        target_horizon: c.planner.target_horizon,
        freeze: 2.0 * c.params.ts,
        rebroadcast: Rebroadcast::for_radio(c.comm.loss, c.comm.hand_over),
        neighbour_timeout: 2.0,
        hold_within: hold_within(m),
        memory: if c.planner.use_map { 0 } else { c.planner.memory },
        bodies: body_model(m),
        ceiling: c.params.ceiling,
        stuck_after: c.planner.stuck_after,
        delay_bound: c.comm.delay + c.comm.jitter,
        tick: 1.0 / c.physics.sense_rate,
        seed,
    }
}

/// How far a UAV holds a neighbour's plan without hearing it again (`CoreConfig::hold_within`):
/// the radio's range and a quarter more, and at least four tracking error bounds more, so that
/// where the plan puts its sender and where the radio finds it never differ by that much.
pub fn hold_within(m: &Mission) -> f64 {
    let c = &m.config;
    let range = c.comm.range_or(c.params.r_comm);
    range + (0.25 * range).max(4.0 * c.planner.tracking_error_bound)
}

/// The building map as the planner's solids (with the ground, which every UAV knows), or only the
/// ground when the config plans on sensing only.
///
/// The map is on by default (`planner.use_map`): with the distance sensor's 15 m alone a UAV at
/// cruise speed can find a building too late to bend around it. A city map is a fair thing for a
/// UAV to know; sensing still feeds the cost, for obstacles the map lacks.
pub fn solids(m: &Mission) -> Vec<Solid> {
    let map = m.buildings.iter().filter(|_| m.config.planner.use_map).map(|b| solid(b.spec()));
    map.chain([Solid::Ground]).collect()
}

/// One building as a planner solid.
pub fn solid(spec: &BuildingSpec) -> Solid {
    match *spec {
        BuildingSpec::Cuboid { center, size, height, yaw_deg, .. } => {
            Solid::Box { center, half: [size[0] / 2.0, size[1] / 2.0], height, yaw: yaw_deg.to_radians() }
        }
        BuildingSpec::Cone { center, radius, height, .. } => Solid::Cone { center, radius, height },
        BuildingSpec::Cylinder { center, radius, height, .. } => Solid::Cylinder { center, radius, height },
    }
}

/// How both planners predict the bodies their sensors see. The sensor's noise is known (its
/// datasheet): a sighting is matched to a neighbour's plan within the tracking budget of a plan
/// within a_max (a step of 2 a_max) plus five standard deviations of the noise, and to an
/// earlier sighting within 1 m plus as much.
pub fn body_model(m: &Mission) -> BodyModel {
    let pl = &m.config.planner;
    let base = BodyModel::default();
    let noise = 5.0 * m.config.disturbance.position_noise_std;
    BodyModel {
        growth: pl.body_growth,
        horizon: pl.body_horizon,
        memory: pl.body_memory,
        association: planner::tracking_budget(2.0 * m.config.params.a_max) + noise,
        continuity: base.continuity + noise,
    }
}

/// The DMPC baselines' body model: their predictions are QP trajectories, not tau-G plans, and
/// the tracking budget is measured for tau-G's; a sighting is their neighbour within 1 m plus the
/// noise, as before the budget was applied to tau-G's plans.
pub fn dmpc_body_model(m: &Mission) -> BodyModel {
    let b = body_model(m);
    BodyModel { association: b.continuity, ..b }
}

/// The DMPC baseline's tuning from the mission: MATH.md 7's horizons and weights, the mission's limits.
/// The limits are the tau-G planner's: |u| ≤ a_max, |v| ≤ v_max at every step, upward
/// acceleration ≤ the climb limit; the re-start bound is DRHO's `tracking_error_bound`.
pub fn dmpc_config(m: &Mission) -> DmpcConfig {
    let p = &m.config.params;
    DmpcConfig {
        a_max: p.a_max,
        v_max: p.v_max,
        a_climb: m.limits().a_climb,
        r_min: p.r_safe,
        tracking_bound: m.config.planner.tracking_error_bound,
        ..DmpcConfig::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ONE: &str = r#"
[mission]
name = "one"
end_time = 12.0

[[uav]]
id = 1
start = [0.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [20.0, 0.0, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 10.0
"#;

    #[test]
    fn the_planner_climbs_within_the_missions_limit() {
        let m = Mission::from_toml("one.toml", ONE).unwrap();
        // Corke's quadrotor: 2.1 m/s² up (`scenario::limits_of`), 3 m/s² elsewhere.
        let s = settings(&m, None);
        assert_eq!(s.a_climb, m.limits().a_climb);
        assert!(s.a_climb < s.a_max);
    }
}
