//! Time per local problem (one SQP or PSO solve) with 0, 2, 4 and 8 neighbours (and SQP with 48,
//! as in a swarm, most of them far).
//!
//! Two geometries: `free`, neighbours flying in formation 4 m apart beside the own path
//! (the common case: in range, weighing in, no conflict), and `crossing`, neighbours
//! crossing the own path from all sides (conflicts the k family alone cannot remove, so
//! SQP spends its 100 iterations).

use divan::{Bencher, black_box};
use glam::DVec3;
use planner::{Neighbour, Plan, Problem, Settings, Shape, SolverKind, solve};
use taug::{Trajectory, TrajectoryParams};

fn main() {
    divan::main();
}

fn settings(solver: SolverKind) -> Settings {
    Settings::paper(solver)
}

/// Neighbours flying beside the own path, alternately left and right, 4 m apart.
fn beside(n: usize) -> Vec<Neighbour> {
    (0..n)
        .map(|i| {
            let side = if i % 2 == 0 { 1.0 } else { -1.0 } * 4.0 * (i / 2 + 1) as f64;
            let off = DVec3::new(-side * 0.24, side * 0.97, 0.0);
            let t = Trajectory::new(TrajectoryParams {
                t_start: 0.0,
                duration: 15.0,
                p0: (DVec3::new(0.0, 0.0, -20.0) + off).to_array(),
                v0: [1.0, 0.0, 0.0],
                p_goal: (DVec3::new(40.0, 10.0, -20.0) + off).to_array(),
                v_goal: [2.0, 0.0, 0.0],
                k: [0.3, 0.3, 0.3],
            })
            .expect("valid neighbour");
            Neighbour::new(i as u32 + 2, Plan::single(t), 0.9)
        })
        .collect()
}

/// Neighbours crossing the own path from all around.
fn crossing(n: usize) -> Vec<Neighbour> {
    (0..n)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / n.max(1) as f64;
            let c = DVec3::new(12.0, 4.0, -20.0);
            let from = c + 15.0 * DVec3::new(a.cos(), a.sin(), 0.0);
            let to = c - 15.0 * DVec3::new(a.cos(), a.sin(), 0.0) + DVec3::new(0.0, 0.0, (i % 3) as f64 - 1.0);
            let t = Trajectory::new(TrajectoryParams {
                t_start: 0.0,
                duration: 12.0,
                p0: from.to_array(),
                v0: [0.0; 3],
                p_goal: to.to_array(),
                v_goal: [0.0; 3],
                k: [0.3, 0.25, 0.35],
            })
            .expect("valid neighbour");
            Neighbour::new(i as u32 + 2, Plan::single(t), 0.8)
        })
        .collect()
}

fn bench(b: Bencher, solver: SolverKind, nbs: Vec<Neighbour>) {
    let s = settings(solver);
    let p = Problem {
        t0: 0.0,
        p0: DVec3::new(0.0, 0.0, -20.0),
        v0: DVec3::new(1.0, 0.0, 0.0),
        a0: DVec3::ZERO,
        t_goal: 15.0,
        p_goal: DVec3::new(40.0, 10.0, -20.0),
        v_goal: DVec3::new(2.0, 0.0, 0.0),
        neighbours: &nbs,
        obstacles: &[],
        solids: &[],
        settings: &s,
        shape: Shape::Single,
        via_range: DVec3::new(10.0, 10.0, 3.0),
        window: 8.0,
        via_fraction: 0.5,
        tail: &[],
    };
    let mut seed = 0;
    b.bench_local(|| {
        seed += 1;
        solve(black_box(&p), &[0.25, 0.25, 0.25], seed)
    });
}

#[divan::bench(args = [0, 2, 4, 8, 48])]
fn sqp_free(b: Bencher, n: usize) {
    bench(b, SolverKind::Sqp, beside(n));
}

#[divan::bench(args = [0, 2, 4, 8])]
fn pso_free(b: Bencher, n: usize) {
    bench(b, SolverKind::Pso, beside(n));
}

#[divan::bench(args = [2, 4, 8])]
fn sqp_crossing(b: Bencher, n: usize) {
    bench(b, SolverKind::Sqp, crossing(n));
}

#[divan::bench(args = [2, 4, 8])]
fn pso_crossing(b: Bencher, n: usize) {
    bench(b, SolverKind::Pso, crossing(n));
}

/// One DMPC QP (the baseline's local problem) with neighbours' predictions crossing the own one.
#[divan::bench(args = [0, 2, 4, 8])]
fn dmpc_qp(b: Bencher, n: usize) {
    use planner::{DmpcConfig, DmpcProblem};
    let cfg = DmpcConfig::default();
    let p0 = DVec3::new(0.0, 0.0, -20.0);
    let v0 = DVec3::new(2.0, 0.5, 0.0);
    let nbs: Vec<Vec<DVec3>> = (0..n)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / n.max(1) as f64;
            let from = p0 + DVec3::new(6.0, 2.0, 0.0) + 4.0 * DVec3::new(a.cos(), a.sin(), 0.0);
            (1..=cfg.np).map(|k| from - DVec3::new(a.cos(), a.sin(), 0.0) * (k as f64)).collect()
        })
        .collect();
    b.bench_local(|| {
        DmpcProblem {
            p0,
            v0,
            u_prev: DVec3::ZERO,
            goal: DVec3::new(40.0, 10.0, -20.0),
            reference: None,
            previous: None,
            neighbours: black_box(&nbs),
            margins: &[],
            points: &[],
            solids: &[],
            cfg: &cfg,
        }
        .solve()
    });
}
