//! The decentralized planner: the local problem, SQP and PSO, conflict detection, the DRHO core. No I/O.

mod conflict;
mod dmpc;
mod dmpc_core;
mod drho;
mod obstacle;
mod plan;
mod problem;
mod rng;
mod solve;

pub use conflict::{Conflict, Party, Window, first_conflict};
pub use dmpc::{DmpcConfig, DmpcError, DmpcProblem, DmpcSolution};
pub use dmpc_core::{DmpcAction, DmpcCore, DmpcTrack, PredictionMessage};
pub use drho::{Action, Core, CoreConfig, Goal, Heard, PlanMessage, Reason, SolveReport, TargetSeen};
pub use obstacle::Solid;
pub use plan::{Plan, PlanError};
pub use problem::{
    Evaluation, Neighbour, Prepared, Problem, Settings, Shape, SolverKind, Weights, edge_weight, k_range,
};
pub use rng::Rng;
pub use solve::{Solution, penalised, solve};
