//! The onboard flight controller: geometric SE(3) tracking (Lee, Leok, McClamroch 2010) in NED.
//!
//! Position loop: PID on position with the reference's acceleration as
//! feed-forward, giving the desired force; its direction sets the desired
//! thrust axis (tilt limited) and the reference yaw the heading. Attitude
//! loop: the SO(3) error with the desired body rate taken from the change of
//! the desired attitude between steps. Integral action cancels the steady
//! drag-like tilt of the thrust that blade flapping causes in forward flight.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::mixer::{Command, RotorSpeeds, mix};
use crate::model::{QuadModel, QuadState};

/// What to follow at one instant: position, velocity, acceleration (feed-forward), heading.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Reference {
    pub p: DVec3,
    pub v: DVec3,
    pub a: DVec3,
    /// Heading, rad (0 = north, positive towards east).
    pub yaw: f64,
}

impl Reference {
    /// Hover at `p`, facing north.
    pub fn hover(p: DVec3) -> Self {
        Reference { p, ..Reference::default() }
    }
}

/// Controller gains and limits. Position gains are per unit mass (they multiply the mass).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gains {
    /// Position gain, 1/s² (per axis: horizontal, horizontal, vertical).
    pub kp: [f64; 3],
    /// Velocity gain, 1/s.
    pub kv: [f64; 3],
    /// Integral gain on position, 1/s³.
    pub ki: [f64; 3],
    /// Bound on the integral's contribution, m/s².
    pub integral_limit: f64,
    /// Attitude natural frequency, rad/s (roll, pitch, yaw).
    pub attitude_wn: [f64; 3],
    /// Attitude damping ratio.
    pub attitude_zeta: f64,
    /// Largest tilt of the thrust axis from vertical, rad.
    pub max_tilt: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            kp: [16.0, 16.0, 16.0],
            kv: [8.0, 8.0, 8.0],
            ki: [8.0, 8.0, 8.0],
            integral_limit: 3.0,
            attitude_wn: [30.0, 30.0, 6.0],
            attitude_zeta: 0.9,
            max_tilt: 35f64.to_radians(),
        }
    }
}

/// The controller's memory: the position integral and the last desired attitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    gains: Gains,
    integral: DVec3,
    last_rd: Option<DMat3>,
}

fn vee(m: DMat3) -> DVec3 {
    // m is skew-symmetric: [0 -z y; z 0 -x; -y x 0].
    DVec3::new(m.y_axis.z, m.z_axis.x, m.x_axis.y)
}

impl Controller {
    pub fn new(gains: Gains) -> Self {
        Controller { gains, integral: DVec3::ZERO, last_rd: None }
    }

    pub fn gains(&self) -> &Gains {
        &self.gains
    }

    /// Forgets the integral and the attitude history (a new flight).
    pub fn reset(&mut self) {
        self.integral = DVec3::ZERO;
        self.last_rd = None;
    }

    /// The thrust and torques that track `r` from state `s`, for a control period `dt`.
    pub fn command(&mut self, model: &QuadModel, s: &QuadState, r: &Reference, dt: f64) -> Command {
        let g = &self.gains;
        let p = model.params();
        let m = p.mass;
        let kp = DVec3::from_array(g.kp);
        let kv = DVec3::from_array(g.kv);
        let ki = DVec3::from_array(g.ki);
        let ep = s.p - r.p;
        let ev = s.v - r.v;
        // Anti-windup: the integral's contribution stays within its bound.
        self.integral += ep * dt;
        let cap = DVec3::splat(g.integral_limit) / ki.max(DVec3::splat(1e-9));
        self.integral = self.integral.clamp(-cap, cap);
        let acc = -kp * ep - kv * ev - ki * self.integral + r.a;
        // Desired force on the body from the rotors: m (acc - g e3).
        let mut force = m * (acc - DVec3::new(0.0, 0.0, p.g));
        // Never ask for downward thrust; limit the tilt by shrinking the horizontal part.
        force.z = force.z.min(-0.1 * m * p.g);
        let horiz = DVec3::new(force.x, force.y, 0.0);
        let max_h = -force.z * g.max_tilt.tan();
        if horiz.length() > max_h {
            let scaled = horiz * (max_h / horiz.length());
            force.x = scaled.x;
            force.y = scaled.y;
        }
        let rot = s.rotation();
        let b3 = -force.normalize();
        let thrust = force.dot(-rot.z_axis).max(0.0);
        let b1c = DVec3::new(r.yaw.cos(), r.yaw.sin(), 0.0);
        let b2 = b3.cross(b1c).normalize();
        let b1 = b2.cross(b3);
        let rd = DMat3::from_cols(b1, b2, b3);
        // Desired body rate from the change of the desired attitude over one period.
        let omega_d = match self.last_rd {
            Some(prev) if dt > 0.0 => vee(prev.transpose() * rd - rd.transpose() * prev) / (2.0 * dt),
            _ => DVec3::ZERO,
        };
        self.last_rd = Some(rd);
        let er = 0.5 * vee(rd.transpose() * rot - rot.transpose() * rd);
        let ew = s.omega - rot.transpose() * rd * omega_d;
        let j = model.inertia();
        let wn = DVec3::from_array(g.attitude_wn);
        let kr = j * wn * wn;
        let kw = j * 2.0 * g.attitude_zeta * wn;
        let torque = -kr * er - kw * ew + s.omega.cross(j * s.omega);
        Command { thrust, torque }
    }

    /// [`Controller::command`] followed by the mixer.
    pub fn rotors(&mut self, model: &QuadModel, s: &QuadState, r: &Reference, dt: f64) -> RotorSpeeds {
        let cmd = self.command(model, s, r, dt);
        mix(model, &cmd)
    }
}
