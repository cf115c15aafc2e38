//! A plan: one to three chained tau-G segments, rebuilt exactly from their 17-number parameters.

use taug::{State, Trajectory, TrajectoryError, TrajectoryParams};

/// Why a plan cannot be built from parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("a plan needs 1 to {max} segments, got {got}")]
    SegmentCount { got: usize, max: usize },
    #[error("segment {index}: {source}")]
    Segment {
        index: usize,
        #[source]
        source: TrajectoryError,
    },
    #[error("segment {index} starts at {start} s, not where segment {prev} ends ({end} s)")]
    Gap { index: usize, prev: usize, start: f64, end: f64 },
}

/// Chained segments: each starts when the previous one ends. Before the first
/// and after the last, the segments' own extrapolations apply (constant velocity).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    segments: Vec<Trajectory>,
}

impl Plan {
    /// The most segments a plan may have: a via point, and a route's turns and legs to the goal
    /// (two a corner, so routes of up to 30 corners).
    pub const MAX_SEGMENTS: usize = 64;

    pub fn single(t: Trajectory) -> Self {
        Plan { segments: vec![t] }
    }

    /// Validates and rebuilds from the wire form.
    pub fn from_params(params: &[TrajectoryParams]) -> Result<Self, PlanError> {
        if params.is_empty() || params.len() > Plan::MAX_SEGMENTS {
            return Err(PlanError::SegmentCount { got: params.len(), max: Plan::MAX_SEGMENTS });
        }
        let mut segments = Vec::with_capacity(params.len());
        for (index, p) in params.iter().enumerate() {
            let t = Trajectory::new(*p).map_err(|source| PlanError::Segment { index, source })?;
            if let Some(prev) = segments.last() {
                let prev: &Trajectory = prev;
                let end = prev.t_end();
                if (t.t_start() - end).abs() > 1e-9 * (1.0 + end.abs()) {
                    return Err(PlanError::Gap { index, prev: index - 1, start: t.t_start(), end });
                }
            }
            segments.push(t);
        }
        Ok(Plan { segments })
    }

    pub fn from_segments(segments: Vec<Trajectory>) -> Result<Self, PlanError> {
        let params: Vec<TrajectoryParams> = segments.iter().map(|s| *s.params()).collect();
        Plan::from_params(&params)
    }

    pub fn params(&self) -> Vec<TrajectoryParams> {
        self.segments.iter().map(|s| *s.params()).collect()
    }

    pub fn segments(&self) -> &[Trajectory] {
        &self.segments
    }

    pub fn t_start(&self) -> f64 {
        self.segments[0].t_start()
    }

    pub fn t_end(&self) -> f64 {
        self.segments[self.segments.len() - 1].t_end()
    }

    /// The segment that is flown at `t`.
    #[inline]
    pub fn segment_at(&self, t: f64) -> &Trajectory {
        let n = self.segments.len();
        if n == 1 {
            return &self.segments[0];
        }
        self.segments.iter().find(|s| t < s.t_end()).unwrap_or(&self.segments[n - 1])
    }

    #[inline]
    pub fn state(&self, t: f64) -> State {
        self.segment_at(t).state(t)
    }

    /// The highest speed over the segments (exact, to about 1e-9 of each duration).
    pub fn max_speed(&self) -> f64 {
        self.segments.iter().map(|s| s.max_speed().speed).fold(0.0, f64::max)
    }

    /// The largest |a| over the segments.
    pub fn max_acceleration(&self) -> f64 {
        self.segments.iter().map(|s| s.max_acceleration().value).fold(0.0, f64::max)
    }
}
