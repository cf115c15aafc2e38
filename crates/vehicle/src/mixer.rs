//! The toolbox mixer: total thrust and body torques to rotor speeds, clipped to the rotor limits.

use crate::model::QuadModel;

/// What the flight controller asks of the rotors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Total thrust magnitude along -body z, N.
    pub thrust: f64,
    /// Body torques (roll, pitch, yaw), N·m.
    pub torque: glam::DVec3,
}

/// Rotor speeds (magnitudes, rad/s) and whether any had to be clipped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorSpeeds {
    pub w: [f64; 4],
    pub saturated: bool,
}

/// Inverts τ_roll = d b (ω4² - ω2²), τ_pitch = d b (ω1² - ω3²),
/// τ_yaw = k (ω1² - ω2² + ω3² - ω4²), T = b Σ ω², then clips ω² to [ω_min², ω_max²].
pub fn mix(model: &QuadModel, cmd: &Command) -> RotorSpeeds {
    let p = model.params();
    let (b, k, d) = (model.b(), model.k(), p.d);
    let total = cmd.thrust / b;
    let yaw = cmd.torque.z / k;
    let roll = cmd.torque.x / (d * b);
    let pitch = cmd.torque.y / (d * b);
    let odd = (total + yaw) / 2.0; // ω1² + ω3²
    let even = (total - yaw) / 2.0; // ω2² + ω4²
    let w2 = [(odd + pitch) / 2.0, (even - roll) / 2.0, (odd - pitch) / 2.0, (even + roll) / 2.0];
    let (lo, hi) = (p.rotor_min * p.rotor_min, p.rotor_max * p.rotor_max);
    let mut saturated = false;
    let w = w2.map(|x| {
        let c = if x.is_nan() { lo } else { x.clamp(lo, hi) };
        saturated |= c != x;
        c.sqrt()
    });
    RotorSpeeds { w, saturated }
}
