//! The DMPC baseline's local QP (MATH.md section 7, after Luis and Schoellig, RA-L 2019).
//!
//! Discrete double integrator with step h; prediction horizon Np, control
//! horizon Nc by move blocking (the last input is held to the horizon's end);
//! cost: terminal tracking Q (raised near the goal), input effort R, input
//! change S (raised when a collision is predicted), slacks; constraints: input
//! and velocity boxes per axis, and on-demand linearized separation from
//! neighbours' predictions and from obstacles, each softened by its own slack
//! in [slack_min, 0], the lower bound dropped when the QP is infeasible. One QP
//! (Clarabel) per UAV per period.
//!
//! Where this departs from a literal reading of MATH.md 7, each for a failure mode of the
//! literal version:
//! - separation is checked on the swept segment between steps: at 0.5 s steps two agents
//!   head-on jump past each other between samples;
//! - a neighbour is constrained from `trigger_margin` beyond r_min: a braking pair's predictions
//!   stop conflicting, the constraints drop, both speed up again and meet too fast;
//! - the constraint is linearized on the side the neighbour was on before the conflict and turned
//!   `keep_right_deg` about the vertical, so both agents of a symmetric pair pass on their right
//!   instead of deadlocking nose to nose;
//! - obstacle tangent planes are imposed on both ends of each step's segment (the shapes are
//!   convex, so the whole segment stays outside and a corner cannot be cut between samples).

// Index loops mirror the formulas (steps k, blocks m, axes a).
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus, SupportedConeT,
};
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::obstacle::Solid;

/// The DMPC tuning, with the published defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DmpcConfig {
    /// Discretization step and receding period, s.
    pub h: f64,
    pub np: usize,
    pub nc: usize,
    /// Limits on the norms of every input (acceleration) and of the velocity at every step, as
    /// the tau-G plans are held to them (second-order cones, not per-axis boxes), and on the
    /// upward acceleration (NED: -z), m/s² and m/s.
    pub a_max: f64,
    pub v_max: f64,
    pub a_climb: f64,
    /// Separation the constraints keep, m.
    pub r_min: f64,
    pub q: f64,
    /// Terminal weight within 1 m of the goal.
    pub q_near: f64,
    pub r: f64,
    pub s: f64,
    /// Input-change weight when a collision is predicted.
    pub s_collision: f64,
    /// Linear and quadratic slack weights.
    pub zeta: f64,
    pub rho: f64,
    /// Lower bound of every slack (a violation it may accept), m.
    pub slack_min: f64,
    /// A neighbour is constrained once its prediction comes within r_min plus this, m.
    pub trigger_margin: f64,
    /// The neighbours' separation normals turn this far (degrees) so that agents pass on the right.
    pub keep_right_deg: f64,
    /// Timed DMPC (MATH.md 10): stage weights on the reference's positions and velocities, and
    /// on the step that meets a goal's arrival time.
    pub q_ref_p: f64,
    pub q_ref_v: f64,
    pub q_ref_pin: f64,
    /// Each QP starts from the state the flown track predicts for now, moved `measurement_gain`
    /// of the way to the measured state, while the vehicle is within `tracking_bound` (m) of it;
    /// from the measured state otherwise.
    pub tracking_bound: f64,
    pub measurement_gain: f64,
}

impl Default for DmpcConfig {
    fn default() -> Self {
        DmpcConfig {
            h: 0.5,
            np: 5,
            nc: 3,
            a_max: 3.0,
            v_max: 6.0,
            a_climb: 3.0,
            r_min: 1.5,
            q: 1000.0,
            q_near: 10000.0,
            r: 1.0,
            s: 10.0,
            s_collision: 100.0,
            zeta: 1.0,
            rho: 5e4,
            slack_min: -0.05,
            trigger_margin: 1.0,
            keep_right_deg: 15.0,
            q_ref_p: 1000.0,
            q_ref_v: 300.0,
            q_ref_pin: 10000.0,
            tracking_bound: 0.5,
            measurement_gain: 0.3,
        }
    }
}

/// One UAV's QP inputs at the start of a period.
#[derive(Debug, Clone)]
pub struct DmpcProblem<'a> {
    pub p0: DVec3,
    pub v0: DVec3,
    /// The input applied during the last period (for the input-change cost).
    pub u_prev: DVec3,
    pub goal: DVec3,
    /// Timed DMPC: the reference at steps 1..=Np, tracked over the horizon instead of the
    /// terminal goal term.
    pub reference: Option<&'a [RefPoint]>,
    /// Own prediction of the previous period at this period's steps (1..=Np), if any.
    pub previous: Option<&'a [DVec3]>,
    /// Neighbours' predicted positions at this period's steps (1..=Np).
    pub neighbours: &'a [Vec<DVec3>],
    /// Extra separation per neighbour, m (a sensed body's radius and uncertainty); missing ones
    /// are zero.
    pub margins: &'a [f64],
    /// Sensed obstacle points.
    pub points: &'a [DVec3],
    /// Known solids.
    pub solids: &'a [Solid],
    pub cfg: &'a DmpcConfig,
}

/// The timed reference at one step: where and how fast to be, and whether this step meets an
/// arrival (weighted `q_ref_pin`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefPoint {
    pub p: DVec3,
    pub v: DVec3,
    pub pin: bool,
}

/// The QP's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct DmpcSolution {
    /// Nc inputs; the first is applied.
    pub inputs: Vec<DVec3>,
    /// Predicted positions and velocities at steps 1..=Np.
    pub positions: Vec<DVec3>,
    pub velocities: Vec<DVec3>,
    /// Separation constraints added, and whether their slacks had to be released.
    pub constraints: usize,
    /// What the constraints kept it from: an obstacle if any, else the first neighbour.
    pub blocked_by: Option<Blocker>,
    pub relaxed: bool,
    pub iterations: u32,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DmpcError {
    #[error("the DMPC QP could not be solved ({0})")]
    Solver(String),
}

/// The input applied at step j (move blocking).
fn block(j: usize, nc: usize) -> usize {
    j.min(nc - 1)
}

/// Coefficients of p[k] (k = 1..=np) in the inputs: p[k] = p0 + k h v0 + Σ_m lam[k-1][m] U_m.
fn lambda(cfg: &DmpcConfig) -> Vec<Vec<f64>> {
    let h2 = cfg.h * cfg.h;
    (1..=cfg.np)
        .map(|k| {
            let mut row = vec![0.0; cfg.nc];
            for j in 0..k {
                row[block(j, cfg.nc)] += h2 * (k as f64 - j as f64 - 0.5);
            }
            row
        })
        .collect()
}

/// Coefficients of v[k] in the inputs: v[k] = v0 + Σ_m mu[k-1][m] U_m.
fn mu(cfg: &DmpcConfig) -> Vec<Vec<f64>> {
    (1..=cfg.np)
        .map(|k| {
            let mut row = vec![0.0; cfg.nc];
            for j in 0..k {
                row[block(j, cfg.nc)] += cfg.h;
            }
            row
        })
        .collect()
}

/// A separation constraint nᵀ p[k] ≥ c + ε_slack on step k.
struct Separation {
    k: usize,
    n: DVec3,
    c: f64,
    slack: usize,
    against: Blocker,
}

/// What a separation constraint keeps the UAV from: a neighbour (its index in
/// `DmpcProblem::neighbours`) or an obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Blocker {
    Neighbour(usize),
    Obstacle,
}

/// Turns a separation normal by `deg` about the vertical (NED z, down) so that the constraint is
/// eased by moving to one's right: two agents that meet head-on, whatever their headings, both
/// veer right and pass, instead of braking nose to nose (the symmetric deadlock of on-demand
/// DMPC). Both sides of a pair turn the same way, so they agree.
fn keep_right(n: DVec3, deg: f64) -> DVec3 {
    let (s, c) = (-deg.to_radians()).sin_cos();
    DVec3::new(n.x * c - n.y * s, n.x * s + n.y * c, n.z)
}

fn nearest_on_solid(s: &Solid, p: DVec3) -> (f64, DVec3) {
    let d = s.signed_distance(p);
    let e = 1e-4;
    let g = DVec3::new(
        s.signed_distance(p + DVec3::X * e) - s.signed_distance(p - DVec3::X * e),
        s.signed_distance(p + DVec3::Y * e) - s.signed_distance(p - DVec3::Y * e),
        s.signed_distance(p + DVec3::Z * e) - s.signed_distance(p - DVec3::Z * e),
    );
    (d, g.normalize_or(DVec3::X))
}

impl DmpcProblem<'_> {
    /// The straight-line guess of the own positions when there is no previous prediction.
    fn guess(&self) -> Vec<DVec3> {
        match self.previous {
            Some(p) if p.len() == self.cfg.np => p.to_vec(),
            _ => (1..=self.cfg.np).map(|k| self.p0 + self.v0 * (k as f64 * self.cfg.h)).collect(),
        }
    }

    /// The on-demand separation constraints and the number of slacks they use: from the first
    /// step a neighbour's prediction comes closer than r_min to the own guess, on every later step
    /// (one slack per neighbour); for obstacles, on every step the guess comes that close (one
    /// slack per obstacle constraint).
    fn separations(&self) -> (Vec<Separation>, usize) {
        let own = self.guess();
        let mut out = Vec::new();
        let mut slacks = 0;
        for (j, nb) in self.neighbours.iter().enumerate() {
            let r = self.cfg.r_min + self.margins.get(j).copied().unwrap_or(0.0);
            let np = self.cfg.np.min(nb.len());
            if np == 0 {
                continue;
            }
            // Between steps the two move in straight lines: a crossing can hide between samples.
            let nb_before = if np > 1 { nb[0] * 2.0 - nb[1] } else { nb[0] };
            let closest = |k: usize| {
                let (a0, b0) = if k == 0 { (self.p0, nb_before) } else { (own[k - 1], nb[k - 1]) };
                let d0 = a0 - b0;
                let d1 = own[k] - nb[k];
                let dd = d1 - d0;
                let tau =
                    if dd.length_squared() > 0.0 { (-d0.dot(dd) / dd.length_squared()).clamp(0.0, 1.0) } else { 1.0 };
                (d0 + dd * tau).length()
            };
            if let Some(first) = (0..np).find(|&k| closest(k) < r + self.cfg.trigger_margin) {
                // The side the neighbour is on before the conflict: predictions that already
                // crossed must not turn the constraint into "pass through".
                let before = if first == 0 { self.p0 - nb_before } else { own[first - 1] - nb[first - 1] };
                let n = keep_right(before.normalize_or(DVec3::X), self.cfg.keep_right_deg);
                for k in first..np {
                    out.push(Separation { k, n, c: n.dot(nb[k]) + r, slack: slacks, against: Blocker::Neighbour(j) });
                }
                slacks += 1;
            }
        }
        let r = self.cfg.r_min;
        // Obstacles: the swept segment of each step, not only its end, so a corner cannot hide
        // between two samples 3 m apart. The tangent plane at the segment's nearest approach is
        // imposed on both of its ends: the shapes are convex, so the whole segment then stays
        // outside. The trigger is a little wider than r_min for the same reason.
        let trigger = r + 0.5;
        let mut constrain = |k: usize, n: DVec3, q: DVec3, out: &mut Vec<Separation>| {
            out.push(Separation { k, n, c: n.dot(q) + r, slack: slacks, against: Blocker::Obstacle });
            if k > 0 {
                out.push(Separation { k: k - 1, n, c: n.dot(q) + r, slack: slacks, against: Blocker::Obstacle });
            }
            slacks += 1;
        };
        const ALONG: usize = 6;
        for k in 0..self.cfg.np {
            let a = if k == 0 { self.p0 } else { own[k - 1] };
            let b = own[k];
            let along = |i: usize| a + (b - a) * (i as f64 / ALONG as f64);
            let nearest_point = (0..=ALONG)
                .flat_map(|i| self.points.iter().map(move |q| (along(i).distance(*q), along(i), *q)))
                .min_by(|x, y| x.0.total_cmp(&y.0));
            if let Some((d, p, q)) = nearest_point
                && d < trigger
            {
                constrain(k, (p - q).normalize_or(DVec3::X), q, &mut out);
            }
            for solid in self.solids {
                let nearest = (0..=ALONG)
                    .map(|i| {
                        let p = along(i);
                        let (d, n) = nearest_on_solid(solid, p);
                        (d, p, n)
                    })
                    .min_by(|x, y| x.0.total_cmp(&y.0));
                if let Some((d, p, n)) = nearest
                    && d < trigger
                {
                    constrain(k, n, p - n * d, &mut out);
                }
            }
        }
        (out, slacks)
    }

    pub fn solve(&self) -> Result<DmpcSolution, DmpcError> {
        match self.solve_with(true) {
            Ok(s) => Ok(s),
            // Infeasible with the slacks bounded: release their lower bounds.
            Err(_) => self.solve_with(false).map(|mut s| {
                s.relaxed = true;
                s
            }),
        }
    }

    fn solve_with(&self, bounded_slack: bool) -> Result<DmpcSolution, DmpcError> {
        let cfg = self.cfg;
        let (np, nc) = (cfg.np, cfg.nc);
        let lam = lambda(cfg);
        let mu = mu(cfg);
        let (seps, ne) = self.separations();
        let nu = 3 * nc;
        let n = nu + ne;
        let idx = |m: usize, a: usize| 3 * m + a;
        let mut p = vec![vec![0.0; n]; n];
        let mut q = vec![0.0; n];
        let terminal_base = self.p0 + self.v0 * (np as f64 * cfg.h);
        let w_q = if self.p0.distance(self.goal) < 1.0 { cfg.q_near } else { cfg.q };
        let w_s = if ne > 0 { cfg.s_collision } else { cfg.s };
        let l = &lam[np - 1];
        // Σ w (base + cᵀU - target)² for one axis, added to P and q.
        let square = |p: &mut Vec<Vec<f64>>, q: &mut Vec<f64>, a: usize, c: &[f64], off: f64, w: f64| {
            for i in 0..nc {
                q[idx(i, a)] += 2.0 * w * off * c[i];
                for j in 0..nc {
                    p[idx(i, a)][idx(j, a)] += 2.0 * w * c[i] * c[j];
                }
            }
        };
        for a in 0..3 {
            match self.reference {
                None => square(&mut p, &mut q, a, l, terminal_base[a] - self.goal[a], w_q),
                Some(r) => {
                    for (k, rk) in r.iter().enumerate().take(np) {
                        let base_p = self.p0[a] + self.v0[a] * ((k + 1) as f64 * cfg.h);
                        let (wp, wv) = if rk.pin { (cfg.q_ref_pin, cfg.q_ref_pin) } else { (cfg.q_ref_p, cfg.q_ref_v) };
                        square(&mut p, &mut q, a, &lam[k], base_p - rk.p[a], wp);
                        square(&mut p, &mut q, a, &mu[k], self.v0[a] - rk.v[a], wv);
                    }
                }
            }
            for i in 0..nc {
                p[idx(i, a)][idx(i, a)] += 2.0 * cfg.r;
                // Input change: (U_0 - u_prev)² + Σ (U_m - U_{m-1})².
                p[idx(i, a)][idx(i, a)] += 2.0 * w_s * if i + 1 < nc { 2.0 } else { 1.0 };
                if i > 0 {
                    p[idx(i, a)][idx(i - 1, a)] -= 2.0 * w_s;
                    p[idx(i - 1, a)][idx(i, a)] -= 2.0 * w_s;
                }
            }
            q[idx(0, a)] -= 2.0 * w_s * self.u_prev[a];
        }
        for e in 0..ne {
            p[nu + e][nu + e] = 2.0 * cfg.rho;
            q[nu + e] = -cfg.zeta;
        }
        // Inequalities A x ≤ b.
        let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
        for m in 0..nc {
            // Upward (NED -z) at most a_climb: -u_z ≤ a_climb.
            rows.push((vec![(idx(m, 2), -1.0)], cfg.a_climb));
        }
        for s in &seps {
            // nᵀ (base_k + Λ_k U) ≥ c + ε   ⇔   -nᵀ Λ_k U + ε ≤ nᵀ base_k - c.
            let base = self.p0 + self.v0 * ((s.k + 1) as f64 * cfg.h);
            let mut coeffs: Vec<(usize, f64)> = Vec::new();
            for m in 0..nc {
                for a in 0..3 {
                    coeffs.push((idx(m, a), -s.n[a] * lam[s.k][m]));
                }
            }
            coeffs.push((nu + s.slack, 1.0));
            rows.push((coeffs, s.n.dot(base) - s.c));
        }
        for e in 0..ne {
            rows.push((vec![(nu + e, 1.0)], 0.0));
            if bounded_slack {
                rows.push((vec![(nu + e, -1.0)], -cfg.slack_min));
            }
        }
        let linear = rows.len();
        // Second-order cones, A x + s = b with s = (limit, w) and ‖w‖ ≤ limit: each input
        // (w = u_m), and the velocity at each step (w = v0 + Σ μ_km u_m).
        for m in 0..nc {
            rows.push((Vec::new(), cfg.a_max));
            for a in 0..3 {
                rows.push((vec![(idx(m, a), -1.0)], 0.0));
            }
        }
        for row in &mu {
            rows.push((Vec::new(), cfg.v_max));
            for a in 0..3 {
                rows.push(((0..nc).map(|m| (idx(m, a), -row[m])).collect(), self.v0[a]));
            }
        }
        let a = csc(&rows, n);
        let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let p_csc = csc_dense(&p).to_triu();
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(100)
            .build()
            .map_err(|e| DmpcError::Solver(format!("{e:?}")))?;
        let mut cones: Vec<SupportedConeT<f64>> = vec![NonnegativeConeT(linear)];
        cones.extend((0..nc + mu.len()).map(|_| SecondOrderConeT(4)));
        let mut solver = DefaultSolver::new(&p_csc, &q, &a, &b, &cones, settings)
            .map_err(|e| DmpcError::Solver(format!("{e:?}")))?;
        solver.solve();
        let status = solver.solution.status;
        if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            return Err(DmpcError::Solver(format!("{status:?}")));
        }
        let x = &solver.solution.x;
        let inputs: Vec<DVec3> = (0..nc).map(|m| DVec3::new(x[idx(m, 0)], x[idx(m, 1)], x[idx(m, 2)])).collect();
        let mut positions = Vec::with_capacity(np);
        let mut velocities = Vec::with_capacity(np);
        for k in 0..np {
            let mut pk = self.p0 + self.v0 * ((k + 1) as f64 * cfg.h);
            let mut vk = self.v0;
            for (m, u) in inputs.iter().enumerate() {
                pk += *u * lam[k][m];
                vk += *u * mu[k][m];
            }
            positions.push(pk);
            velocities.push(vk);
        }
        Ok(DmpcSolution {
            inputs,
            positions,
            velocities,
            constraints: seps.len(),
            blocked_by: seps
                .iter()
                .find(|x| x.against == Blocker::Obstacle)
                .or_else(|| seps.first())
                .map(|x| x.against),
            relaxed: false,
            iterations: solver.solution.iterations,
        })
    }
}

fn csc(rows: &[(Vec<(usize, f64)>, f64)], n: usize) -> CscMatrix<f64> {
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (r, (coeffs, _)) in rows.iter().enumerate() {
        for &(c, v) in coeffs {
            if v != 0.0 {
                cols[c].push((r, v));
            }
        }
    }
    build(rows.len(), n, cols)
}

fn csc_dense(m: &[Vec<f64>]) -> CscMatrix<f64> {
    let n = m.len();
    let cols = (0..n).map(|c| (0..n).filter(|&r| m[r][c] != 0.0).map(|r| (r, m[r][c])).collect()).collect();
    build(n, n, cols)
}

fn build(m: usize, n: usize, cols: Vec<Vec<(usize, f64)>>) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for col in cols {
        for (r, v) in col {
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}
