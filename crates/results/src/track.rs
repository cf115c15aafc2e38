//! The 10 Hz track of every vehicle (the rows of `track.csv`), and the progress a run reports as it goes.

use serde::{Deserialize, Serialize};

/// One vehicle's state in the 10 Hz track (NED, m and m/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackPoint {
    pub p: [f64; 3],
    pub v: [f64; 3],
    /// Where its plan (or hover point) wanted it, and how fast.
    pub p_ref: [f64; 3],
    pub v_ref: [f64; 3],
}

/// One 10 Hz sample of every vehicle, in the order of the run's UAVs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub t: f64,
    pub uavs: Vec<TrackPoint>,
}

/// Progress reported about once per simulated second (world-sim prints it as one JSON line).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Simulated time now, and when the mission ends, s.
    pub t: f64,
    pub end: f64,
    /// Local problems solved so far, over all UAVs.
    pub replans: u64,
    /// The smallest separation so far; None before two UAVs have been compared.
    #[serde(rename = "min_separation_m")]
    pub min_separation: Option<f64>,
}
