//! The local problem of one UAV (MATH.md section 4): decision vector, cost of eq. 19, constraints of eq. 21.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use taug::{Trajectory, TrajectoryParams};

use crate::gradient::{DIM, Gradient, Jet, Layout, add_scaled, jet, norm_gradient};
use crate::neighbour::Neighbour;
use crate::obstacle::{Obstacles, Solid};
use crate::plan::Plan;

/// Weights of eq. 19.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    pub length: f64,
    pub neighbours: f64,
    pub obstacles: f64,
    pub limits: f64,
    /// On [`Evaluation::steps`]: acceleration steps the vehicle would follow late.
    pub steps: f64,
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
    /// The largest upward acceleration a plan may ask, m/s² (at most a_max): the rotors lift the
    /// vehicle's weight and only a little more, and a climb that takes all of it leaves none to
    /// steer with (the vehicle then lags its plan). Upward accelerations count a_max / a_climb
    /// times their size against a_max ([`Settings::demand`]).
    pub a_climb: f64,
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
    /// These limits as the route layer times its chains with them.
    pub fn route_limits(&self) -> route::Limits {
        route::Limits {
            v_max: self.v_max,
            a_max: self.a_max,
            a_climb: self.a_climb,
            k_min: self.k_min,
            k_max: self.k_max,
        }
    }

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

    /// How much of a_max the acceleration `a` asks: |a| with its upward part (NED: a.z < 0)
    /// scaled by a_max / a_climb. At most a_max is within both limits.
    #[inline]
    pub fn demand(&self, a: DVec3) -> f64 {
        DVec3::new(a.x, a.y, a.z * self.up_scale(a)).length()
    }

    /// The factor on an acceleration's vertical part in [`Settings::demand`].
    #[inline]
    pub fn up_scale(&self, a: DVec3) -> f64 {
        if a.z < 0.0 && self.a_climb < self.a_max && self.a_climb > 0.0 { self.a_max / self.a_climb } else { 1.0 }
    }

    /// The paper's parameters and this project's defaults (the mission config's defaults too).
    pub fn paper(solver: SolverKind) -> Settings {
        Settings {
            r_safe: 1.5,
            margin: 0.1,
            r_comm: 40.0,
            v_max: 6.0,
            a_max: 3.0,
            // No vehicle here: climbs as hard as turns (a mission's settings take its vehicle's).
            a_climb: 3.0,
            k_min: 0.05,
            k_max: 0.40,
            look_ahead: 8.0,
            sample_dt: 0.1,
            weights: Weights { length: 1.0, neighbours: 50.0, obstacles: 50.0, limits: 10.0, steps: 0.0 },
            solver,
            tolerance: 1e-3,
            max_iterations: 100,
            particles: 10,
        }
    }
}

// A plan's limits are the settings' (plan.rs sits below this module: it knows no settings).
impl Plan {
    /// The largest acceleration demand over the segments ([`Settings::demand`], exact like
    /// [`Plan::max_acceleration`]).
    pub fn max_demand(&self, s: &Settings) -> f64 {
        self.segments().iter().map(|seg| seg.max_acceleration_by(|a| s.demand(a)).value).fold(0.0, f64::max)
    }

    /// Whether the plan stays within the speed and acceleration limits (to `slack`, relative).
    pub fn within_limits(&self, s: &Settings, slack: f64) -> bool {
        self.max_speed() <= s.v_max * (1.0 + slack) && self.max_demand(s) <= s.a_max * (1.0 + slack)
    }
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
    /// The acceleration the vehicle is asked for at `t0` (the plan in force's; zero at rest). A
    /// tau-G plan starts with an acceleration of its own (MATH.md 2.2); a step from this one past
    /// [`STEP_FREE`] costs ([`Evaluation::steps`]): the vehicle's tracking error grows with it.
    pub a0: DVec3,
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
    /// When the via point is, as a fraction of the duration (0.5: the midpoint).
    pub via_fraction: f64,
    /// Fixed segments the plan goes on with from the goal (a route's, to the goal beyond): part
    /// of every plan and checked with it, never decided. Empty: the goal is the task's.
    pub tail: &'a [Trajectory],
}

/// The value of every term at one decision vector.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Evaluation {
    pub cost: f64,
    pub length: f64,
    pub neighbours: f64,
    pub obstacles: f64,
    pub limits: f64,
    /// The acceleration steps the plan asks beyond [`STEP_FREE`], squared and relative to a_max:
    /// at its start (from [`Problem::a0`]), into each later segment (from rest: a segment ends at
    /// zero acceleration), and into each segment's end (its acceleration [`STEP_RESPONSE`] before,
    /// which falls to zero with an unbounded slope when k > 1/3).
    pub steps: f64,
    /// Smallest distance to a neighbour over the look-ahead window (∞ without neighbours),
    /// between samples too.
    pub min_neighbour_distance: f64,
    /// Smallest distance to an obstacle point, a solid or the ground over the window (∞ without any).
    pub min_obstacle_distance: f64,
    pub max_speed: f64,
    /// Largest acceleration demand over the plan ([`Settings::demand`]: |a|, climbs counted
    /// harder).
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

/// The acceleration step a plan may start with at no cost, m/s²: the controller's tracking error
/// grows with the step (about 4.5 cm per m/s², more from rest and in a row: README, Safety).
pub const STEP_FREE: f64 = 1.0;

/// The acceleration a segment may have [`STEP_RESPONSE`] before its end at no cost, m/s²: an
/// arrival is to be met to 1 cm/s, and a sharp end is followed late.
pub const END_FREE: f64 = 0.3;

/// How long before a segment's end its acceleration counts as a step to rest, s: about the
/// controller's response time.
pub const STEP_RESPONSE: f64 = 0.2;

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
        let s = self.via_fraction;
        if s == 0.5 {
            // The midpoint, as the paper's remedy has it (exactly, not through the general form).
            let pm = (self.p0 + self.p_goal) / 2.0 + (self.v0 - self.v_goal) * t / 8.0 + delta;
            let vm = 1.5 * (self.p_goal - self.p0) / t - (self.v0 + self.v_goal) / 4.0;
            return (pm, vm, self.t0 + t / 2.0);
        }
        // The cubic Hermite curve from (p0, v0) to (pT, vT) at the fraction s of the duration.
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h10, h01, h11) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2);
        let (d00, d10, d01, d11) =
            (6.0 * s2 - 6.0 * s, 3.0 * s2 - 4.0 * s + 1.0, -6.0 * s2 + 6.0 * s, 3.0 * s2 - 2.0 * s);
        let pm = self.p0 * h00 + self.v0 * (h10 * t) + self.p_goal * h01 + self.v_goal * (h11 * t) + delta;
        let vm = (self.p0 * d00 + self.v0 * (d10 * t) + self.p_goal * d01 + self.v_goal * (d11 * t)) / t;
        (pm, vm, self.t0 + s * t)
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
        let mut segments = match self.shape {
            Shape::Single => vec![seg(self.t0, self.t_goal, self.p0, self.v0, self.p_goal, self.v_goal, &x[..3])?],
            Shape::Via => {
                let (pm, vm, tm) = self.via(DVec3::new(x[6], x[7], x[8]));
                let a = seg(self.t0, tm, self.p0, self.v0, pm, vm, &x[..3])?;
                let b = seg(tm, self.t_goal, pm, vm, self.p_goal, self.v_goal, &x[3..6])?;
                vec![a, b]
            }
        };
        if segments.len() == 1 && self.tail.is_empty() {
            return segments.pop().map(Plan::single);
        }
        segments.extend_from_slice(self.tail);
        Plan::from_segments(segments).ok()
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
        let k = self.neighbours.len();
        let mut neighbour_positions = Vec::with_capacity(times.len() * k);
        for &t in &times {
            for nb in self.neighbours {
                neighbour_positions.push(nb.plan.state(t).p);
            }
        }
        let neighbour_reach = neighbour_positions.iter().map(|q| q.distance(self.p0)).collect();
        let neighbour_steps = (0..neighbour_positions.len())
            .map(|m| if m < k { 0.0 } else { neighbour_positions[m].distance(neighbour_positions[m - k]) })
            .collect();
        Prepared {
            problem: self,
            times,
            dt,
            window,
            neighbour_positions,
            neighbour_reach,
            neighbour_steps,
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
    /// The same rows: each neighbour's distance from the start p0, and how far it moved since the
    /// sample before (0 in the first row). With the plan's own distance from p0 they bound the
    /// separation from below, which spares measuring the neighbours that are far.
    neighbour_reach: Vec<f64>,
    neighbour_steps: Vec<f64>,
    /// The obstacles, prepared for the many distance queries.
    field: Obstacles<'a>,
}

impl<'a> Prepared<'a> {
    pub fn problem(&self) -> &Problem<'_> {
        self.problem
    }

    /// The same samples for another problem over the same window, neighbours and obstacles (the
    /// via problem of a single one, or the same goal later): nothing is sampled again, and the
    /// numbers are those `problem.prepare()` would compute. Any other problem is prepared anew.
    pub fn for_problem<'b>(&self, problem: &'b Problem<'b>) -> Prepared<'b>
    where
        'a: 'b,
    {
        let (a, b) = (self.problem, problem);
        let same = a.t0 == b.t0
            && a.window == b.window
            && a.settings.sample_dt == b.settings.sample_dt
            && std::ptr::eq(a.neighbours, b.neighbours)
            && std::ptr::eq(a.obstacles, b.obstacles)
            && std::ptr::eq(a.solids, b.solids);
        if !same {
            return problem.prepare();
        }
        Prepared {
            problem,
            times: self.times.clone(),
            dt: self.dt,
            window: self.window,
            neighbour_positions: self.neighbour_positions.clone(),
            neighbour_reach: self.neighbour_reach.clone(),
            neighbour_steps: self.neighbour_steps.clone(),
            field: self.field.clone(),
        }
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
        self.evaluate_impl::<false>(plan, &Layout::single()).0
    }

    /// The evaluation at `x` with the gradients of the cost and of the four constraints, from
    /// tau-G's closed-form derivatives; None where `x` is no valid plan.
    pub fn evaluate_with_gradient(&self, x: &[f64]) -> Option<(Evaluation, Gradient)> {
        let plan = self.problem.plan(x)?;
        let layout = match self.problem.shape {
            Shape::Single => Layout::single(),
            Shape::Via => Layout::via(),
        };
        Some(self.evaluate_impl::<true>(&plan, &layout))
    }

    /// Every term of eq. 19 and the constraint inputs, with their gradients when `GRAD`.
    fn evaluate_impl<const GRAD: bool>(&self, plan: &Plan, layout: &Layout) -> (Evaluation, Gradient) {
        let this = self.problem;
        let s = this.settings;
        let w = &s.weights;
        let zero = [0.0; DIM];
        let at = |t: f64| -> Jet {
            if GRAD {
                jet(plan, layout, t)
            } else {
                let st = plan.state(t);
                Jet {
                    p: st.p,
                    v: st.v,
                    a: st.a,
                    dp: [DVec3::ZERO; DIM],
                    dv: [DVec3::ZERO; DIM],
                    da: [DVec3::ZERO; DIM],
                }
            }
        };
        // Only up to the goal: a route's fixed tail is the same for every candidate (its exact
        // peaks are the plan's, `solve::exact_limits`).
        let t_end = plan.t_end().min(this.t_goal);
        let duration = (t_end - this.t0).max(1e-9);
        // Path length over the whole plan: trapezoid of |v| on 48 intervals. The same samples give
        // the peak speed and acceleration, a parabola through the highest sample and its two
        // neighbours refining each, with the segments' starts: smooth in the decision vector (so
        // SQP's gradients are those of what it minimises) and within a fraction of a percent of
        // the exact peaks, which the chosen plan gets.
        const NL: usize = 48;
        let h = duration / NL as f64;
        let mut length = 0.0;
        let mut g_length = zero;
        let mut speeds: Vec<(f64, [f64; DIM])> = Vec::with_capacity(NL + 1);
        let mut accels: Vec<(f64, [f64; DIM])> = Vec::with_capacity(NL + 1);
        let norms = |j: &Jet| {
            let sp = (j.v.length(), if GRAD { norm_gradient(j.v, &j.dv) } else { zero });
            let up = s.up_scale(j.a);
            let a = DVec3::new(j.a.x, j.a.y, j.a.z * up);
            let ac = if GRAD {
                let da: [DVec3; DIM] = std::array::from_fn(|i| DVec3::new(j.da[i].x, j.da[i].y, j.da[i].z * up));
                (a.length(), norm_gradient(a, &da))
            } else {
                (a.length(), zero)
            };
            (sp, ac)
        };
        for i in 0..=NL {
            let (sp, ac) = norms(&at(this.t0 + duration * i as f64 / NL as f64));
            if let Some(prev) = speeds.last() {
                length += 0.5 * (prev.0 + sp.0) * h;
                if GRAD {
                    add_scaled(&mut g_length, 0.5 * h, &prev.1);
                    add_scaled(&mut g_length, 0.5 * h, &sp.1);
                }
            }
            speeds.push(sp);
            accels.push(ac);
        }
        let mut max_speed = refined_peak::<GRAD>(&speeds);
        let mut max_a = refined_peak::<GRAD>(&accels);
        let (mut steps, mut g_steps) = (0.0, zero);
        for (n, seg) in plan.segments().iter().take_while(|seg| seg.t_start() < t_end).enumerate() {
            let j = at(seg.t_start());
            let (sp, ac) = norms(&j);
            if sp.0 > max_speed.0 {
                max_speed = sp;
            }
            if ac.0 > max_a.0 {
                max_a = ac;
            }
            // Off by default (`weights.steps` 0): then nothing of it is computed.
            if w.steps <= 0.0 {
                continue;
            }
            // The step into this segment: from the acceleration flown before the plan, or from
            // the previous segment's end, where every flyable coupling (k < 0.5) is at rest.
            let step = if n == 0 { j.a - this.a0 } else { j.a };
            // And the drop to rest at its end: with k above 1/3 the acceleration vanishes with an
            // unbounded slope, a step within the controller's response for the vehicle.
            let end = at(seg.t_end() - STEP_RESPONSE.min(0.25 * seg.duration()));
            for (d, dd, free) in [(step, &j.da, STEP_FREE), (end.a, &end.da, END_FREE)] {
                let over = (d.length() - free).max(0.0) / s.a_max;
                if over > 0.0 {
                    steps += over * over;
                    if GRAD {
                        add_scaled(&mut g_steps, 2.0 * over / s.a_max, &norm_gradient(d, dd));
                    }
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
        let (mut g_nb, mut g_ob) = (zero, zero);
        let mut min_nb = (f64::INFINITY, zero);
        let mut min_ob = (f64::INFINITY, zero);
        let k = this.neighbours.len();
        // Each neighbour's centre distance at the previous sample.
        let mut before_len = vec![f64::INFINITY; k];
        let mut last: Option<Jet> = None;
        // The derivative of the distance between a segment and the origin along its ends'.
        let chord_gradient = |c: DVec3, m: f64, t: f64, da: &[DVec3; DIM], db: &[DVec3; DIM]| -> [f64; DIM] {
            let mut g = zero;
            if GRAD && m > 0.0 {
                let u = c / m;
                for (i, gi) in g.iter_mut().enumerate() {
                    *gi = u.dot(da[i] * (1.0 - t) + db[i] * t);
                }
            }
            g
        };
        let neg = |d: &[DVec3; DIM]| -> [DVec3; DIM] { std::array::from_fn(|i| -d[i]) };
        let mut last_p = this.p0;
        for (i, &t) in self.times.iter().enumerate() {
            let j = at(t);
            let p = j.p;
            let row = &self.neighbour_positions[i * k..(i + 1) * k];
            // The own distance from p0 and the own step since the last sample.
            let (out, step) = (p.distance(this.p0), p.distance(last_p));
            last_p = p;
            for (n, (nb, q)) in this.neighbours.iter().zip(row).enumerate() {
                // Past `until` a conflict with it is its own (`Neighbour::until`).
                if !nb.counts_at(t) {
                    before_len[n] = f64::INFINITY;
                    continue;
                }
                // A body's margin grows with time: the interval's end has the larger.
                let inflation = nb.inflation.at(t);
                // Triangle inequality: the centres are at least `far` apart, and the chord from
                // the last sample within half the two steps of one of its ends. Where that keeps
                // the neighbour beyond R_safe and beyond the nearest so far, it changes nothing.
                let far = self.neighbour_reach[i * k + n] - out;
                let chord_far = far.min(before_len[n]) - 0.5 * (self.neighbour_steps[i * k + n] + step);
                if far - inflation >= r && chord_far - inflation - 1e-9 >= min_nb.0 {
                    before_len[n] = far;
                    continue;
                }
                let rel = *q - p;
                let len = rel.length();
                let d = len - inflation;
                let prev_len = std::mem::replace(&mut before_len[n], len);
                match &last {
                    Some(lj) => {
                        let before = self.neighbour_positions[(i - 1) * k + n] - lj.p;
                        // The chord is within half its length of an end: when that keeps it
                        // beyond the smallest distance so far, it cannot be the new one.
                        let spare = prev_len.min(len) - inflation - min_nb.0 - 1e-9;
                        if !(spare > 0.0 && 4.0 * spare * spare >= (rel - before).length_squared()) {
                            let (m, st, c) = closest_to_origin(before, rel);
                            if m - inflation < min_nb.0 {
                                min_nb = (m - inflation, chord_gradient(c, m, st, &neg(&lj.dp), &neg(&j.dp)));
                            }
                        }
                    }
                    None if d < min_nb.0 => {
                        min_nb = (d, chord_gradient(rel, rel.length(), 1.0, &zero_jet(), &neg(&j.dp)))
                    }
                    None => {}
                }
                if d < r {
                    c_nb += nb.weight * (r - d) * (r - d) * dt;
                    if GRAD {
                        // ∂d = -(rel / |rel|) · ∂p.
                        let gd = chord_gradient(rel, rel.length(), 1.0, &zero_jet(), &neg(&j.dp));
                        add_scaled(&mut g_nb, -2.0 * nb.weight * (r - d) * dt, &gd);
                    }
                }
            }
            // Far obstacles are not measured: beyond `far` they neither cost nor constrain.
            let (d_ob, grad_p) = if GRAD {
                self.field.distance_and_gradient(p, far)
            } else {
                (self.field.distance(p, far), DVec3::ZERO)
            };
            let g_d: [f64; DIM] = if GRAD { std::array::from_fn(|c| grad_p.dot(j.dp[c])) } else { zero };
            if let Some(lj) = &last
                && d_ob < far
            {
                for o in this.obstacles.iter().filter(|o| (**o - p).length_squared() < far * far) {
                    let (m, st, c) = closest_to_origin(lj.p - *o, p - *o);
                    if m < min_ob.0 {
                        min_ob = (m, chord_gradient(c, m, st, &lj.dp, &j.dp));
                    }
                }
            }
            if d_ob < min_ob.0 {
                min_ob = (d_ob, g_d);
            }
            if d_ob < r {
                c_ob += (r - d_ob) * (r - d_ob) * dt;
                if GRAD {
                    add_scaled(&mut g_ob, -2.0 * (r - d_ob) * dt, &g_d);
                }
            }
            last = Some(j);
        }
        let norm = r * r * window;
        let over_v = (max_speed.0 - s.v_max).max(0.0) / s.v_max;
        let over_a = (max_a.0 - s.a_max).max(0.0) / s.a_max;
        let limits = over_v * over_v + over_a * over_a;
        let length_term = length / chord;
        let neighbours = c_nb / norm;
        let obstacles = c_ob / norm;
        let evaluation = Evaluation {
            cost: w.length * length_term
                + w.neighbours * neighbours
                + w.obstacles * obstacles
                + w.limits * limits
                + w.steps * steps,
            length: length_term,
            neighbours,
            obstacles,
            limits,
            steps,
            min_neighbour_distance: min_nb.0,
            min_obstacle_distance: min_ob.0,
            max_speed: max_speed.0,
            max_acceleration: max_a.0,
        };
        let mut g = Gradient::default();
        if GRAD {
            add_scaled(&mut g.cost, w.length / chord, &g_length);
            add_scaled(&mut g.cost, w.neighbours / norm, &g_nb);
            add_scaled(&mut g.cost, w.obstacles / norm, &g_ob);
            add_scaled(&mut g.cost, w.limits * 2.0 * over_v / s.v_max, &max_speed.1);
            add_scaled(&mut g.cost, w.limits * 2.0 * over_a / s.a_max, &max_a.1);
            add_scaled(&mut g.cost, w.steps, &g_steps);
            // The constraints of `Evaluation::constraints`, in order (a capped distance is flat).
            if min_nb.0 < 1e6 {
                add_scaled(&mut g.constraints[0], -1.0, &min_nb.1);
            }
            if min_ob.0 < 1e6 {
                add_scaled(&mut g.constraints[1], -1.0, &min_ob.1);
            }
            g.constraints[2] = max_speed.1;
            g.constraints[3] = max_a.1;
        }
        (evaluation, g)
    }
}

/// The peak of samples on an even grid: the highest, refined by the parabola through it and its two
/// neighbours (with the gradient of that, from the samples' gradients).
fn refined_peak<const GRAD: bool>(samples: &[(f64, [f64; DIM])]) -> (f64, [f64; DIM]) {
    let Some(i) = (0..samples.len()).max_by(|&a, &b| samples[a].0.total_cmp(&samples[b].0)) else {
        return (0.0, [0.0; DIM]);
    };
    if i == 0 || i + 1 == samples.len() {
        return samples[i];
    }
    let (y0, y1, y2) = (samples[i - 1].0, samples[i].0, samples[i + 1].0);
    let (a, d) = (y0 - y2, y0 - 2.0 * y1 + y2);
    if d >= 0.0 {
        return samples[i];
    }
    let peak = y1 - a * a / (8.0 * d);
    let mut g = [0.0; DIM];
    if GRAD {
        let (c0, c1, c2) = (
            -(2.0 * a * d - a * a) / (8.0 * d * d),
            1.0 - a * a / (4.0 * d * d),
            (2.0 * a * d + a * a) / (8.0 * d * d),
        );
        for (k, gk) in g.iter_mut().enumerate() {
            *gk = c0 * samples[i - 1].1[k] + c1 * samples[i].1[k] + c2 * samples[i + 1].1[k];
        }
    }
    (peak, g)
}

/// No derivatives at all.
fn zero_jet() -> [DVec3; DIM] {
    [DVec3::ZERO; DIM]
}

/// The distance from the origin to the segment from `a` to `b`, where along it (0 at `a`) the
/// closest point lies, and that point.
#[inline]
fn closest_to_origin(a: DVec3, b: DVec3) -> (f64, f64, DVec3) {
    let ab = b - a;
    let l2 = ab.length_squared();
    let s = if l2 > 0.0 { (-a.dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    let c = a + ab * s;
    (c.length(), s, c)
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
            .is_ok_and(|t| Plan::single(t).within_limits(s, 0.0))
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
