//! A local problem with everything it was solved from, owned, so that the same problem can be
//! solved again by another solver (the paper's Table 4 on identical problems).

use glam::DVec3;

use crate::neighbour::Neighbour;
use crate::obstacle::Solid;
use crate::problem::{Problem, Settings, Shape, SolverKind};
use crate::solve::{Solution, solve};

/// One local problem as a DRHO core posed it, with its warm start and seed.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedProblem {
    pub uav: u32,
    pub t0: f64,
    pub p0: DVec3,
    pub v0: DVec3,
    pub a0: DVec3,
    pub t_goal: f64,
    pub p_goal: DVec3,
    pub v_goal: DVec3,
    pub neighbours: Vec<Neighbour>,
    pub obstacles: Vec<DVec3>,
    pub solids: Vec<Solid>,
    pub settings: Settings,
    pub shape: Shape,
    pub via_range: DVec3,
    pub window: f64,
    pub via_fraction: f64,
    pub tail: Vec<taug::Trajectory>,
    pub x0: Vec<f64>,
    pub seed: u64,
}

impl RecordedProblem {
    pub fn of(uav: u32, p: &Problem, x0: &[f64], seed: u64) -> RecordedProblem {
        RecordedProblem {
            uav,
            t0: p.t0,
            p0: p.p0,
            v0: p.v0,
            a0: p.a0,
            t_goal: p.t_goal,
            p_goal: p.p_goal,
            v_goal: p.v_goal,
            neighbours: p.neighbours.to_vec(),
            obstacles: p.obstacles.to_vec(),
            solids: p.solids.to_vec(),
            settings: *p.settings,
            shape: p.shape,
            via_range: p.via_range,
            window: p.window,
            via_fraction: p.via_fraction,
            tail: p.tail.to_vec(),
            x0: x0.to_vec(),
            seed,
        }
    }

    /// Solves it again with `solver`, from the same warm start and seed.
    pub fn solve_with(&self, solver: SolverKind) -> Option<Solution> {
        let settings = Settings { solver, ..self.settings };
        let problem = Problem {
            t0: self.t0,
            p0: self.p0,
            v0: self.v0,
            a0: self.a0,
            t_goal: self.t_goal,
            p_goal: self.p_goal,
            v_goal: self.v_goal,
            neighbours: &self.neighbours,
            obstacles: &self.obstacles,
            solids: &self.solids,
            settings: &settings,
            shape: self.shape,
            via_range: self.via_range,
            window: self.window,
            via_fraction: self.via_fraction,
            tail: &self.tail,
        };
        solve(&problem, &self.x0, self.seed)
    }
}
