//! One axis of the improved tau-G strategy (MATH.md section 2): from (x0, v0) to (xT, vT) in T.

use crate::error::AxisError;

/// Position, velocity and acceleration of one axis at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisState {
    pub x: f64,
    pub v: f64,
    pub a: f64,
}

/// An axis state with its partial derivatives with respect to the coupling k and to the start and
/// goal positions x0 and xT (every other boundary value held): what an optimizer of k and of a
/// via point needs, in closed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisJet {
    pub state: AxisState,
    /// ∂(x, v, a)/∂k.
    pub dk: AxisState,
    /// ∂(x, v, a)/∂x0.
    pub dx0: AxisState,
    /// ∂(x, v, a)/∂xT.
    pub dxt: AxisState,
}

/// A value with its partial derivatives with respect to k and χ0 (forward-mode differentiation of
/// the closed form).
#[derive(Debug, Clone, Copy)]
struct Dual {
    v: f64,
    d: [f64; 2],
}

impl Dual {
    fn constant(v: f64) -> Dual {
        Dual { v, d: [0.0; 2] }
    }
    fn add(self, o: Dual) -> Dual {
        Dual { v: self.v + o.v, d: [self.d[0] + o.d[0], self.d[1] + o.d[1]] }
    }
    fn sub(self, o: Dual) -> Dual {
        Dual { v: self.v - o.v, d: [self.d[0] - o.d[0], self.d[1] - o.d[1]] }
    }
    fn mul(self, o: Dual) -> Dual {
        Dual { v: self.v * o.v, d: [self.d[0] * o.v + self.v * o.d[0], self.d[1] * o.v + self.v * o.d[1]] }
    }
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual { v: q, d: [(self.d[0] - q * o.d[0]) / o.v, (self.d[1] - q * o.d[1]) / o.v] }
    }
    fn scale(self, c: f64) -> Dual {
        Dual { v: self.v * c, d: [self.d[0] * c, self.d[1] * c] }
    }
    fn offset(self, c: f64) -> Dual {
        Dual { v: self.v + c, ..self }
    }
    fn ln(self) -> Dual {
        Dual { v: self.v.ln(), d: [self.d[0] / self.v, self.d[1] / self.v] }
    }
    fn exp(self) -> Dual {
        let e = self.v.exp();
        Dual { v: e, d: [self.d[0] * e, self.d[1] * e] }
    }
}

/// A velocity extremum inside the segment: local time and value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    /// Local time, 0 < t < T.
    pub t: f64,
    pub v: f64,
}

/// The velocity extrema strictly inside (0, T), in time order (zero, one or two).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Extrema {
    items: [Option<Extremum>; 2],
}

impl Extrema {
    pub fn iter(&self) -> impl Iterator<Item = Extremum> + '_ {
        self.items.iter().flatten().copied()
    }

    pub fn len(&self) -> usize {
        self.items.iter().flatten().count()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// How an axis moves.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// The general case, guided by u(s)^(1/k).
    Guided,
    /// χ0 = 0 and Δv0 = 0: the axis already rides the virtual point, x = x0 + v0 t.
    Uniform,
}

/// Relative tolerance under which a gap counts as zero.
const ZERO_REL: f64 = 1e-12;
/// |χ0| below this fraction of |Δv0|·T makes ρ so large (≥ k·1e9) that the axis is degenerate.
const DEGENERATE_RATIO: f64 = 1e-9;

/// One guided axis. Built once by [`Axis::new`], evaluated at any local time.
///
/// Local time runs from 0 (the start state) to T (the goal state). Before 0
/// the axis extrapolates the start state with constant velocity v0; after T
/// it moves with the constant goal velocity vT (a = 0), i.e. it keeps riding
/// the virtual point the gap was measured against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    x0: f64,
    v0: f64,
    x_t: f64,
    v_t: f64,
    duration: f64,
    k: f64,
    chi0: f64,
    rho: f64,
    kind: Kind,
    // Cached for evaluation.
    inv_k: f64,
    inv_t: f64,
    /// -2 (1 + ρ) / T², the constant u''.
    upp: f64,
    /// The acceleration at t = T as the left limit (0 for k < 0.5).
    a_end: f64,
}

impl Axis {
    /// Builds the axis from (x0, v0) at local time 0 to (xT, vT) at time T with coupling k.
    ///
    /// `k` must lie in (0, 1); only (0, 0.5) brings the acceleration to zero at T
    /// (k = 0.5 ends on a constant, k > 0.5 diverges: `a(T)` is then infinite).
    pub fn new(x0: f64, v0: f64, x_t: f64, v_t: f64, duration: f64, k: f64) -> Result<Self, AxisError> {
        for (name, value) in [("x0", x0), ("v0", v0), ("xT", x_t), ("vT", v_t)] {
            if !value.is_finite() {
                return Err(AxisError::NotFinite { name, value });
            }
        }
        if !(duration > 0.0 && duration.is_finite()) {
            return Err(AxisError::Duration(duration));
        }
        if !(k > 0.0 && k < 1.0) {
            return Err(AxisError::Coupling(k));
        }
        let chi0 = x_t - x0 - v_t * duration;
        let dv0 = v_t - v0;
        let chi_scale = x0.abs() + x_t.abs() + (v0.abs() + v_t.abs()) * duration;
        let chi_zero = chi0.abs() <= ZERO_REL * chi_scale;
        // Against the problem's velocity scale too: rounding noise of 1e-12 m/s on an axis that
        // does not move is no velocity change.
        let dv_zero = dv0.abs() <= ZERO_REL * (v0.abs() + v_t.abs() + chi_scale / duration);
        let inv_k = 1.0 / k;
        let inv_t = 1.0 / duration;
        let mut axis = Axis {
            x0,
            v0,
            x_t,
            v_t,
            duration,
            k,
            chi0,
            rho: 0.0,
            kind: Kind::Uniform,
            inv_k,
            inv_t,
            upp: 0.0,
            a_end: 0.0,
        };
        if chi_zero && dv_zero {
            return Ok(axis);
        }
        if chi_zero || chi0.abs() <= DEGENERATE_RATIO * dv0.abs() * duration {
            return Err(AxisError::Degenerate { chi0, dv0 });
        }
        // Grouped as `jet` groups it, which then shares this axis's power with its state.
        let mut rho = k * (dv0 * duration) / chi0;
        if rho < -2.0 {
            // Rounding can put a mathematically exact ρ = -2 a few ulps below.
            if rho >= -2.0 * (1.0 + 1e-12) {
                rho = -2.0;
            } else {
                return Err(AxisError::Invalid { k, rho, k_max: k * (-2.0 / rho) });
            }
        }
        axis.kind = Kind::Guided;
        axis.rho = rho;
        axis.upp = -2.0 * (1.0 + rho) * inv_t * inv_t;
        axis.a_end = axis.end_acceleration();
        Ok(axis)
    }

    /// The original tau-G strategy: from rest at x0 to rest at xT (ρ = 0, u = 1 - s²).
    pub fn original_tau_g(x0: f64, x_t: f64, duration: f64, k: f64) -> Result<Self, AxisError> {
        Axis::new(x0, 0.0, x_t, 0.0, duration, k)
    }

    /// The left limit of the acceleration at T: what the formula gives with u = 0.
    fn end_acceleration(&self) -> f64 {
        let up_end = -(self.rho + 2.0) * self.inv_t;
        if self.k < 0.5 || up_end == 0.0 {
            // ρ = -2 gives χ = χ0 (1 - s)^(2/k), whose second derivative vanishes at s = 1.
            0.0
        } else if self.k == 0.5 {
            -2.0 * self.chi0 * up_end * up_end
        } else {
            -self.chi0.signum() * f64::INFINITY
        }
    }

    pub fn x0(&self) -> f64 {
        self.x0
    }
    pub fn v0(&self) -> f64 {
        self.v0
    }
    pub fn x_goal(&self) -> f64 {
        self.x_t
    }
    pub fn v_goal(&self) -> f64 {
        self.v_t
    }
    pub fn duration(&self) -> f64 {
        self.duration
    }
    pub fn k(&self) -> f64 {
        self.k
    }
    /// χ0 = xT - x0 - vT T, the gap to the virtual point.
    pub fn chi0(&self) -> f64 {
        self.chi0
    }
    /// Δv0 = vT - v0.
    pub fn dv0(&self) -> f64 {
        self.v_t - self.v0
    }
    /// ρ = k Δv0 T / χ0 (0 for a uniform axis).
    pub fn rho(&self) -> f64 {
        self.rho
    }
    /// True when χ0 = 0 and Δv0 = 0: the axis moves uniformly whatever k is.
    pub fn is_uniform(&self) -> bool {
        self.kind == Kind::Uniform
    }

    /// State at local time `t` (0 = start, T = goal).
    #[inline]
    pub fn state(&self, t: f64) -> AxisState {
        if self.kind == Kind::Uniform {
            return AxisState { x: self.x0 + self.v0 * t, v: self.v0, a: 0.0 };
        }
        if t >= self.duration {
            return AxisState { x: self.x_t + self.v_t * (t - self.duration), v: self.v_t, a: self.a_end };
        }
        if t <= 0.0 {
            let a = if t == 0.0 { self.guided(0.0).a } else { 0.0 };
            return AxisState { x: self.x0 + self.v0 * t, v: self.v0, a };
        }
        self.guided(t)
    }

    /// The guided formulas for 0 ≤ t < T.
    #[inline]
    fn guided(&self, t: f64) -> AxisState {
        let s = t * self.inv_t;
        let rho = self.rho;
        // Clamped: with ρ = -2, u = (1 - s)² may round to a tiny negative value.
        let u = (1.0 + s * (rho - (1.0 + rho) * s)).max(0.0);
        let up = (rho - 2.0 * (1.0 + rho) * s) * self.inv_t;
        if self.k < 0.5 {
            // One powf: u^(1/k) = w u², u^(1/k - 1) = w u with w = u^(1/k - 2), exponent > 0.
            // exp(e ln u) is about twice as fast as powf and accurate to a few ulps here.
            let w = if u > 0.0 { ((self.inv_k - 2.0) * u.ln()).exp() } else { 0.0 };
            return self.guided_with(t, u, up, w);
        }
        let c1 = self.chi0 * self.inv_k;
        let (chi, chid, chidd) = (
            self.chi0 * u.powf(self.inv_k),
            c1 * u.powf(self.inv_k - 1.0) * up,
            c1 * u.powf(self.inv_k - 2.0) * ((self.inv_k - 1.0) * up * up + u * self.upp),
        );
        AxisState { x: self.x_t - self.v_t * (self.duration - t) - chi, v: self.v_t - chid, a: -chidd }
    }

    /// The guided formulas for k < 0.5 from u, u' and w = u^(1/k - 2).
    #[inline]
    fn guided_with(&self, t: f64, u: f64, up: f64, w: f64) -> AxisState {
        let c1 = self.chi0 * self.inv_k;
        let bracket_coef = self.inv_k - 1.0;
        let (chi, chid, chidd) =
            (self.chi0 * w * u * u, c1 * w * u * up, c1 * w * (bracket_coef * up * up + u * self.upp));
        AxisState { x: self.x_t - self.v_t * (self.duration - t) - chi, v: self.v_t - chid, a: -chidd }
    }

    /// The state at local time `t` with its derivatives with respect to k, x0 and xT.
    ///
    /// Before the start the state is x0 + v0 t, after the end xT + vT (t - T), neither depending on
    /// k. In between, ρ = k Δv0 T / χ0 with χ0 = xT - x0 - vT T, so x0 and xT act through χ0 (and xT
    /// directly); a uniform axis is the limit χ0 → 0 with ρ = 0.
    pub fn jet(&self, t: f64) -> AxisJet {
        let zero = AxisState { x: 0.0, v: 0.0, a: 0.0 };
        let unit = AxisState { x: 1.0, v: 0.0, a: 0.0 };
        if t < 0.0 {
            let state = self.state(t);
            return AxisJet { state, dk: zero, dx0: unit, dxt: zero };
        }
        if t >= self.duration {
            return AxisJet { state: self.state(t), dk: zero, dx0: zero, dxt: unit };
        }
        let uniform = self.kind == Kind::Uniform;
        let s = t * self.inv_t;
        let k = Dual { v: self.k, d: [1.0, 0.0] };
        let chi0 = Dual { v: self.chi0, d: [0.0, 1.0] };
        let dv_t = self.dv0() * self.duration;
        // With Δv0 = 0 (a uniform axis too) ρ is 0 whatever k and χ0 are.
        let rho = if uniform || dv_t == 0.0 { Dual::constant(0.0) } else { k.scale(dv_t).div(chi0) };
        let one_rho = rho.offset(1.0);
        let u = rho.sub(one_rho.scale(s)).scale(s).offset(1.0);
        if u.v <= 0.0 {
            // At the very end (ρ = -2 rounds here first): the goal state, as `state` has it.
            return AxisJet { state: self.state(t), dk: zero, dx0: zero, dxt: unit };
        }
        let up = rho.sub(one_rho.scale(2.0 * s)).scale(self.inv_t);
        let upp = one_rho.scale(-2.0 * self.inv_t * self.inv_t);
        let inv_k = Dual::constant(1.0).div(k);
        let w = inv_k.offset(-2.0).mul(u.ln()).exp();
        // The values of u, u' and w are the very numbers `state` computes (ρ is grouped alike in
        // `new`), so the state shares their one power; elsewhere `state` says what it is.
        let state = if self.kind == Kind::Guided && self.k < 0.5 && t > 0.0 && rho.v == self.rho {
            self.guided_with(t, u.v, up.v, w.v)
        } else {
            self.state(t)
        };
        let c1 = chi0.mul(inv_k);
        let chi = chi0.mul(w).mul(u).mul(u);
        let chid = c1.mul(w).mul(u).mul(up);
        let chidd = c1.mul(w).mul(inv_k.offset(-1.0).mul(up).mul(up).add(u.mul(upp)));
        let part = |i: usize| AxisState { x: -chi.d[i], v: -chid.d[i], a: -chidd.d[i] };
        let dchi0 = part(1);
        AxisJet {
            state,
            dk: if uniform { zero } else { part(0) },
            dx0: AxisState { x: -dchi0.x, v: -dchi0.v, a: -dchi0.a },
            dxt: AxisState { x: 1.0 + dchi0.x, v: dchi0.v, a: dchi0.a },
        }
    }

    /// The velocity extrema strictly inside (0, T), from the closed form of MATH.md 2.2.
    pub fn velocity_extrema(&self) -> Extrema {
        let mut out = Extrema::default();
        if self.kind == Kind::Uniform {
            return out;
        }
        let rho = self.rho;
        let one_rho = 1.0 + rho;
        if one_rho == 0.0 {
            // Linear guide: χ̈ keeps one sign on (0, 1).
            return out;
        }
        let k = self.k;
        let sigma = (k / (2.0 - k)).sqrt();
        let u_star = (rho + 2.0) * (rho + 2.0) * (1.0 - k) / (2.0 * (2.0 - k) * one_rho);
        if u_star <= 0.0 {
            return out;
        }
        let amp = self.chi0 * (rho + 2.0) * sigma * self.inv_k * self.inv_t * u_star.powf(self.inv_k - 1.0);
        let s_minus = (rho - (rho + 2.0) * sigma) / (2.0 * one_rho);
        let s_plus = (rho + (rho + 2.0) * sigma) / (2.0 * one_rho);
        let mut found = [(s_minus, self.v_t - amp), (s_plus, self.v_t + amp)];
        if found[1].0 < found[0].0 {
            found.swap(0, 1);
        }
        let mut n = 0;
        for (s, v) in found {
            if s > 0.0 && s < 1.0 {
                out.items[n] = Some(Extremum { t: s * self.duration, v });
                n += 1;
            }
        }
        out
    }

    /// The largest |v| on [0, T] and where it happens (local time).
    pub fn max_abs_velocity(&self) -> Extremum {
        let mut best = if self.v0.abs() >= self.v_t.abs() {
            Extremum { t: 0.0, v: self.v0 }
        } else {
            Extremum { t: self.duration, v: self.v_t }
        };
        for e in self.velocity_extrema().iter() {
            if e.v.abs() > best.v.abs() {
                best = e;
            }
        }
        best
    }
}
