//! The local problem of one UAV (MATH.md section 4): decision vector, cost of eq. 19, constraints of eq. 21.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use taug::{Trajectory, TrajectoryParams};

use crate::obstacle::{Obstacles, Solid};
use crate::plan::Plan;

/// Weights of eq. 19.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    pub length: f64,
    pub neighbours: f64,
    pub obstacles: f64,
    pub limits: f64,
}

/// Which optimizer solves the local problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    Sqp,
    Pso,
}

/// Everything the local problem needs to know besides its inputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub r_safe: f64,
    /// Plans keep this much beyond R_safe, so that tracking errors stay outside the PAZ, m. A
    /// predicted approach inside R_safe + margin / 2 is a conflict.
    pub margin: f64,
    pub r_comm: f64,
    pub v_max: f64,
    pub a_max: f64,
    pub k_min: f64,
    pub k_max: f64,
    /// Conflicts are looked for this far ahead, s.
    pub look_ahead: f64,
    /// Sampling step of the integrals and the separation checks, s.
    pub sample_dt: f64,
    pub weights: Weights,
    pub solver: SolverKind,
    pub tolerance: f64,
    pub max_iterations: u32,
    pub particles: u32,
}

impl Settings {
    /// The separation a plan is made to keep, m.
    pub fn plan_clearance(&self) -> f64 {
        self.r_safe + self.margin
    }

    /// How far ahead a new plan is checked, s: a quarter beyond the conflict alarm's look-ahead, so
    /// that a plan just made does not run into a conflict at the alarm window's edge at the next
    /// tick.
    pub fn plan_window(&self) -> f64 {
        1.25 * self.look_ahead
    }

    /// Closer than this (certified between samples) is a predicted conflict, m.
    pub fn alarm_clearance(&self) -> f64 {
        self.r_safe + 0.5 * self.margin
    }

    /// The paper's parameters and this project's defaults (the mission config's defaults too).
    pub fn paper(solver: SolverKind) -> Settings {
        Settings {
            r_safe: 1.5,
            margin: 0.1,
            r_comm: 40.0,
            v_max: 6.0,
            a_max: 3.0,
            k_min: 0.05,
            k_max: 0.40,
            look_ahead: 8.0,
            sample_dt: 0.1,
            weights: Weights { length: 1.0, neighbours: 50.0, obstacles: 50.0, limits: 10.0 },
            solver,
            tolerance: 1e-3,
            max_iterations: 100,
            particles: 10,
        }
    }
}

/// A neighbour's plan with its Laplacian weight l_ij.
#[derive(Debug, Clone, PartialEq)]
pub struct Neighbour {
    pub id: u32,
    pub plan: Plan,
    pub weight: f64,
    /// The plan's highest speed (what the separation between samples is certified with), m/s.
    pub speed: f64,
}

impl Neighbour {
    pub fn new(id: u32, plan: Plan, weight: f64) -> Neighbour {
        let speed = plan.max_speed();
        Neighbour { id, plan, weight, speed }
    }
}

/// Laplacian edge weight of MATH.md section 4: nearer neighbours weigh more, 0 beyond R_c.
pub fn edge_weight(distance: f64, r_safe: f64, r_comm: f64) -> f64 {
    ((r_comm - distance) / (r_comm - r_safe)).clamp(0.0, 1.0)
}

/// The shape of the decision vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Shape {
    /// One segment: x = (kx, ky, kz).
    Single,
    /// Two segments through a via point at mid-time (MATH.md 4.1): x = (k1, k2, δ), the via
    /// position being the cubic-Hermite midpoint plus δ, its velocity the Hermite one.
    Via,
}

impl Shape {
    pub fn dim(self) -> usize {
        match self {
            Shape::Single => 3,
            Shape::Via => 9,
        }
    }
}

/// One local problem: from `p0, v0` at `t0` to `p_goal, v_goal` at `t_goal`.
#[derive(Debug, Clone)]
pub struct Problem<'a> {
    pub t0: f64,
    pub p0: DVec3,
    pub v0: DVec3,
    pub t_goal: f64,
    pub p_goal: DVec3,
    pub v_goal: DVec3,
    pub neighbours: &'a [Neighbour],
    /// Sensed obstacle points (nearest surface points within R_view).
    pub obstacles: &'a [DVec3],
    /// Known solids (the building map), already filtered to those the plan can reach.
    pub solids: &'a [Solid],
    pub settings: &'a Settings,
    pub shape: Shape,
    /// Largest via offset per axis, m.
    pub via_range: DVec3,
    /// How long from `t0` separation is checked, s (the window the plan will be flown over).
    pub window: f64,
}

/// The value of every term at one decision vector.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Evaluation {
    pub cost: f64,
    pub length: f64,
    pub neighbours: f64,
    pub obstacles: f64,
    pub limits: f64,
    /// Smallest distance to a neighbour over the look-ahead window (∞ without neighbours),
    /// between samples too.
    pub min_neighbour_distance: f64,
    /// Smallest distance to an obstacle point, a solid or the ground over the window (∞ without any).
    pub min_obstacle_distance: f64,
    pub max_speed: f64,
    /// Largest |a| over the plan.
    pub max_acceleration: f64,
}

impl Evaluation {
    /// Inequality constraints as g(x) ≤ 0: separation from neighbours and obstacles (R_safe plus
    /// the margin), speed and acceleration.
    pub fn constraints(&self, s: &Settings) -> [f64; 4] {
        let r = s.plan_clearance();
        // The optimizer sees sampled peaks, a little below the exact ones the flown plan is held
        // to: it aims LIMIT_MARGIN under the limits.
        let keep = 1.0 - LIMIT_MARGIN;
        [
            r - self.min_neighbour_distance.min(1e6),
            r - self.min_obstacle_distance.min(1e6),
            self.max_speed - s.v_max * keep,
            self.max_acceleration - s.a_max * keep,
        ]
    }

    /// Whether the plan is free of predicted conflicts (separation only).
    pub fn conflict_free(&self, s: &Settings) -> bool {
        let r = s.alarm_clearance();
        self.min_neighbour_distance >= r && self.min_obstacle_distance >= r
    }

    /// Within the speed and acceleration limits (to [`LIMIT_SLACK`]).
    pub fn within_limits(&self, s: &Settings) -> bool {
        self.max_speed <= s.v_max * (1.0 + LIMIT_SLACK) && self.max_acceleration <= s.a_max * (1.0 + LIMIT_SLACK)
    }

    /// Feasible: conflict-free and within the limits.
    pub fn feasible(&self, s: &Settings) -> bool {
        self.conflict_free(s) && self.within_limits(s)
    }

    /// Which constraint a plan that is not feasible breaks first (separation before limits).
    pub fn violation(&self, s: &Settings) -> Option<Violation> {
        let r = s.alarm_clearance();
        if self.min_neighbour_distance < r {
            Some(Violation::Neighbours)
        } else if self.min_obstacle_distance < r {
            Some(Violation::Obstacles)
        } else if self.max_speed > s.v_max * (1.0 + LIMIT_SLACK) {
            Some(Violation::Speed)
        } else if self.max_acceleration > s.a_max * (1.0 + LIMIT_SLACK) {
            Some(Violation::Acceleration)
        } else {
            None
        }
    }
}

/// How far past a limit a flown plan may go (relative): the solvers' own tolerance.
pub const LIMIT_SLACK: f64 = 1e-3;

/// How far under the limits the optimizer aims (relative), so that the exact peaks of its sampled
/// solution stay within them.
pub const LIMIT_MARGIN: f64 = 0.01;

/// The constraint a local problem's best candidate breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Violation {
    /// Closer than R_safe to a neighbour's plan.
    Neighbours,
    /// Closer than R_safe to an obstacle, a building or the ground.
    Obstacles,
    /// Faster than v_max.
    Speed,
    /// Harder than a_max.
    Acceleration,
    /// No valid plan at all (every axis degenerate or invalid from this state).
    NoPlan,
}

/// Evaluation of an infeasible decision (an invalid axis): worse than anything valid.
pub const INVALID_COST: f64 = 1e12;

impl Problem<'_> {
    pub fn duration(&self) -> f64 {
        self.t_goal - self.t0
    }

    /// Box bounds of the decision vector; the validity ρ ≥ -2 of each axis is linear in k,
    /// so it tightens the k box (MATH.md 2.1). `None` when some axis has no valid k.
    pub fn bounds(&self) -> Option<Vec<(f64, f64)>> {
        let s = self.settings;
        let mut b = Vec::with_capacity(self.shape.dim());
        match self.shape {
            Shape::Single => {
                for a in 0..3 {
                    b.push(k_range(self.p0[a], self.v0[a], self.p_goal[a], self.v_goal[a], self.duration(), s)?);
                }
            }
            Shape::Via => {
                // Ranges at δ = 0; the solver's results are checked by evaluation anyway.
                let (pm, vm, tm) = self.via(DVec3::ZERO);
                let h1 = tm - self.t0;
                let h2 = self.t_goal - tm;
                for a in 0..3 {
                    b.push(k_range(self.p0[a], self.v0[a], pm[a], vm[a], h1, s).unwrap_or((s.k_min, s.k_max)));
                }
                for a in 0..3 {
                    b.push(k_range(pm[a], vm[a], self.p_goal[a], self.v_goal[a], h2, s).unwrap_or((s.k_min, s.k_max)));
                }
                for a in 0..3 {
                    b.push((-self.via_range[a], self.via_range[a]));
                }
            }
        }
        Some(b)
    }

    /// The via point for offset δ: Hermite midpoint position + δ, Hermite velocity, mid-time.
    pub fn via(&self, delta: DVec3) -> (DVec3, DVec3, f64) {
        let t = self.duration();
        let pm = (self.p0 + self.p_goal) / 2.0 + (self.v0 - self.v_goal) * t / 8.0 + delta;
        let vm = 1.5 * (self.p_goal - self.p0) / t - (self.v0 + self.v_goal) / 4.0;
        (pm, vm, self.t0 + t / 2.0)
    }

    /// The plan a decision vector stands for.
    pub fn plan(&self, x: &[f64]) -> Option<Plan> {
        let seg = |t0: f64, t1: f64, p0: DVec3, v0: DVec3, p1: DVec3, v1: DVec3, k: &[f64]| {
            Trajectory::new(TrajectoryParams {
                t_start: t0,
                duration: t1 - t0,
                p0: p0.to_array(),
                v0: v0.to_array(),
                p_goal: p1.to_array(),
                v_goal: v1.to_array(),
                k: [k[0], k[1], k[2]],
            })
            .ok()
        };
        match self.shape {
            Shape::Single => {
                seg(self.t0, self.t_goal, self.p0, self.v0, self.p_goal, self.v_goal, &x[..3]).map(Plan::single)
            }
            Shape::Via => {
                let (pm, vm, tm) = self.via(DVec3::new(x[6], x[7], x[8]));
                let a = seg(self.t0, tm, self.p0, self.v0, pm, vm, &x[..3])?;
                let b = seg(tm, self.t_goal, pm, vm, self.p_goal, self.v_goal, &x[3..6])?;
                Plan::from_segments(vec![a, b]).ok()
            }
        }
    }

    /// Every term of the cost and the constraint inputs at `x`.
    pub fn evaluate(&self, x: &[f64]) -> Evaluation {
        self.prepare().evaluate(x)
    }

    /// The cost terms of an already built plan (also used to score the plan in force).
    pub fn evaluate_plan(&self, plan: &Plan) -> Evaluation {
        self.prepare().evaluate_plan(plan)
    }

    /// Precomputes what does not depend on the decision: the sample times of the window and the
    /// neighbours' positions at them (the optimizer evaluates hundreds of candidates).
    pub fn prepare(&self) -> Prepared<'_> {
        let s = self.settings;
        let window = self.window.max(s.sample_dt);
        let n = (window / s.sample_dt).ceil().max(1.0) as usize;
        let dt = window / n as f64;
        let times: Vec<f64> = (0..=n).map(|i| self.t0 + i as f64 * dt).collect();
        let mut neighbour_positions = Vec::with_capacity(times.len() * self.neighbours.len());
        for &t in &times {
            for nb in self.neighbours {
                neighbour_positions.push(nb.plan.state(t).p);
            }
        }
        Prepared {
            problem: self,
            times,
            dt,
            window,
            neighbour_positions,
            field: Obstacles::new(self.obstacles, self.solids),
        }
    }
}

/// A problem with its decision-independent samples computed once.
#[derive(Debug, Clone)]
pub struct Prepared<'a> {
    problem: &'a Problem<'a>,
    times: Vec<f64>,
    dt: f64,
    window: f64,
    /// Row per sample time, one column per neighbour.
    neighbour_positions: Vec<DVec3>,
    /// The obstacles, prepared for the many distance queries.
    field: Obstacles<'a>,
}

impl Prepared<'_> {
    pub fn problem(&self) -> &Problem<'_> {
        self.problem
    }

    pub fn evaluate(&self, x: &[f64]) -> Evaluation {
        match self.problem.plan(x) {
            Some(plan) => self.evaluate_plan(&plan),
            None => Evaluation {
                cost: INVALID_COST,
                min_neighbour_distance: 0.0,
                min_obstacle_distance: 0.0,
                max_speed: f64::INFINITY,
                max_acceleration: f64::INFINITY,
                ..Evaluation::default()
            },
        }
    }

    pub fn evaluate_plan(&self, plan: &Plan) -> Evaluation {
        let this = self.problem;
        let s = this.settings;
        let w = &s.weights;
        let t_end = plan.t_end();
        let duration = (t_end - this.t0).max(1e-9);
        // Path length over the whole plan: trapezoid of |v| on 48 intervals; the same samples,
        // with the axes' closed-form extremum times and the segments' starts, give the peak speed
        // and acceleration (the exact maximisers cost microseconds, too much inside the
        // optimizer; the chosen plan gets them).
        const NL: usize = 48;
        let mut length = 0.0;
        let first = plan.state(this.t0);
        let mut prev = first.v.length();
        let mut max_speed = prev;
        let mut max_a = first.a.length();
        for i in 1..=NL {
            let t = this.t0 + duration * i as f64 / NL as f64;
            let st = plan.state(t);
            let sp = st.v.length();
            length += 0.5 * (prev + sp) * duration / NL as f64;
            max_speed = max_speed.max(sp);
            max_a = max_a.max(st.a.length());
            prev = sp;
        }
        for seg in plan.segments() {
            max_a = max_a.max(seg.state(seg.t_start()).a.length());
            for axis in taug::AxisName::ALL {
                for e in seg.axis(axis).velocity_extrema().iter() {
                    max_speed = max_speed.max(seg.state(seg.t_start() + e.t).v.length());
                }
            }
        }
        let chord = (this.p_goal - this.p0).length().max(this.v_goal.length() * duration).max(1.0);
        // Conflicts over the look-ahead window. Between two samples the relative motion is taken
        // as straight, so a closest approach between samples counts (MATH.md 9); solids and the
        // ground are convex and the own motion between samples is at most 0.6 m, so their
        // samples are within centimetres of the true minimum, which the margin covers.
        let (window, dt) = (self.window, self.dt);
        let r = s.r_safe;
        let far = s.plan_clearance() + 2.0;
        let (mut c_nb, mut c_ob) = (0.0, 0.0);
        let (mut min_nb, mut min_ob) = (f64::INFINITY, f64::INFINITY);
        let k = this.neighbours.len();
        let mut last: Option<DVec3> = None;
        for (i, &t) in self.times.iter().enumerate() {
            let p = plan.state(t).p;
            let row = &self.neighbour_positions[i * k..(i + 1) * k];
            for (j, (nb, q)) in this.neighbours.iter().zip(row).enumerate() {
                let rel = *q - p;
                let d = rel.length();
                if let Some(lp) = last {
                    let before = self.neighbour_positions[(i - 1) * k + j] - lp;
                    min_nb = min_nb.min(segment_to_origin(before, rel));
                } else {
                    min_nb = min_nb.min(d);
                }
                if d < r {
                    c_nb += nb.weight * (r - d) * (r - d) * dt;
                }
            }
            // Far obstacles are not measured: beyond `far` they neither cost nor constrain.
            let d_ob = self.field.distance(p, far);
            if let Some(lp) = last
                && d_ob < far
            {
                for o in this.obstacles.iter().filter(|o| (**o - p).length_squared() < far * far) {
                    min_ob = min_ob.min(segment_to_origin(lp - *o, p - *o));
                }
            }
            min_ob = min_ob.min(d_ob);
            if d_ob < r {
                c_ob += (r - d_ob) * (r - d_ob) * dt;
            }
            last = Some(p);
        }
        let norm = r * r * window;
        let over_v = (max_speed - s.v_max).max(0.0) / s.v_max;
        let over_a = (max_a - s.a_max).max(0.0) / s.a_max;
        let limits = over_v * over_v + over_a * over_a;
        let length_term = length / chord;
        let neighbours = c_nb / norm;
        let obstacles = c_ob / norm;
        Evaluation {
            cost: w.length * length_term + w.neighbours * neighbours + w.obstacles * obstacles + w.limits * limits,
            length: length_term,
            neighbours,
            obstacles,
            limits,
            min_neighbour_distance: min_nb,
            min_obstacle_distance: min_ob,
            max_speed,
            max_acceleration: max_a,
        }
    }
}

/// The distance from the origin to the segment from `a` to `b`.
#[inline]
fn segment_to_origin(a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let s = if l2 > 0.0 { (-a.dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * s).length()
}

/// The largest ρ the planner accepts. Beyond it the axis is nearly degenerate (χ0 small
/// against Δv0 T): the gap first opens wide, then closes, an excursion of χ0 (ρ/4)^(1/k) that
/// no vehicle should fly. Such a move is planned through a via point instead (MATH.md 4.1).
pub const RHO_MAX: f64 = 6.0;

/// The usable k interval of one axis inside [k_min, k_max]: valid (ρ = k Δv0 T / χ0 ≥ -2)
/// and well conditioned (ρ ≤ [`RHO_MAX`]). A uniform axis accepts the whole box; a
/// degenerate axis (χ0 ≈ 0, Δv0 ≠ 0) none.
pub fn k_range(x0: f64, v0: f64, xt: f64, vt: f64, duration: f64, s: &Settings) -> Option<(f64, f64)> {
    let mid = 0.5 * (s.k_min + s.k_max);
    match taug::Axis::new(x0, v0, xt, vt, duration, mid) {
        Ok(a) if a.is_uniform() => Some((s.k_min, s.k_max)),
        Ok(a) => {
            let c = a.rho() / mid; // Δv0 T / χ0
            let hi = if c < 0.0 {
                -2.0 / c * (1.0 - 1e-9)
            } else if c > 0.0 {
                RHO_MAX / c
            } else {
                s.k_max
            };
            let hi = hi.min(s.k_max);
            (hi >= s.k_min).then_some((s.k_min, hi))
        }
        Err(taug::AxisError::Invalid { rho, .. }) => {
            let c = rho / mid;
            let hi = (-2.0 / c * (1.0 - 1e-9)).min(s.k_max);
            (hi >= s.k_min).then_some((s.k_min, hi))
        }
        Err(_) => None,
    }
}

/// About the least duration one tau-G segment needs from (`p0`, `v0`) to (`p1`, `v1`) within
/// v_max and a_max, with one coupling on every axis scanned over [k_min, k_max]; None when none
/// fits within twenty times `lower` (a lower bound, e.g. the point-mass least time). An estimate
/// for summaries: via points and per-axis couplings can do a little better.
pub fn least_segment_time(p0: DVec3, v0: DVec3, p1: DVec3, v1: DVec3, lower: f64, s: &Settings) -> Option<f64> {
    let fits = |duration: f64| {
        (0..=8).any(|i| {
            let k = s.k_min + (s.k_max - s.k_min) * i as f64 / 8.0;
            Trajectory::new(TrajectoryParams {
                t_start: 0.0,
                duration,
                p0: p0.to_array(),
                v0: v0.to_array(),
                p_goal: p1.to_array(),
                v_goal: v1.to_array(),
                k: [k; 3],
            })
            .is_ok_and(|t| Plan::single(t).within_limits(s.v_max, s.a_max, 0.0))
        })
    };
    let mut hi = lower.max(0.1);
    while !fits(hi) {
        hi *= 1.25;
        if hi > 20.0 * lower.max(0.1) {
            return None;
        }
    }
    let mut lo = (hi / 1.25).max(lower);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if fits(mid) { hi = mid } else { lo = mid }
    }
    Some(hi)
}
