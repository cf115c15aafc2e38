//! The decentralized planner: the local problem, SQP and PSO, conflict detection, the DRHO core. No I/O.

mod plan;
mod problem;
mod rng;
mod solve;

pub use plan::{Plan, PlanError};
pub use problem::{Evaluation, Neighbour, Problem, Settings, Shape, SolverKind, Weights, edge_weight, k_range};
pub use rng::Rng;
pub use solve::{Solution, SolveStats, penalised, solve};
