//! The decentralized planners: the local problem, SQP and PSO, conflict detection, the DRHO core, the DMPC baseline. No I/O.

mod body;
mod conflict;
mod dmpc;
mod dmpc_core;
mod drho;
mod goal;
mod gradient;
mod kind;
mod memory;
mod neighbour;
mod obstacle;
mod plan;
mod problem;
mod recorded;
mod rng;
mod sensed;
mod solve;

pub use body::{Bodies, BodyModel, BodySeen, tracking_budget};
pub use conflict::{
    Certified, Clearance, Conflict, Window, clear_until, clearance, conflict_among, first_conflict, ground_clearance,
    relevant,
};
pub use dmpc::{DmpcConfig, DmpcError, DmpcProblem, DmpcSolution};
pub use dmpc_core::{DmpcAction, DmpcCore, DmpcSolve, DmpcTrack, PredictionMessage};
pub use drho::{
    Action, Core, CoreConfig, DelayCheck, Heard, PlanMessage, Reason, Rebroadcast, Rebuilt, SolveReport, Unmet,
    UnmetReason, Unresolved,
};
pub use goal::{Goal, GoalState, TargetSeen};
pub use gradient::Gradient;
pub use kind::PlannerKind;
pub use memory::Memory;
pub use neighbour::{Inflation, Neighbour, Party, edge_weight};
pub use obstacle::Solid;
pub use plan::{Plan, PlanError};
pub use problem::{
    Evaluation, LIMIT_SLACK, Prepared, Problem, STEP_FREE, STEP_RESPONSE, Settings, Shape, SolverKind, Violation,
    Weights, k_range, least_segment_time,
};
pub use recorded::RecordedProblem;
pub use rng::Rng;
pub use solve::{Solution, exact_limits, penalised, solve};
