//! Derivatives of a plan's state with respect to the local problem's decision vector, from tau-G's
//! closed-form axis derivatives (`taug::Axis::jet`): what the SQP needs instead of finite
//! differences (one evaluation per iterate rather than one per coordinate).

use glam::DVec3;

use crate::plan::Plan;

/// The most coordinates a decision vector has (the via-point shape: k1, k2, δ).
pub const DIM: usize = 9;

/// Where each segment's axis finds its coupling and its via-point shift in the decision vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// How many of the plan's first segments the decision shapes (the rest is a fixed tail).
    segments: usize,
    /// Per segment (at most two), per axis: the coordinate of its k.
    k: [[usize; 3]; 2],
    /// Per segment, per axis: the coordinate of the via offset that moves its goal (the first
    /// segment) or its start (the second), if any.
    shift: [[Option<Shift>; 3]; 2],
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shift {
    Goal(usize),
    Start(usize),
}

impl Layout {
    /// One segment, x = (kx, ky, kz).
    pub fn single() -> Layout {
        Layout { segments: 1, k: [[0, 1, 2], [0, 1, 2]], shift: [[None; 3]; 2] }
    }

    /// Two segments through a via point, x = (k1, k2, δ): δ moves the first segment's goal and
    /// the second's start alike.
    pub fn via() -> Layout {
        let goal = [Some(Shift::Goal(6)), Some(Shift::Goal(7)), Some(Shift::Goal(8))];
        let start = [Some(Shift::Start(6)), Some(Shift::Start(7)), Some(Shift::Start(8))];
        Layout { segments: 2, k: [[0, 1, 2], [3, 4, 5]], shift: [goal, start] }
    }
}

/// A plan's position, velocity and acceleration at one time with their derivatives with respect
/// to each coordinate of the decision vector.
#[derive(Debug, Clone, Copy)]
pub struct Jet {
    pub p: DVec3,
    pub v: DVec3,
    pub a: DVec3,
    pub dp: [DVec3; DIM],
    pub dv: [DVec3; DIM],
    pub da: [DVec3; DIM],
}

/// The plan's jet at absolute time `t`.
pub fn jet(plan: &Plan, layout: &Layout, t: f64) -> Jet {
    let segments = plan.segments();
    let index = segments.iter().position(|s| t < s.t_end()).unwrap_or(segments.len() - 1);
    let seg = &segments[index];
    let axes = seg.jet(t);
    let mut out = Jet {
        p: DVec3::ZERO,
        v: DVec3::ZERO,
        a: DVec3::ZERO,
        dp: [DVec3::ZERO; DIM],
        dv: [DVec3::ZERO; DIM],
        da: [DVec3::ZERO; DIM],
    };
    for (axis, j) in axes.iter().enumerate() {
        out.p[axis] = j.state.x;
        out.v[axis] = j.state.v;
        out.a[axis] = j.state.a;
        if index >= layout.segments {
            // A fixed tail: nothing in the decision moves it.
            continue;
        }
        let k = layout.k[index][axis];
        out.dp[k][axis] += j.dk.x;
        out.dv[k][axis] += j.dk.v;
        out.da[k][axis] += j.dk.a;
        let (i, d) = match layout.shift[index][axis] {
            Some(Shift::Goal(i)) => (i, j.dxt),
            Some(Shift::Start(i)) => (i, j.dx0),
            None => continue,
        };
        out.dp[i][axis] += d.x;
        out.dv[i][axis] += d.v;
        out.da[i][axis] += d.a;
    }
    out
}

/// The derivative of |w| along the derivatives `dw` of w.
pub fn norm_gradient(w: DVec3, dw: &[DVec3; DIM]) -> [f64; DIM] {
    let n = w.length();
    let mut g = [0.0; DIM];
    if n > 0.0 {
        let u = w / n;
        for (gi, d) in g.iter_mut().zip(dw) {
            *gi = u.dot(*d);
        }
    }
    g
}

/// The gradients of the cost and of the four constraints (the order of `Evaluation::constraints`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gradient {
    pub cost: [f64; DIM],
    pub constraints: [[f64; DIM]; 4],
}

impl Default for Gradient {
    fn default() -> Self {
        Gradient { cost: [0.0; DIM], constraints: [[0.0; DIM]; 4] }
    }
}

/// `acc += c * g`.
#[inline]
pub fn add_scaled(acc: &mut [f64; DIM], c: f64, g: &[f64; DIM]) {
    for (a, x) in acc.iter_mut().zip(g) {
        *a += c * x;
    }
}
