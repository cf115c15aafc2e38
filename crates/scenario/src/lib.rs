//! The mission model: config schema, buildings, leader and target paths, formations, tasks; no I/O.
//!
//! [`Mission::from_toml`] takes the file's name and text (the caller reads the
//! file) and returns a mission that passed every check, or a [`ConfigError`]
//! naming the file, line, column, field, value and reason.

mod building;
pub mod config;
mod error;
mod feasibility;
mod formation;
pub mod generate;
mod intruder;
mod mission;
mod path;
mod rng;
mod task;
mod validate;

pub use building::{Building, BuildingSpec, Nearest};
pub use config::{Comm, CommError, Disturbance, MissionConfig, Sensor, Solver};
pub use error::{ConfigError, FieldPath, Seg};
pub use feasibility::{Limits, THRUST_HEADROOM, least_time, least_time_along, level_accel_max, limits_of};
pub use formation::{Change, Formation, Formations};
pub use intruder::{Bounds, Intruder, IntruderState, Motion, TimedPoint, WALK_STEP, random_walk};
pub use mission::{LegTime, Mission, TargetState, moving_slot};
pub use path::{
    Leg, LegKind, Path, PathArc, PathError, PathSpec, PathState, SegmentSpec, Turn, rotate_offset, rotate_offset_rate,
};
pub use rng::SplitMix;
pub use task::{Target, Task, TaskKind, Uav};
