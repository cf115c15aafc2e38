//! What one UAV's sensors and the world tell it at one instant: the planner's input, and a wire type.

use glam::DVec3;
use planner::{BodySeen, TargetSeen};
use serde::{Deserialize, Serialize};

/// What one UAV senses at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sensed {
    /// Simulated time, s.
    pub t: f64,
    pub p: DVec3,
    pub v: DVec3,
    /// The moving target of the active task, when it has one.
    pub target: Option<TargetSeen>,
    /// Obstacle points within R_view: the nearest point of each building and a horizontal scan.
    pub points: Vec<DVec3>,
    /// Bodies within R_view: the other UAVs and the intruders, with their measured velocities.
    pub bodies: Vec<BodySeen>,
}
