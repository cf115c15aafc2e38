//! What a task asks of either core: a fixed 4D waypoint or a moving target, and the goal state at a time.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// What a task asks the planner for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Goal {
    /// A static 4D waypoint.
    Fixed { p: [f64; 3], v: [f64; 3], time: f64 },
    /// A moving target reached exactly at `arrive` and followed until `until`.
    Moving { arrive: f64, until: f64 },
}

/// The latest sensed state of a task's moving target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetSeen {
    /// The task (index into the UAV's goals) the target belongs to.
    pub task: usize,
    /// When it was sensed, s.
    pub t: f64,
    pub p: DVec3,
    pub v: DVec3,
}

/// The state a goal asks for, and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalState {
    /// The arrival time, s.
    pub time: f64,
    pub p: DVec3,
    pub v: DVec3,
}

impl Goal {
    pub fn end_time(&self) -> f64 {
        match *self {
            Goal::Fixed { time, .. } => time,
            Goal::Moving { until, .. } => until,
        }
    }

    /// What task `task` (this goal) asks for at `t`. A moving target is predicted at constant
    /// velocity (MATH.md 6) to its arrival time, or `horizon` ahead once arrived; None until the
    /// target of this very task has been sensed. Both cores use this.
    pub fn state_at(&self, task: usize, seen: Option<TargetSeen>, t: f64, horizon: f64) -> Option<GoalState> {
        match *self {
            Goal::Fixed { time, .. } => self.met_at(task, seen, time),
            Goal::Moving { arrive, .. } => {
                let at = if t < arrive - 1e-9 { arrive } else { t + horizon };
                self.met_at(task, seen, at)
            }
        }
    }

    /// The goal state if it is met at `time` (a late arrival): a waypoint stays where it is, a
    /// moving target is where it is predicted then.
    pub fn met_at(&self, task: usize, seen: Option<TargetSeen>, time: f64) -> Option<GoalState> {
        match *self {
            Goal::Fixed { p, v, .. } => Some(GoalState { time, p: DVec3::from_array(p), v: DVec3::from_array(v) }),
            Goal::Moving { .. } => {
                let seen = seen.filter(|s| s.task == task)?;
                Some(GoalState { time, p: seen.p + seen.v * (time - seen.t), v: seen.v })
            }
        }
    }
}
