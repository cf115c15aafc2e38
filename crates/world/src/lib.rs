//! The simulated world as a value (vehicles, targets, buildings, sensing, ground truth), the
//! lockstep schedule every runner keeps, and the in-process runner.
//!
//! Modules depend on each other in one direction only: `world` (the vehicles) ← `record`
//! (ground truth) ← `metrics` (the results) ← `lockstep` (the schedule, with `radio` the channel
//! between the UAVs) ← `in_process` (the runner), with `run` holding what a run is asked and
//! returns.

mod disturbance;
mod in_process;
mod lockstep;
mod metrics;
mod near;
mod radio;
mod record;
mod run;
mod scene;
mod world;

pub use disturbance::{Channel, Draw, Weather, believed};
pub use in_process::{run, run_watched};
pub use lockstep::Lockstep;
pub use metrics::solve_times;
pub use radio::Radio;
pub use record::{Arrival, Recorder, TrackingTerms};
pub use run::{AgentFailure, RunOptions, RunResult, Watch};
pub use world::{Flown, Kin, View, World, WorldError};
