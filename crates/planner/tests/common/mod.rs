//! What the random tests share: a small deterministic stream of numbers and of tau-G plans.
#![allow(dead_code)]

use planner::Plan;
use taug::{Trajectory, TrajectoryParams};

/// A tiny deterministic stream (SplitMix64) for random swarms.
pub struct Stream(pub u64);

impl Stream {
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) as f64 / u64::MAX as f64
    }

    pub fn within(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    pub fn point(&mut self, half: f64) -> [f64; 3] {
        [self.within(-half, half), self.within(-half, half), self.within(-half, half)]
    }

    /// A tau-G plan from a random moving start to a random goal, started a little before 0.
    pub fn plan(&mut self, half: f64) -> Option<Plan> {
        let v0 = [self.within(-3.0, 3.0), self.within(-3.0, 3.0), self.within(-1.0, 1.0)];
        let t = Trajectory::new(TrajectoryParams {
            t_start: self.within(-2.0, 0.0),
            duration: self.within(4.0, 14.0),
            p0: self.point(half),
            v0,
            p_goal: self.point(half),
            v_goal: [0.0; 3],
            k: [self.within(0.1, 0.45), self.within(0.1, 0.45), self.within(0.1, 0.45)],
        })
        .ok()?;
        Some(Plan::single(t))
    }
}
