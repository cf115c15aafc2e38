//! The simulated world as a value (vehicles, targets, buildings, sensing, ground truth) and the in-process runner.

mod brain;
mod dmpc_runner;
mod lockstep;
mod metrics;
mod record;
mod runner;
pub mod setup;
mod world;

pub use brain::{Brain, Broadcast, PlannerKind};
pub use dmpc_runner::{dmpc_config, run_dmpc};
pub use lockstep::{Lockstep, TickOutcome};
pub use metrics::{
    ArrivalMetric, Collisions, Cost, FormationMetric, LegCost, Messages, Metrics, SolveSample, SolveTimes, UavMetric,
    solve_times,
};
pub use record::{Arrival, Recorder, Sample, TrackPoint, TrackingTerms};
pub use runner::{Clock, NoClock, Progress, RunOptions, RunResult, run, run_planner};
pub use world::{SCAN_RAYS, Sensed, World, WorldError};
