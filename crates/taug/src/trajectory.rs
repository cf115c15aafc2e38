//! The 4D trajectory (MATH.md section 3): three tau-G axes sharing one duration and start time.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::axis::{Axis, AxisJet};
use crate::error::{AxisName, TrajectoryError};

/// The 17 numbers from which anyone rebuilds a trajectory exactly.
///
/// This is what a UAV broadcasts: never sampled points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryParams {
    /// Absolute start time, s.
    pub t_start: f64,
    /// Duration T, s; the goal state is reached at `t_start + duration`.
    pub duration: f64,
    pub p0: [f64; 3],
    pub v0: [f64; 3],
    pub p_goal: [f64; 3],
    pub v_goal: [f64; 3],
    /// Coupling coefficients (kx, ky, kz).
    pub k: [f64; 3],
}

impl TrajectoryParams {
    /// Number of values in the flat form.
    pub const LEN: usize = 17;

    /// The flat form: `[t_start, T, p0 (3), v0 (3), pT (3), vT (3), k (3)]`.
    pub fn to_array(&self) -> [f64; 17] {
        let mut a = [0.0; 17];
        a[0] = self.t_start;
        a[1] = self.duration;
        a[2..5].copy_from_slice(&self.p0);
        a[5..8].copy_from_slice(&self.v0);
        a[8..11].copy_from_slice(&self.p_goal);
        a[11..14].copy_from_slice(&self.v_goal);
        a[14..17].copy_from_slice(&self.k);
        a
    }

    /// Inverse of [`TrajectoryParams::to_array`].
    pub fn from_array(a: [f64; 17]) -> Self {
        let v3 = |i: usize| [a[i], a[i + 1], a[i + 2]];
        TrajectoryParams {
            t_start: a[0],
            duration: a[1],
            p0: v3(2),
            v0: v3(5),
            p_goal: v3(8),
            v_goal: v3(11),
            k: v3(14),
        }
    }
}

/// Position, velocity and acceleration at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    pub p: DVec3,
    pub v: DVec3,
    pub a: DVec3,
}

/// The largest value of a quantity on a segment (e.g. |a|): absolute time and value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    pub t: f64,
    pub value: f64,
}

/// The highest speed on a segment: absolute time and value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedPeak {
    pub t: f64,
    pub speed: f64,
}

/// A validated 4D trajectory.
///
/// Times are absolute. Before `t_start` the start state is extrapolated with
/// constant velocity v0; after `t_start + T` the goal state moves on with the
/// constant goal velocity vT (a = 0): a UAV that reaches a moving target keeps
/// going with it until its next plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory {
    params: TrajectoryParams,
    axes: [Axis; 3],
}

impl Trajectory {
    pub fn new(params: TrajectoryParams) -> Result<Self, TrajectoryError> {
        if !params.t_start.is_finite() {
            return Err(TrajectoryError::StartTime(params.t_start));
        }
        let axis = |name: AxisName| {
            let i = name.index();
            Axis::new(params.p0[i], params.v0[i], params.p_goal[i], params.v_goal[i], params.duration, params.k[i])
                .map_err(|source| TrajectoryError::Axis { axis: name, source })
        };
        Ok(Trajectory { params, axes: [axis(AxisName::X)?, axis(AxisName::Y)?, axis(AxisName::Z)?] })
    }

    /// Rebuilds from the 17-number flat form.
    pub fn from_array(a: [f64; 17]) -> Result<Self, TrajectoryError> {
        Trajectory::new(TrajectoryParams::from_array(a))
    }

    pub fn params(&self) -> &TrajectoryParams {
        &self.params
    }

    pub fn axis(&self, name: AxisName) -> &Axis {
        &self.axes[name.index()]
    }

    pub fn t_start(&self) -> f64 {
        self.params.t_start
    }

    pub fn duration(&self) -> f64 {
        self.params.duration
    }

    /// Absolute time of arrival at the goal state.
    pub fn t_end(&self) -> f64 {
        self.params.t_start + self.params.duration
    }

    /// State at absolute time `t`.
    #[inline]
    pub fn state(&self, t: f64) -> State {
        let local = t - self.params.t_start;
        let [ax, ay, az] = &self.axes;
        let (x, y, z) = (ax.state(local), ay.state(local), az.state(local));
        State { p: DVec3::new(x.x, y.x, z.x), v: DVec3::new(x.v, y.v, z.v), a: DVec3::new(x.a, y.a, z.a) }
    }

    /// Each axis's state at absolute time `t` with its derivatives with respect to that axis's k,
    /// start position and goal position ([`Axis::jet`]).
    pub fn jet(&self, t: f64) -> [AxisJet; 3] {
        let local = t - self.params.t_start;
        let [ax, ay, az] = &self.axes;
        [ax.jet(local), ay.jet(local), az.jet(local)]
    }

    /// A conservative closed-form bound on the speed over the segment: the norm of the per-axis maxima.
    pub fn speed_bound(&self) -> f64 {
        self.axes.iter().map(|a| a.max_abs_velocity().v.powi(2)).sum::<f64>().sqrt()
    }

    /// The highest speed |v(t)| on [t_start, t_start + T].
    ///
    /// |v|² has no closed-form maximiser in 3D; this brackets it on a grid
    /// seeded with the per-axis closed-form extremum times and refines each
    /// local maximum by golden-section search to about 1e-9 of T.
    pub fn max_speed(&self) -> SpeedPeak {
        match self.max_speed_within(f64::INFINITY) {
            Some(peak) => peak,
            None => SpeedPeak { t: self.params.t_start, speed: f64::NAN },
        }
    }

    /// [`Trajectory::max_speed`], or None as soon as some time's speed is found above `limit`
    /// (then so is the peak): a search for a segment within limits drops one without refining.
    pub fn max_speed_within(&self, limit: f64) -> Option<SpeedPeak> {
        let mut seeds = [0.0f64; 6];
        let mut n = 0;
        for axis in &self.axes {
            for e in axis.velocity_extrema().iter() {
                seeds[n] = e.t;
                n += 1;
            }
        }
        let (t, s) = self.peak(|t| self.state_local(t).v.length_squared(), &seeds[..n], limit * limit)?;
        Some(SpeedPeak { t: self.params.t_start + t, speed: s.sqrt() })
    }

    /// The largest |a(t)| on [t_start, t_start + T] (the left limit at T), found like the speed's
    /// peak: a grid refined by golden-section search around each local maximum.
    pub fn max_acceleration(&self) -> Peak {
        let (t, a2) =
            self.peak(|t| self.state_local(t).a.length_squared(), &[], f64::INFINITY).unwrap_or((0.0, f64::NAN));
        Peak { t: self.params.t_start + t, value: a2.sqrt() }
    }

    /// The largest `measure(a(t))` on the segment, found like [`Trajectory::max_acceleration`]'s
    /// peak: for limits that are not a plain |a| (a vehicle that climbs less hard than it
    /// turns).
    pub fn max_acceleration_by(&self, measure: impl Fn(DVec3) -> f64) -> Peak {
        self.max_acceleration_by_within(measure, f64::INFINITY)
            .unwrap_or(Peak { t: self.params.t_start, value: f64::NAN })
    }

    /// [`Trajectory::max_acceleration_by`], or None as soon as some time's measure is found above
    /// `limit`.
    pub fn max_acceleration_by_within(&self, measure: impl Fn(DVec3) -> f64, limit: f64) -> Option<Peak> {
        let (t, m) = self.peak(|t| measure(self.state_local(t).a), &[], limit)?;
        Some(Peak { t: self.params.t_start + t, value: m })
    }

    /// The maximum of `f` over local time [0, T]: a grid of 24 steps plus `seeds`, every local
    /// maximum of it refined (two peaks of nearly equal height are common). None once a value
    /// above `limit` is seen (on the grid, before any refining, or refined).
    fn peak(&self, f: impl Fn(f64) -> f64, seeds: &[f64], limit: f64) -> Option<(f64, f64)> {
        const GRID: usize = 24;
        let duration = self.params.duration;
        let mut times = [0.0f64; GRID + 1 + 6];
        let mut n = 0;
        for i in 0..=GRID {
            times[n] = duration * i as f64 / GRID as f64;
            n += 1;
        }
        for &t in seeds.iter().take(6) {
            times[n] = t;
            n += 1;
        }
        let times = &mut times[..n];
        times.sort_by(f64::total_cmp);
        let mut values = [0.0f64; GRID + 1 + 6];
        for (v, &t) in values.iter_mut().zip(times.iter()) {
            *v = f(t);
            if *v > limit {
                return None;
            }
        }
        let (mut t, mut s) = (times[0], values[0]);
        for i in 0..n {
            let left = if i > 0 { values[i - 1] } else { f64::NEG_INFINITY };
            let right = if i + 1 < n { values[i + 1] } else { f64::NEG_INFINITY };
            if values[i] >= left && values[i] >= right {
                let lo = times[i.saturating_sub(1)];
                let hi = times[(i + 1).min(n - 1)];
                let (ti, si) = golden_max(&f, lo, hi, (times[i], values[i]));
                if si > limit {
                    return None;
                }
                if si > s {
                    (t, s) = (ti, si);
                }
            }
        }
        Some((t, s))
    }

    /// The state at local time `t` (at T the acceleration is its left limit).
    #[inline]
    fn state_local(&self, local: f64) -> State {
        let [ax, ay, az] = &self.axes;
        let (x, y, z) = (ax.state(local), ay.state(local), az.state(local));
        State { p: DVec3::new(x.x, y.x, z.x), v: DVec3::new(x.v, y.v, z.v), a: DVec3::new(x.a, y.a, z.a) }
    }

    /// Samples at absolute times `t_start + t` for the local times of [`sample_times`].
    pub fn sample(&self, dt: f64) -> impl Iterator<Item = (f64, State)> + '_ {
        sample_times(self.params.duration, dt).map(move |t| {
            let abs = self.params.t_start + t;
            (abs, self.state(abs))
        })
    }
}

/// Golden-section maximisation of `f` on [lo, hi], never worse than the seed value.
fn golden_max(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, seed: (f64, f64)) -> (f64, f64) {
    const INV_PHI: f64 = 0.618_033_988_749_895;
    let (mut best_t, mut best) = seed;
    let mut c = hi - INV_PHI * (hi - lo);
    let mut d = lo + INV_PHI * (hi - lo);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..40 {
        if fc > fd {
            hi = d;
            d = c;
            fd = fc;
            c = hi - INV_PHI * (hi - lo);
            fc = f(c);
        } else {
            lo = c;
            c = d;
            fc = fd;
            d = lo + INV_PHI * (hi - lo);
            fd = f(d);
        }
    }
    for (t, v) in [(c, fc), (d, fd)] {
        if v > best {
            best = v;
            best_t = t;
        }
    }
    (best_t, best)
}

/// Local sampling times 0, dt, 2 dt, ... up to and including T.
///
/// Each time is `i * dt` (not accumulated). When T is a multiple of dt (to
/// 1e-9 relative) the last sample is exactly T; otherwise T is appended as a
/// final, shorter step. A non-positive or non-finite `dt` yields only 0 and T.
pub fn sample_times(duration: f64, dt: f64) -> impl Iterator<Item = f64> {
    let (n, tail) = if dt > 0.0 && dt.is_finite() && duration > 0.0 {
        let ratio = duration / dt;
        let n = (ratio + 1e-9 * ratio.max(1.0)).floor();
        let on_grid = (ratio - n).abs() <= 1e-9 * ratio.max(1.0);
        (n as u64, !on_grid)
    } else {
        (1, false)
    };
    let step = if dt > 0.0 && dt.is_finite() { dt } else { duration };
    (0..=n).map(move |i| if i == n && !tail { duration } else { i as f64 * step }).chain(tail.then_some(duration))
}
