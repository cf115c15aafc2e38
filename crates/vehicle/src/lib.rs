//! Corke's quadrotor as the world flies it: the model, the mixer, an SE(3) tracking controller, RK4.
//!
//! No I/O and no clock: time steps are arguments. See `model.rs` for the
//! frame and sign conventions, each proved by a test in `tests/physics.rs`.

mod controller;
mod mixer;
mod model;
mod params;
mod track;
mod vehicle;

pub use controller::{Controller, Gains, Reference};
pub use mixer::{Command, RotorSpeeds, mix};
pub use model::{Derivative, QuadModel, QuadState, SPIN, rotation, sin_cos};
pub use params::{ParamError, QuadParams};
pub use track::{TrackError, TrackReport, track};
pub use vehicle::{StepInfo, Vehicle};
