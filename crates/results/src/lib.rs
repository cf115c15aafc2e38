//! A run's results as typed data: the `metrics.json` schema, the 10 Hz track, progress. No I/O.
//!
//! The world builds these values, the programs write them and read them back into the same types
//! (`app::store`), and the summary, `compare`, `solvers` and the figures work on them. Every field
//! is what the README's metrics table documents; [`SCHEMA_VERSION`] changes whenever one does.

mod metrics;
pub mod scale;
pub mod scene;
mod track;

pub use brain::Messages;
pub use metrics::{
    ARRIVAL_TOLERANCE_M, ARRIVAL_TOLERANCE_MPS, AgentEntry, AgentMemory, ArrivalMetric, BuildingAt, CellKeys,
    ClockMode, Collisions, Cost, FailedAgent, FormationMetric, Infeasible, IntruderAt, LegCost, LinkStats, LocalSolve,
    Metrics, MissReason, MissedArrival, Optimizer, PairAt, PlannerCpu, RadioCounts, RunMode, RunSetup, SCHEMA_VERSION,
    SolveTimes, Transport, UavAt, UavCpu, UavMetric, UnresolvedConflict, Vehicles,
};
pub use track::{Progress, Sample, TrackPoint};
