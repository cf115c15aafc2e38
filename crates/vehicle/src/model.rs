//! The rigid-body dynamics of Corke's quadrotor (quadrotor_dynamics.m) with blade flapping, and RK4.
//!
//! Conventions, chosen once and proved by the tests in `tests/physics.rs`:
//!
//! - World frame NED (z down); body frame x forward, y right, z down.
//! - Attitude as Z-Y-X Euler angles, R = Rz(yaw) Ry(pitch) Rx(roll) (Corke's
//!   n = (φ, θ, ψ) = (yaw, pitch, roll)); the angular velocity is in the body frame.
//! - Rotor i sits at D_i = [d cos θ_i, d sin θ_i, h], θ_i = (i - 1) π/2: rotor 1
//!   forward, numbered clockwise seen from above. Rotors 1 and 3 spin
//!   counter-clockwise seen from above (negative about body z), rotors 2 and 4
//!   clockwise; the rotor speeds passed around are magnitudes and the spin sign
//!   is applied here.
//! - A rotor's thrust torque is the physical D_i × T_i. (The MATLAB file writes
//!   T_i × D_i; with the toolbox mixer's signs that pitches the wrong way, which
//!   is why the Python port flips the torque terms.) Its drag torque is
//!   Q_i = -k ω_i |ω_i| e3 with ω_i signed, so speeding up rotors 1 and 3 yaws
//!   the body clockwise (positive yaw), as the mixer's τ_yaw = k(ω1² - ω2² + ω3² - ω4²) says.
//! - Blade flapping uses the hub's velocity in the body frame, o × D_i + Rᵀ v.
//!   (The MATLAB file adds the world-frame v to a body-frame term; the two agree
//!   at zero yaw.) The advance ratio μ is capped at 0.9, inside the model's
//!   range (its denominator 1 - μ²/2 vanishes at √2); it only bites near the
//!   mixer's 5 rad/s floor.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::params::QuadParams;

/// The 12 states: position and velocity in the world frame, Euler angles, body rates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct QuadState {
    /// Position, world NED, m.
    pub p: DVec3,
    /// Velocity, world NED, m/s.
    pub v: DVec3,
    /// Yaw φ, pitch θ, roll ψ, rad.
    pub yaw: f64,
    pub pitch: f64,
    pub roll: f64,
    /// Angular velocity in the body frame (p, q, r), rad/s.
    pub omega: DVec3,
}

impl QuadState {
    /// At rest, level, at `p`.
    pub fn at_rest(p: DVec3) -> Self {
        QuadState { p, ..QuadState::default() }
    }

    /// Flying at `p`, `v` with the attitude whose thrust gives acceleration `a` at heading `yaw`
    /// (zero body rates): the state a trajectory's start implies, so a flight starts without a jump.
    pub fn trimmed(p: DVec3, v: DVec3, a: DVec3, yaw: f64, g: f64) -> Self {
        let force = a - DVec3::new(0.0, 0.0, g);
        // Body z (down) opposes the force; express it in the heading frame.
        let b3 = -force.normalize_or(DVec3::new(0.0, 0.0, -1.0));
        let (sy, cy) = yaw.sin_cos();
        let h = DVec3::new(cy * b3.x + sy * b3.y, -sy * b3.x + cy * b3.y, b3.z);
        let roll = (-h.y).clamp(-1.0, 1.0).asin();
        let pitch = h.x.atan2(h.z);
        QuadState { p, v, yaw, pitch, roll, omega: DVec3::ZERO }
    }

    /// Body-to-world rotation R = Rz(yaw) Ry(pitch) Rx(roll).
    pub fn rotation(&self) -> DMat3 {
        rotation(self.yaw, self.pitch, self.roll)
    }

    fn add_scaled(&self, d: &Derivative, h: f64) -> QuadState {
        QuadState {
            p: self.p + d.p * h,
            v: self.v + d.v * h,
            yaw: self.yaw + d.euler.x * h,
            pitch: self.pitch + d.euler.y * h,
            roll: self.roll + d.euler.z * h,
            omega: self.omega + d.omega * h,
        }
    }

    pub fn is_finite(&self) -> bool {
        self.p.is_finite()
            && self.v.is_finite()
            && self.omega.is_finite()
            && self.yaw.is_finite()
            && self.pitch.is_finite()
            && self.roll.is_finite()
    }
}

/// R = Rz(yaw) Ry(pitch) Rx(roll).
pub fn rotation(yaw: f64, pitch: f64, roll: f64) -> DMat3 {
    rotation_from(sin_cos(yaw), sin_cos(pitch), sin_cos(roll))
}

/// (sin x, cos x): Taylor series to double precision for |x| < 0.25 (flapping and tilt
/// angles nearly always are), the library otherwise. Three times faster on the hot path.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= 0.25 {
        return x.sin_cos();
    }
    // Horner in x² with the Taylor coefficients; truncation below 3e-18 relative at |x| = 0.25.
    const S: [f64; 7] =
        [1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0, -1.0 / 39916800.0, 1.0 / 6227020800.0];
    const C: [f64; 8] = [
        1.0,
        -1.0 / 2.0,
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40320.0,
        -1.0 / 3628800.0,
        1.0 / 479001600.0,
        -1.0 / 87178291200.0,
    ];
    let x2 = x * x;
    // Below 1/32 (blade flapping angles, mostly) the first four and five terms suffice: the
    // next ones are under 3e-18 relative.
    if x.abs() < 0.03125 {
        let s = x * (S[0] + x2 * (S[1] + x2 * (S[2] + x2 * S[3])));
        let c = C[0] + x2 * (C[1] + x2 * (C[2] + x2 * (C[3] + x2 * C[4])));
        return (s, c);
    }
    let s = x * S.iter().rev().fold(0.0, |acc, &k| acc * x2 + k);
    let c = C.iter().rev().fold(0.0, |acc, &k| acc * x2 + k);
    (s, c)
}

#[inline]
fn rotation_from((sf, cf): (f64, f64), (st, ct): (f64, f64), (sp, cp): (f64, f64)) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(ct * cf, ct * sf, -st),
        DVec3::new(sp * st * cf - cp * sf, sp * st * sf + cp * cf, sp * ct),
        DVec3::new(cp * st * cf + sp * sf, cp * st * sf - sp * cf, cp * ct),
    )
}

/// Time derivative of a [`QuadState`]; `euler` is (yaw, pitch, roll) rates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Derivative {
    pub p: DVec3,
    pub v: DVec3,
    pub euler: DVec3,
    pub omega: DVec3,
}

/// Spin direction of each rotor about body z: 1 and 3 negative, 2 and 4 positive.
pub const SPIN: [f64; 4] = [-1.0, 1.0, -1.0, 1.0];

/// The model with its derived constants computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadModel {
    params: QuadParams,
    b: f64,
    k: f64,
    gamma: f64,
    flap_coef: f64,
    inertia: DVec3,
    inv_inertia: DVec3,
    inv_mass: f64,
    hubs: [DVec3; 4],
}

/// Per-rotor terms that depend only on the rotor speeds.
#[derive(Debug, Clone, Copy, Default)]
struct RotorTerms {
    /// b ω², N.
    thrust: [f64; 4],
    /// 1 / (ω r), s/m.
    inv_tip: [f64; 4],
    /// 16 / (γ ω), s.
    rate: [f64; 4],
    /// -k ω|ω| with the spin sign, N·m.
    drag: [f64; 4],
}

impl QuadModel {
    pub fn new(params: QuadParams) -> Self {
        let hubs = std::array::from_fn(|i| {
            let th = i as f64 * std::f64::consts::FRAC_PI_2;
            DVec3::new(params.d * th.cos(), params.d * th.sin(), params.h)
        });
        let inertia = DVec3::from_array(params.inertia);
        QuadModel {
            params,
            b: params.thrust_coef(),
            k: params.torque_coef(),
            gamma: params.lock_number(),
            flap_coef: 8.0 / 3.0 * params.theta0 + 2.0 * params.theta1(),
            inertia,
            inv_inertia: DVec3::ONE / inertia,
            inv_mass: 1.0 / params.mass,
            hubs,
        }
    }

    pub fn params(&self) -> &QuadParams {
        &self.params
    }

    /// Thrust constant b.
    pub fn b(&self) -> f64 {
        self.b
    }

    /// Drag-torque constant k.
    pub fn k(&self) -> f64 {
        self.k
    }

    /// Rotor hub positions in the body frame.
    pub fn hubs(&self) -> &[DVec3; 4] {
        &self.hubs
    }

    /// Inertia diagonal as a vector.
    pub fn inertia(&self) -> DVec3 {
        self.inertia
    }

    /// The equations of motion for rotor speed magnitudes `w` (rad/s, each ≥ rotor_min).
    pub fn derivative(&self, s: &QuadState, w: &[f64; 4]) -> Derivative {
        self.derivative_with(s, &self.rotor_terms(w), DVec3::ZERO)
    }

    /// What depends on the rotor speeds alone, computed once per step (RK4 holds them).
    fn rotor_terms(&self, w: &[f64; 4]) -> RotorTerms {
        let mut t = RotorTerms::default();
        for i in 0..4 {
            let wi = w[i].max(self.params.rotor_min);
            let inv_w = 1.0 / wi;
            t.thrust[i] = self.b * wi * wi;
            t.inv_tip[i] = inv_w / self.params.r;
            t.rate[i] = 16.0 / self.gamma * inv_w;
            t.drag[i] = -self.k * SPIN[i] * wi * wi;
        }
        t
    }

    /// In still air `wind` is zero; otherwise the rotors meet the air at the velocity relative to
    /// it, which is what tilts their discs (blade flapping: the model's only aerodynamic force).
    fn derivative_with(&self, s: &QuadState, rotors: &RotorTerms, wind: DVec3) -> Derivative {
        let (sp, cp) = sin_cos(s.roll);
        let (st, ct) = sin_cos(s.pitch);
        let rot = rotation_from(sin_cos(s.yaw), (st, ct), (sp, cp));
        let v_body = rot.transpose() * (s.v - wind);
        let o = s.omega;
        // The flapping angles of all four rotors first, then their sines and cosines: eight
        // independent series the processor overlaps, rather than one rotor's chain after another's.
        let mut a1s = [0.0; 4];
        let mut b1s = [0.0; 4];
        for i in 0..4 {
            let vr = o.cross(self.hubs[i]) + v_body;
            let vxy = (vr.x * vr.x + vr.y * vr.y).sqrt();
            let mu = (vxy * rotors.inv_tip[i]).min(0.9);
            let lc = vr.z * rotors.inv_tip[i];
            let (cj, sj) = if vxy > 0.0 {
                let inv = 1.0 / vxy;
                (vr.x * inv, vr.y * inv)
            } else {
                (1.0, 0.0)
            };
            let beta1 = (self.flap_coef * mu - 2.0 * lc * mu) / (1.0 - mu * mu * 0.5);
            // β = Jᵀ [β1; 0] with J the rotation by the sideslip azimuth j.
            a1s[i] = cj * beta1 - rotors.rate[i] * o.y;
            b1s[i] = -sj * beta1 - rotors.rate[i] * o.x;
        }
        let a = a1s.map(sin_cos);
        let b = b1s.map(sin_cos);
        let mut thrust = DVec3::ZERO;
        let mut torque = DVec3::ZERO;
        for i in 0..4 {
            let ((sa, ca), (sb, cb)) = (a[i], b[i]);
            let t_i = rotors.thrust[i] * DVec3::new(-cb * sa, sb, -ca * cb);
            thrust += t_i;
            torque += self.hubs[i].cross(t_i);
            // Drag torque -k ω|ω| e3 with the signed speed.
            torque.z += rotors.drag[i];
        }
        let inv_ct = 1.0 / ct;
        let yaw_term = (sp * o.y + cp * o.z) * inv_ct;
        // ṅ = W⁻¹ o, n = (yaw, pitch, roll).
        let euler = DVec3::new(yaw_term, cp * o.y - sp * o.z, o.x + yaw_term * st);
        let jo = self.inertia * o;
        Derivative {
            p: s.v,
            v: DVec3::new(0.0, 0.0, self.params.g) + rot * thrust * self.inv_mass,
            euler,
            omega: self.inv_inertia * (-o.cross(jo) + torque),
        }
    }

    /// One RK4 step of length `dt` with the rotor speeds held; then the ground clamp.
    pub fn step(&self, s: &QuadState, w: &[f64; 4], dt: f64) -> QuadState {
        self.step_in_wind(s, w, dt, DVec3::ZERO)
    }

    /// [`QuadModel::step`] in a wind of `wind` (NED, m/s), held over the step.
    pub fn step_in_wind(&self, s: &QuadState, w: &[f64; 4], dt: f64, wind: DVec3) -> QuadState {
        let r = self.rotor_terms(w);
        let k1 = self.derivative_with(s, &r, wind);
        let k2 = self.derivative_with(&s.add_scaled(&k1, dt / 2.0), &r, wind);
        let k3 = self.derivative_with(&s.add_scaled(&k2, dt / 2.0), &r, wind);
        let k4 = self.derivative_with(&s.add_scaled(&k3, dt), &r, wind);
        let sum = Derivative {
            p: k1.p + 2.0 * k2.p + 2.0 * k3.p + k4.p,
            v: k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v,
            euler: k1.euler + 2.0 * k2.euler + 2.0 * k3.euler + k4.euler,
            omega: k1.omega + 2.0 * k2.omega + 2.0 * k3.omega + k4.omega,
        };
        let mut next = s.add_scaled(&sum, dt / 6.0);
        // Ground (z = 0, z down): no sinking into it.
        if next.p.z > 0.0 {
            next.p.z = 0.0;
            next.v.z = next.v.z.min(0.0);
        }
        next
    }
}
