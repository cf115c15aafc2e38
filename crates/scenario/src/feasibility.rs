//! The least time a leg of a mission can take within the vehicle's limits: a lower bound that no
//! planner can beat, so a deadline below it is an error in the config, not a planning failure.

pub use route::bound::{PointMass as Limits, least_time, least_time_along};
use vehicle::QuadParams;

use crate::config::Params;

/// The share of the rotors' full thrust a plan may ask for: the rest steers (attitude torques
/// come from differences in rotor speed, and a rotor at its limit gives none).
pub const THRUST_HEADROOM: f64 = 0.9;

/// The highest v_max a mission may set, m/s: the vehicle's tracking is tested up to it
/// (crates/vehicle/tests/tracking.rs).
pub const TRACKED_SPEED: f64 = 30.0;

/// The largest acceleration the vehicle gives in level flight, m/s²: its thrust at
/// [`THRUST_HEADROOM`] holds the weight and pushes sideways, g sqrt(h² - 1) with h the headroom
/// times the thrust-to-weight ratio, and the controller tilts at most `max_tilt` (rad), g
/// tan(tilt). Corke's quadrotor: 6.75 m/s² (thrust; the default tilt limit of 35° gives 6.87).
/// A plan asking more lags behind it.
pub fn level_accel_max(vehicle: &QuadParams, max_tilt: f64) -> f64 {
    let lift = THRUST_HEADROOM * vehicle.thrust_to_weight();
    let by_thrust = if lift > 1.0 { (lift * lift - 1.0).sqrt() } else { 0.0 };
    vehicle.g * by_thrust.min(max_tilt.tan())
}

/// The mission's limits for this vehicle: a climb gets what the rotors leave with
/// [`THRUST_HEADROOM`], (headroom x thrust-to-weight - 1) g, within a_max. Corke's quadrotor
/// (1.35) climbs at 2.1 m/s² at most where it turns at 3; at all of its thrust a 2.9 m/s²
/// climb saturated the rotors and lagged its plan by 0.55 m.
pub fn limits_of(params: &Params, vehicle: &QuadParams) -> Limits {
    let up = (THRUST_HEADROOM * vehicle.thrust_to_weight() - 1.0) * vehicle.g;
    Limits { v_max: params.v_max, a_max: params.a_max, a_climb: up.clamp(0.05 * params.a_max, params.a_max) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_climb_limit_is_what_the_rotors_leave_within_a_max() {
        let (p, mut v) = (Params::default(), QuadParams::default());
        // Corke's quadrotor: thrust-to-weight 1.35, so (0.9 x 1.35 - 1) g = 2.1 m/s².
        let up = limits_of(&p, &v).a_climb;
        assert!((up - 2.10).abs() < 0.01, "{up}");
        // Rotors with thrust to spare: no bound beyond a_max.
        v.rotor_max = 2000.0;
        assert_eq!(limits_of(&p, &v).a_climb, p.a_max);
    }
}
