//! Corke's quadrotor parameters (mdl_quadrotor.m), every one, and the quantities derived from them.

use serde::{Deserialize, Serialize};

/// The physical parameters of the quadrotor, SI units, NED body frame.
///
/// Defaults are Corke's `mdl_quadrotor.m`. The rotor-speed limits are the
/// toolbox mixer's; a mission config may change them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuadParams {
    /// Gravity, m/s².
    pub g: f64,
    /// Air density, kg/m³.
    pub rho: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Diagonal of the inertia tensor, kg·m².
    pub inertia: [f64; 3],
    /// Rotor plane height above the centre of gravity (z down, so negative is above), m.
    pub h: f64,
    /// Arm length, m.
    pub d: f64,
    /// Blades per rotor.
    pub nb: f64,
    /// Rotor radius, m.
    pub r: f64,
    /// Blade chord, m.
    pub c: f64,
    /// Blade mass, kg.
    pub mb: f64,
    /// Clip mass, kg.
    pub mc: f64,
    /// Clip offset, m.
    pub ec: f64,
    /// Thrust coefficient.
    pub ct: f64,
    /// Blade root angle, rad.
    pub theta0: f64,
    /// Blade tip angle, rad.
    pub theta_t: f64,
    /// Lift slope.
    pub a: f64,
    /// Mixer's lowest rotor speed, rad/s (a stopped rotor is an error in the toolbox).
    pub rotor_min: f64,
    /// Mixer's highest rotor speed, rad/s.
    pub rotor_max: f64,
}

impl Default for QuadParams {
    fn default() -> Self {
        QuadParams::corke()
    }
}

impl QuadParams {
    /// The toolbox's quadrotor.
    pub fn corke() -> Self {
        QuadParams {
            g: 9.81,
            rho: 1.184,
            mass: 4.0,
            inertia: [0.082, 0.082, 0.149],
            h: -0.007,
            d: 0.315,
            nb: 2.0,
            r: 0.165,
            c: 0.018,
            mb: 0.005,
            mc: 0.010,
            ec: 0.004,
            ct: 0.0048,
            theta0: 14.6f64.to_radians(),
            theta_t: 6.8f64.to_radians(),
            a: 5.5,
            rotor_min: 5.0,
            rotor_max: 1000.0,
        }
    }

    /// Torque coefficient Cq = Ct sqrt(Ct / 2).
    pub fn cq(&self) -> f64 {
        self.ct * (self.ct / 2.0).sqrt()
    }

    /// Rotor disc area A = π r².
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.r * self.r
    }

    /// Thrust constant: T = b ω², b = Ct ρ A r².
    pub fn thrust_coef(&self) -> f64 {
        self.ct * self.rho * self.area() * self.r * self.r
    }

    /// Drag-torque constant: Q = k ω², k = Cq ρ A r³.
    pub fn torque_coef(&self) -> f64 {
        self.cq() * self.rho * self.area() * self.r.powi(3)
    }

    /// Lock number γ = ρ a c r⁴ / (Ib + Ic).
    pub fn lock_number(&self) -> f64 {
        let ib = self.mb * (self.r - self.ec).powi(2) / 4.0;
        let ic = self.mc * self.ec * self.ec / 4.0;
        self.rho * self.a * self.c * self.r.powi(4) / (ib + ic)
    }

    /// θ1 = θt - θ0, the blade twist.
    pub fn theta1(&self) -> f64 {
        self.theta_t - self.theta0
    }

    /// Rotor speed at which the four rotors hold the weight: sqrt(M g / (4 b)).
    pub fn hover_rotor_speed(&self) -> f64 {
        (self.mass * self.g / (4.0 * self.thrust_coef())).sqrt()
    }

    /// Thrust of all four rotors at their top speed, over the weight.
    pub fn thrust_to_weight(&self) -> f64 {
        4.0 * self.thrust_coef() * self.rotor_max * self.rotor_max / (self.mass * self.g)
    }

    /// Why these parameters cannot be flown, if they cannot.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive = [
            ("g", self.g),
            ("rho", self.rho),
            ("mass", self.mass),
            ("inertia[0]", self.inertia[0]),
            ("inertia[1]", self.inertia[1]),
            ("inertia[2]", self.inertia[2]),
            ("d", self.d),
            ("r", self.r),
            ("c", self.c),
            ("mb", self.mb),
            ("ct", self.ct),
            ("a", self.a),
            ("rotor_min", self.rotor_min),
        ];
        for (name, value) in positive {
            if !(value > 0.0 && value.is_finite()) {
                return Err(ParamError { field: name, value, why: "must be positive and finite" });
            }
        }
        if !(self.rotor_max > self.rotor_min && self.rotor_max.is_finite()) {
            return Err(ParamError { field: "rotor_max", value: self.rotor_max, why: "must be above rotor_min" });
        }
        if self.thrust_to_weight() <= 1.0 {
            return Err(ParamError {
                field: "rotor_max",
                value: self.rotor_max,
                why: "gives a thrust-to-weight ratio of 1 or less: the vehicle cannot hover",
            });
        }
        Ok(())
    }
}

/// A parameter that cannot be flown.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("vehicle parameter {field} = {value} {why}")]
pub struct ParamError {
    pub field: &'static str,
    pub value: f64,
    pub why: &'static str,
}
