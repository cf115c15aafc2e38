//! What each UAV is asked to do, compiled: its start, its tasks in time, the targets it may follow.

use std::fmt;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::config::TaskSpec;
use crate::path::Path;

/// The kind of a task, as configs and reports spell it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    Waypoint,
    Formation,
    Follow,
}

impl TaskKind {
    pub fn as_str(self) -> &'static str {
        match self {
            TaskKind::Waypoint => "waypoint",
            TaskKind::Formation => "formation",
            TaskKind::Follow => "follow",
        }
    }
}

impl fmt::Display for TaskKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // `pad`, not `write_str`: tables align these with width specifiers.
        f.pad(self.as_str())
    }
}

/// What a task asks for, compiled.
#[derive(Debug, Clone, PartialEq)]
pub enum Task {
    /// A static 4D waypoint.
    Waypoint { position: DVec3, velocity: DVec3, time: f64 },
    /// Reach the formation slot at `arrive`, keep it until `until`.
    Formation { arrive: f64, until: f64 },
    /// Reach the target (index into `Mission::targets`) plus offset at `arrive`, follow it until `until`.
    Follow { target: usize, offset: DVec3, arrive: f64, until: f64 },
}

impl Task {
    /// The time by which the task's goal state must be reached exactly.
    pub fn arrival_time(&self) -> f64 {
        match *self {
            Task::Waypoint { time, .. } => time,
            Task::Formation { arrive, .. } | Task::Follow { arrive, .. } => arrive,
        }
    }

    /// When the task is over (for a waypoint: at its time).
    pub fn end_time(&self) -> f64 {
        match *self {
            Task::Waypoint { time, .. } => time,
            Task::Formation { until, .. } | Task::Follow { until, .. } => until,
        }
    }

    pub fn kind(&self) -> TaskKind {
        match self {
            Task::Waypoint { .. } => TaskKind::Waypoint,
            Task::Formation { .. } => TaskKind::Formation,
            Task::Follow { .. } => TaskKind::Follow,
        }
    }
}

/// A named moving target to follow.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub id: String,
    pub path: Path,
}

/// One UAV of the mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Uav {
    pub id: u32,
    pub start: DVec3,
    pub tasks: Vec<Task>,
}

/// Used by validation to resolve a task's kind-specific times.
pub(crate) fn task_times(spec: &TaskSpec) -> (f64, Option<f64>) {
    match *spec {
        TaskSpec::Waypoint { time, .. } => (time, None),
        TaskSpec::Formation { arrive, until } | TaskSpec::Follow { arrive, until, .. } => (arrive, until),
    }
}
