//! Flying one vehicle along a reference and measuring how well it follows: the "can it fly this?" check.

use serde::Serialize;

use crate::controller::{Gains, Reference};
use crate::model::QuadState;
use crate::params::QuadParams;
use crate::vehicle::Vehicle;

/// How a flight went against its reference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrackReport {
    /// RMS of |p - p_ref| over every step, m.
    pub rms_position_error_m: f64,
    pub max_position_error_m: f64,
    /// |p - p_ref| and |v - v_ref| at the end time.
    pub arrival_position_error_m: f64,
    pub arrival_velocity_error_mps: f64,
    pub max_velocity_error_mps: f64,
    pub max_rotor_speed_rad_s: f64,
    pub min_rotor_speed_rad_s: f64,
    /// Fraction of steps on which the mixer clipped a rotor.
    pub rotor_saturated_fraction: f64,
    pub max_tilt_deg: f64,
    pub steps: u64,
    pub physics_step_s: f64,
}

/// Why a flight could not be run.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TrackError {
    #[error("physics step {0} s must be positive and finite")]
    Step(f64),
    #[error("time span [{0}, {1}] is empty or not finite")]
    Span(f64, f64),
    #[error("the vehicle state became non-finite at t = {0} s")]
    Diverged(f64),
    #[error(transparent)]
    Params(#[from] crate::params::ParamError),
}

/// Flies from `initial` at `t0` to `t_end`, following `reference(t)`, with physics step `dt`.
pub fn track(
    params: QuadParams,
    gains: Gains,
    initial: QuadState,
    reference: impl Fn(f64) -> Reference,
    t0: f64,
    t_end: f64,
    dt: f64,
) -> Result<TrackReport, TrackError> {
    params.validate()?;
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(TrackError::Step(dt));
    }
    if !(t0.is_finite() && t_end.is_finite() && t_end > t0) {
        return Err(TrackError::Span(t0, t_end));
    }
    let mut vehicle = Vehicle::new(params, gains, initial);
    let steps = ((t_end - t0) / dt).round().max(1.0) as u64;
    let (mut sum2, mut max_e, mut max_ev) = (0.0f64, 0.0f64, 0.0f64);
    let (mut w_max, mut w_min, mut sat, mut tilt) = (0.0f64, f64::INFINITY, 0u64, 0.0f64);
    for i in 0..steps {
        let t = t0 + i as f64 * dt;
        let r = reference(t);
        vehicle.step(&r, dt);
        let s = vehicle.state();
        if !s.is_finite() {
            return Err(TrackError::Diverged(t + dt));
        }
        let r_next = reference(t + dt);
        let e = (s.p - r_next.p).length();
        sum2 += e * e;
        max_e = max_e.max(e);
        max_ev = max_ev.max((s.v - r_next.v).length());
        let info = vehicle.last_step();
        for w in info.rotors {
            w_max = w_max.max(w);
            w_min = w_min.min(w);
        }
        sat += u64::from(info.saturated);
        tilt = tilt.max((s.pitch.cos() * s.roll.cos()).clamp(-1.0, 1.0).acos());
    }
    let end = vehicle.state();
    let r_end = reference(t0 + steps as f64 * dt);
    Ok(TrackReport {
        rms_position_error_m: (sum2 / steps as f64).sqrt(),
        max_position_error_m: max_e,
        arrival_position_error_m: (end.p - r_end.p).length(),
        arrival_velocity_error_mps: (end.v - r_end.v).length(),
        max_velocity_error_mps: max_ev,
        max_rotor_speed_rad_s: w_max,
        min_rotor_speed_rad_s: w_min,
        rotor_saturated_fraction: sat as f64 / steps as f64,
        max_tilt_deg: tilt.to_degrees(),
        steps,
        physics_step_s: dt,
    })
}
