//! Solving a local problem: SQP (slsqp, constraints as constraints) or seeded PSO (constraints as penalties).

use std::cell::RefCell;

use crate::plan::Plan;
use crate::problem::{Evaluation, INVALID_COST, Prepared, Problem, Settings, SolverKind, Violation};
use crate::rng::Rng;

/// The outcome of one local problem.
#[derive(Debug, Clone)]
pub struct Solution {
    pub x: Vec<f64>,
    pub plan: Plan,
    pub evaluation: Evaluation,
    /// Objective evaluations spent (each finite-difference gradient costs dim + 1).
    pub evaluations: u32,
    pub iterations: u32,
}

/// Solves with the configured solver from the warm start `x0` (clamped into the bounds).
pub fn solve(problem: &Problem, x0: &[f64], seed: u64) -> Option<Solution> {
    solve_prepared(&problem.prepare(), x0, seed)
}

/// `solve` for a problem already prepared.
pub fn solve_prepared(prepared: &Prepared, x0: &[f64], seed: u64) -> Option<Solution> {
    let problem = prepared.problem();
    let bounds = problem.bounds()?;
    let x0: Vec<f64> = x0.iter().zip(&bounds).map(|(x, (lo, hi))| x.clamp(*lo, *hi)).collect();
    match problem.settings.solver {
        SolverKind::Sqp => multistart_sqp(prepared, &bounds, &x0),
        SolverKind::Pso => pso(prepared, &bounds, &x0, seed),
    }
}

/// SQP from the warm start and, when that ends beyond the speed or acceleration limit, from up to
/// three more starts spread over the box: the peaks are not smooth in the couplings, and SQP from a
/// start on the wrong side of one stays there. (A separation conflict is the via point's job.)
/// The best by the penalised cost wins; the effort of every start is counted.
fn multistart_sqp(prepared: &Prepared, bounds: &[(f64, f64)], x0: &[f64]) -> Option<Solution> {
    let problem = prepared.problem();
    let s = problem.settings;
    let mut best = sqp(prepared, bounds, x0);
    let (mut evaluations, mut iterations) = best.as_ref().map_or((0, 0), |b| (b.evaluations, b.iterations));
    for f in [0.5, 0.15, 0.85] {
        let limits =
            |b: &Solution| matches!(b.evaluation.violation(s), Some(Violation::Speed | Violation::Acceleration));
        if !best.as_ref().is_some_and(limits) {
            break;
        }
        // The couplings move to the fraction f of their ranges; a via offset keeps its start.
        let start: Vec<f64> = x0
            .iter()
            .zip(bounds)
            .enumerate()
            .map(|(i, (x, (lo, hi)))| if i < 6 { lo + f * (hi - lo) } else { *x })
            .collect();
        let Some(sol) = sqp(prepared, bounds, &start) else { continue };
        evaluations += sol.evaluations;
        iterations += sol.iterations;
        if best.as_ref().is_none_or(|b| penalised(problem, &sol.evaluation) < penalised(problem, &b.evaluation)) {
            best = Some(sol);
        }
    }
    best.map(|b| Solution { evaluations, iterations, ..b })
}

/// Penalised cost for PSO and for ranking candidates: cost plus a large price on each violated constraint.
pub fn penalised(problem: &Problem, e: &Evaluation) -> f64 {
    if e.cost >= INVALID_COST {
        return INVALID_COST;
    }
    let g = e.constraints(problem.settings);
    e.cost + g.iter().map(|v| 1e4 * v.max(0.0) * (1.0 + v.max(0.0))).sum::<f64>()
}

struct Cache {
    x: Vec<f64>,
    value: Vec<f64>,
    grad: Vec<Vec<f64>>,
    evaluations: u32,
}

/// Objective and the four constraints at x with their gradients (tau-G's closed-form derivatives),
/// computed once per x. Where x is no valid plan the values say so and the gradients are zero.
fn values_and_grads(prepared: &Prepared, cache: &RefCell<Cache>, x: &[f64]) {
    let mut c = cache.borrow_mut();
    if c.x == x && !c.grad.is_empty() {
        return;
    }
    let s = prepared.problem().settings;
    let (value, grad) = match prepared.evaluate_with_gradient(x) {
        Some((e, g)) => {
            let cons = e.constraints(s);
            let value = vec![e.cost.min(INVALID_COST), cons[0], cons[1], cons[2], cons[3]];
            let rows = std::iter::once(&g.cost).chain(&g.constraints).map(|row| row[..x.len()].to_vec()).collect();
            (value, rows)
        }
        None => {
            let e = prepared.evaluate(x);
            let cons = e.constraints(s);
            (vec![e.cost.min(INVALID_COST), cons[0], cons[1], cons[2], cons[3]], vec![vec![0.0; x.len()]; 5])
        }
    };
    c.evaluations += 1;
    c.x = x.to_vec();
    c.value = value;
    c.grad = grad;
}

fn sqp(prepared: &Prepared, bounds: &[(f64, f64)], x0: &[f64]) -> Option<Solution> {
    let problem = prepared.problem();
    let s = problem.settings;
    let cache = RefCell::new(Cache { x: Vec::new(), value: Vec::new(), grad: Vec::new(), evaluations: 0 });
    let iterations = RefCell::new(0u32);
    let component = |j: usize| {
        let cache = &cache;
        move |x: &[f64], g: Option<&mut [f64]>, _: &mut ()| -> f64 {
            values_and_grads(prepared, cache, x);
            let c = cache.borrow();
            if let Some(g) = g {
                g.copy_from_slice(&c.grad[j]);
            }
            c.value[j]
        }
    };
    let objective = {
        let f = component(0);
        let iterations = &iterations;
        move |x: &[f64], g: Option<&mut [f64]>, u: &mut ()| -> f64 {
            *iterations.borrow_mut() += 1;
            f(x, g, u)
        }
    };
    let c1 = component(1);
    let c2 = component(2);
    let c3 = component(3);
    let c4 = component(4);
    let mut cons: Vec<&dyn slsqp::Func<()>> = Vec::with_capacity(4);
    if !problem.neighbours.is_empty() {
        cons.push(&c1);
    }
    if !problem.obstacles.is_empty() || !problem.solids.is_empty() {
        cons.push(&c2);
    }
    cons.push(&c3);
    cons.push(&c4);
    let tol =
        slsqp::StopTols { ftol_abs: s.tolerance * 1e-2, xtol_abs: vec![s.tolerance; x0.len()], ..Default::default() };
    let x = match slsqp::minimize(objective, x0, bounds, &cons, (), s.max_iterations as usize, Some(tol)) {
        Ok((_, x, _)) | Err((_, x, _)) => x,
    };
    // SLSQP may end infeasible or worse than its start: keep the better of the two.
    let best = better(prepared, x0, &x);
    let plan = problem.plan(&best)?;
    let evaluation = exact_limits(prepared.evaluate_plan(&plan), &plan, problem.settings);
    let evaluations = cache.borrow().evaluations;
    let iterations = *iterations.borrow();
    Some(Solution { x: best, plan, evaluation, evaluations, iterations })
}

fn better(prepared: &Prepared, a: &[f64], b: &[f64]) -> Vec<f64> {
    let problem = prepared.problem();
    let pa = penalised(problem, &prepared.evaluate(a));
    let pb = penalised(problem, &prepared.evaluate(b));
    if pb <= pa { b.to_vec() } else { a.to_vec() }
}

fn pso(prepared: &Prepared, bounds: &[(f64, f64)], x0: &[f64], seed: u64) -> Option<Solution> {
    let problem = prepared.problem();
    let s = problem.settings;
    let n = x0.len();
    let particles = s.particles.max(2) as usize;
    let mut rng = Rng::new(seed);
    let mut evaluations = 0u32;
    let mut score = |x: &[f64]| {
        evaluations += 1;
        penalised(problem, &prepared.evaluate(x))
    };
    // Particle 0 is the warm start; the others are spread uniformly over the box.
    let mut pos: Vec<Vec<f64>> = (0..particles)
        .map(|i| if i == 0 { x0.to_vec() } else { bounds.iter().map(|(lo, hi)| rng.range(*lo, *hi)).collect() })
        .collect();
    let mut vel: Vec<Vec<f64>> =
        (0..particles).map(|_| bounds.iter().map(|(lo, hi)| 0.1 * rng.range(lo - hi, hi - lo)).collect()).collect();
    let mut best_pos = pos.clone();
    let mut best_val: Vec<f64> = pos.iter().map(|p| score(p)).collect();
    let mut g = (0..particles).min_by(|&a, &b| best_val[a].total_cmp(&best_val[b])).unwrap_or(0);
    let (mut g_pos, mut g_val) = (best_pos[g].clone(), best_val[g]);
    let (w, c1, c2) = (0.72, 1.49, 1.49);
    let mut stall = 0;
    let mut iterations = 0;
    for _ in 0..s.max_iterations {
        iterations += 1;
        for i in 0..particles {
            for d in 0..n {
                let (lo, hi) = bounds[d];
                vel[i][d] = w * vel[i][d]
                    + c1 * rng.unit() * (best_pos[i][d] - pos[i][d])
                    + c2 * rng.unit() * (g_pos[d] - pos[i][d]);
                pos[i][d] = (pos[i][d] + vel[i][d]).clamp(lo, hi);
            }
            let v = score(&pos[i]);
            if v < best_val[i] {
                best_val[i] = v;
                best_pos[i] = pos[i].clone();
            }
        }
        g = (0..particles).min_by(|&a, &b| best_val[a].total_cmp(&best_val[b])).unwrap_or(0);
        let improvement = g_val - best_val[g];
        if best_val[g] < g_val {
            g_val = best_val[g];
            g_pos = best_pos[g].clone();
        }
        // Converged: the swarm's best moved by less than the tolerance for 10 iterations.
        stall = if improvement < s.tolerance { stall + 1 } else { 0 };
        if stall >= 10 {
            break;
        }
    }
    let plan = problem.plan(&g_pos)?;
    let evaluation = exact_limits(prepared.evaluate_plan(&plan), &plan, problem.settings);
    Some(Solution { x: g_pos, plan, evaluation, evaluations, iterations })
}

/// The optimizer samples the speed and the acceleration; the chosen plan gets their exact maxima
/// (the acceleration as its demand against a_max, [`Settings::demand`]).
pub fn exact_limits(mut e: Evaluation, plan: &Plan, s: &Settings) -> Evaluation {
    e.max_speed = e.max_speed.max(plan.max_speed());
    e.max_acceleration = e.max_acceleration.max(plan.max_demand(s));
    e
}
