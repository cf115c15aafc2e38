//! A plan: chained tau-G segments, rebuilt exactly from their 17-number parameters; or, while a
//! new plan waits out the radio's delay, the plan in force until a switch time and the new one
//! from then (MATH.md 6; the delay check in `drho.rs`).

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
    #[error("segment {index} starts at {start} s, a second switch (a plan switches at most once)")]
    Switches { index: usize, start: f64 },
    #[error("segment {index} switches at {start} s, before the plan starts ({first} s)")]
    SwitchBeforeStart { index: usize, start: f64, first: f64 },
}

/// Chained segments: each starts when the previous one ends. Before the first
/// and after the last, the segments' own extrapolations apply (constant velocity).
///
/// A plan may switch once: a segment that starts before the previous one ends begins a second
/// run, flown from its start on; the first run is flown until then (and is what the UAV flies
/// on if it drops the second: the committed plan, with the candidate after it).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    segments: Vec<Trajectory>,
    /// The first segment of the second run, if the plan switches.
    switch: Option<usize>,
}

impl Plan {
    /// The most segments a plan may have: a via point, and a route's turns and legs to the goal
    /// (two a corner, so routes of up to 30 corners).
    pub const MAX_SEGMENTS: usize = 64;

    pub fn single(t: Trajectory) -> Self {
        Plan { segments: vec![t], switch: None }
    }

    /// Validates and rebuilds from the wire form: one run of at most `MAX_SEGMENTS`, or two
    /// (a switch) of at most `MAX_SEGMENTS` each.
    pub fn from_params(params: &[TrajectoryParams]) -> Result<Self, PlanError> {
        if params.is_empty() || params.len() > 2 * Plan::MAX_SEGMENTS {
            return Err(PlanError::SegmentCount { got: params.len(), max: Plan::MAX_SEGMENTS });
        }
        let mut segments: Vec<Trajectory> = Vec::with_capacity(params.len());
        let mut switch = None;
        for (index, p) in params.iter().enumerate() {
            let t = Trajectory::new(*p).map_err(|source| PlanError::Segment { index, source })?;
            if let Some(prev) = segments.last() {
                let end = prev.t_end();
                let tolerance = 1e-9 * (1.0 + end.abs());
                if t.t_start() > end + tolerance {
                    return Err(PlanError::Gap { index, prev: index - 1, start: t.t_start(), end });
                }
                if t.t_start() < end - tolerance {
                    if switch.is_some() {
                        return Err(PlanError::Switches { index, start: t.t_start() });
                    }
                    let first = segments[0].t_start();
                    if t.t_start() < first {
                        return Err(PlanError::SwitchBeforeStart { index, start: t.t_start(), first });
                    }
                    switch = Some(index);
                }
            }
            segments.push(t);
        }
        let runs = match switch {
            Some(k) => [k, params.len() - k],
            None => [params.len(), 0],
        };
        if runs.iter().any(|&n| n > Plan::MAX_SEGMENTS) {
            return Err(PlanError::SegmentCount { got: runs[0].max(runs[1]), max: Plan::MAX_SEGMENTS });
        }
        Ok(Plan { segments, switch })
    }

    /// `committed` flown until `candidate` starts, then `candidate`: of `committed`, the run in
    /// force then (a committed plan that switched before is taken from its second run).
    pub fn switched(committed: &Plan, candidate: &Plan) -> Result<Self, PlanError> {
        let at = candidate.t_start();
        let from = committed.run_in_force(at);
        let params: Vec<TrajectoryParams> = from.iter().chain(candidate.segments.iter()).map(|s| *s.params()).collect();
        Plan::from_params(&params)
    }

    /// When the plan switches from its first run to its second, if it does.
    pub fn switch_time(&self) -> Option<f64> {
        self.switch.map(|k| self.segments[k].t_start())
    }

    /// The first run alone: the committed plan of a plan that switches.
    pub fn committed(&self) -> Option<Plan> {
        let k = self.switch?;
        Some(Plan { segments: self.segments[..k].to_vec(), switch: None })
    }

    /// The run flown at `t` and after, alone.
    pub fn from_time(&self, t: f64) -> Plan {
        Plan { segments: self.run_in_force(t).to_vec(), switch: None }
    }

    /// The segments of the last run: the candidate's of a plan that switches, else all of them.
    pub fn last_run(&self) -> &[Trajectory] {
        &self.segments[self.switch.unwrap_or(0)..]
    }

    fn run_in_force(&self, t: f64) -> &[Trajectory] {
        match self.switch {
            Some(k) if t >= self.segments[k].t_start() => &self.segments[k..],
            Some(k) => &self.segments[..k],
            None => &self.segments,
        }
    }

    /// Chained segments, validated as the wire form is.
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
        let run = if self.switch.is_none() { &self.segments[..] } else { self.run_in_force(t) };
        let n = run.len();
        if n == 1 {
            return &run[0];
        }
        run.iter().find(|s| t < s.t_end()).unwrap_or(&run[n - 1])
    }

    #[inline]
    pub fn state(&self, t: f64) -> State {
        self.segment_at(t).state(t)
    }

    /// The highest speed over the segments (exact, to about 1e-9 of each duration; over both runs
    /// whole when the plan switches: an upper bound).
    pub fn max_speed(&self) -> f64 {
        self.segments.iter().map(|s| s.max_speed().speed).fold(0.0, f64::max)
    }

    /// The largest |a| over the segments.
    pub fn max_acceleration(&self) -> f64 {
        self.segments.iter().map(|s| s.max_acceleration().value).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(t_start: f64, duration: f64, p0: [f64; 3], p_goal: [f64; 3]) -> TrajectoryParams {
        TrajectoryParams { t_start, duration, p0, v0: [0.0; 3], p_goal, v_goal: [0.0; 3], k: [0.4; 3] }
    }

    #[test]
    fn a_switching_plan_flies_its_first_run_until_the_switch_and_its_second_from_then() {
        let committed = Plan::from_params(&[leg(0.0, 10.0, [0.0; 3], [30.0, 0.0, -10.0])]).unwrap();
        let at = 4.0;
        let from = committed.state(at);
        let candidate = Plan::from_params(&[TrajectoryParams {
            t_start: at,
            duration: 8.0,
            p0: from.p.to_array(),
            v0: from.v.to_array(),
            p_goal: [0.0, 30.0, -10.0],
            v_goal: [0.0; 3],
            k: [0.4; 3],
        }])
        .unwrap();
        let both = Plan::switched(&committed, &candidate).unwrap();
        assert_eq!(both.switch_time(), Some(at));
        for t in [0.0, 1.0, 3.99] {
            assert_eq!(both.state(t), committed.state(t), "before the switch, at {t} s");
        }
        for t in [4.0, 6.0, 12.0, 20.0] {
            assert_eq!(both.state(t), candidate.state(t), "from the switch, at {t} s");
        }
        assert_eq!(both.committed().unwrap(), committed);
        assert_eq!(both.from_time(5.0), candidate);
        assert_eq!(both.from_time(1.0), committed);
        assert_eq!(both.last_run(), candidate.segments());
        // The wire form carries both runs and rebuilds the same plan.
        assert_eq!(Plan::from_params(&both.params()).unwrap(), both);
        // A plan that switched switches again from its second run.
        let later = candidate.from_time(6.0);
        let third = Plan::from_params(&[TrajectoryParams {
            t_start: 6.0,
            p0: later.state(6.0).p.to_array(),
            v0: later.state(6.0).v.to_array(),
            ..candidate.params()[0]
        }])
        .unwrap();
        let again = Plan::switched(&both, &third).unwrap();
        assert_eq!(again.committed().unwrap(), candidate);
    }

    #[test]
    fn a_plan_switches_at_most_once_and_never_before_it_starts() {
        let a = leg(0.0, 10.0, [0.0; 3], [30.0, 0.0, 0.0]);
        let b = leg(4.0, 10.0, [0.0; 3], [0.0, 30.0, 0.0]);
        let c = leg(6.0, 10.0, [0.0; 3], [0.0, 0.0, 30.0]);
        assert!(matches!(Plan::from_params(&[a, b, c]), Err(PlanError::Switches { index: 2, .. })));
        let early = leg(-1.0, 10.0, [0.0; 3], [0.0, 30.0, 0.0]);
        assert!(matches!(Plan::from_params(&[a, early]), Err(PlanError::SwitchBeforeStart { index: 1, .. })));
        let gap = leg(11.0, 10.0, [0.0; 3], [0.0, 30.0, 0.0]);
        assert!(matches!(Plan::from_params(&[a, gap]), Err(PlanError::Gap { index: 1, .. })));
        let chained = leg(10.0, 10.0, [30.0, 0.0, 0.0], [0.0, 30.0, 0.0]);
        assert_eq!(Plan::from_params(&[a, chained]).unwrap().switch_time(), None);
    }
}
