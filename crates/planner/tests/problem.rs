//! Cost terms and constraints of the local problem on hand-made cases, and both solvers on them.

use glam::DVec3;
use planner::{Neighbour, Plan, Problem, Settings, Shape, SolverKind, edge_weight, solve};
use taug::{Trajectory, TrajectoryParams};

mod common;

fn settings(solver: SolverKind) -> Settings {
    Settings { look_ahead: 20.0, ..Settings::paper(solver) }
}

fn straight(t0: f64, p0: [f64; 3], p1: [f64; 3], duration: f64) -> Plan {
    Plan::single(
        Trajectory::new(TrajectoryParams {
            t_start: t0,
            duration,
            p0,
            v0: [0.0; 3],
            p_goal: p1,
            v_goal: [0.0; 3],
            k: [0.3; 3],
        })
        .unwrap(),
    )
}

fn problem<'a>(
    s: &'a Settings,
    nbs: &'a [Neighbour],
    obs: &'a [DVec3],
    p0: DVec3,
    p1: DVec3,
    v1: DVec3,
    shape: Shape,
) -> Problem<'a> {
    Problem {
        t0: 0.0,
        p0,
        v0: DVec3::ZERO,
        a0: DVec3::ZERO,
        t_goal: 20.0,
        p_goal: p1,
        v_goal: v1,
        neighbours: nbs,
        obstacles: obs,
        solids: &[],
        settings: s,
        shape,
        via_range: DVec3::new(15.0, 15.0, 3.0),
        window: 20.0,
        via_fraction: 0.5,
        tail: &[],
    }
}

#[test]
fn head_on_conflict_is_costed_and_only_a_via_point_resolves_it() {
    let nb = [Neighbour::new(2, straight(0.0, [40.0, 0.0, -20.0], [0.0, 0.0, -20.0], 20.0), 1.0)];
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let s = settings(solver);
        let single = problem(
            &s,
            &nb,
            &[],
            DVec3::new(0.0, 0.0, -20.0),
            DVec3::new(40.0, 0.0, -20.0),
            DVec3::ZERO,
            Shape::Single,
        );
        let e = single.evaluate(&[0.3, 0.3, 0.3]);
        assert!(e.min_neighbour_distance < 0.5, "they meet: {e:?}");
        assert!(e.neighbours > 0.0 && e.cost > e.length);
        // The k family cannot move the uniform y and z axes: every k still collides.
        let sol = solve(&single, &[0.3; 3], 7).unwrap();
        assert!(sol.evaluation.min_neighbour_distance < 1.5, "{solver:?}: {:?}", sol.evaluation);
        // Two segments through an offset via point do.
        let via = Problem { shape: Shape::Via, ..single.clone() };
        let sol = solve(&via, &[0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.0, 0.5, 0.0], 7).unwrap();
        assert!(sol.evaluation.conflict_free(&s), "{solver:?}: {:?}", sol.evaluation);
        // The arrival stays exact.
        let end = sol.plan.state(20.0);
        assert!((end.p - DVec3::new(40.0, 0.0, -20.0)).length() < 1e-9 && end.v.length() < 1e-9);
    }
}

#[test]
fn a_uav_aimed_at_a_building_bends_around_its_sensed_points() {
    // Wall points of a building at x = 20, y in [3, 8]; the UAV flies to (50, 10) ending at 2 m/s north.
    let wall: Vec<DVec3> = (0..=10).map(|i| DVec3::new(20.0, 3.0 + 0.5 * i as f64, -20.0)).collect();
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let s = settings(solver);
        let p = problem(
            &s,
            &[],
            &wall,
            DVec3::new(0.0, 0.0, -20.0),
            DVec3::new(50.0, 10.0, -20.0),
            DVec3::new(2.0, 0.0, 0.0),
            Shape::Single,
        );
        let x0 = [0.3, 0.3, 0.3];
        let e = p.evaluate(&x0);
        assert!(e.min_obstacle_distance < 1.5 && e.obstacles > 0.0, "the initial guess hits the wall: {e:?}");
        let sol = solve(&p, &x0, 11).unwrap();
        assert!(sol.evaluation.min_obstacle_distance >= 1.5, "{solver:?}: {:?}", sol.evaluation);
        assert!(sol.evaluation.feasible(&s), "{solver:?}: {:?}", sol.evaluation);
    }
}

#[test]
fn the_speed_limit_bites_through_an_interior_extremum() {
    // MATH.md 2.2: v0 = -5, vT = 0, k = 0.3 peaks at +6.30 m/s inside, above v_max = 6.
    let s = settings(SolverKind::Sqp);
    let p = Problem {
        t0: 0.0,
        p0: DVec3::new(0.0, 0.0, -20.0),
        v0: DVec3::new(-5.0, 0.0, 0.0),
        a0: DVec3::ZERO,
        t_goal: 10.0,
        p_goal: DVec3::new(5.0, 0.0, -20.0),
        v_goal: DVec3::ZERO,
        neighbours: &[],
        obstacles: &[],
        solids: &[],
        settings: &s,
        shape: Shape::Single,
        via_range: DVec3::ZERO,
        window: 10.0,
        via_fraction: 0.5,
        tail: &[],
    };
    let e = p.evaluate(&[0.3, 0.3, 0.3]);
    assert!((e.max_speed - 6.30).abs() < 5e-3, "{e:?}");
    assert!(e.limits > 0.0 && e.constraints(&s)[2] > 0.0);
    let sol = solve(&p, &[0.3; 3], 1).unwrap();
    assert!(sol.evaluation.max_speed <= 6.0 * 1.001, "{:?}", sol.evaluation);
}

#[test]
fn validity_tightens_the_k_box_and_edge_weights_fall_with_distance() {
    let s = settings(SolverKind::Sqp);
    // ρ = k (-10) 10 / 10 = -10 k ≥ -2  ⇒  k ≤ 0.2.
    let (lo, hi) = planner::k_range(0.0, 10.0, 10.0, 0.0, 10.0, &s).unwrap();
    assert_eq!(lo, 0.05);
    assert!((hi - 0.2).abs() < 1e-6);
    // χ0 = 0 with Δv0 ≠ 0: no k at all.
    assert!(planner::k_range(0.0, 1.0, 20.0, 2.0, 10.0, &s).is_none());
    assert_eq!(edge_weight(1.0, 1.5, 40.0), 1.0);
    assert_eq!(edge_weight(45.0, 1.5, 40.0), 0.0);
    assert!(edge_weight(10.0, 1.5, 40.0) > edge_weight(30.0, 1.5, 40.0));
}

/// Central differences of the cost and of the constraints at `x`.
fn finite_differences(p: &Problem, x: &[f64]) -> Vec<[f64; 5]> {
    let pr = p.prepare();
    let vals = |x: &[f64]| {
        let e = pr.evaluate(x);
        let g = e.constraints(p.settings);
        [e.cost, g[0], g[1], g[2], g[3]]
    };
    (0..x.len())
        .map(|i| {
            let h = 1e-6;
            let (mut lo, mut hi) = (x.to_vec(), x.to_vec());
            lo[i] -= h;
            hi[i] += h;
            let (a, b) = (vals(&lo), vals(&hi));
            std::array::from_fn(|j| (b[j] - a[j]) / (2.0 * h))
        })
        .collect()
}

#[test]
fn analytic_gradients_match_finite_differences() {
    // A neighbour crossing, a wall of sensed points, a building and the ground: every term active.
    let paper = Settings::paper(SolverKind::Sqp);
    let s = Settings { look_ahead: 20.0, weights: planner::Weights { steps: 10.0, ..paper.weights }, ..paper };
    let nb = [Neighbour::new(2, straight(0.0, [30.0, -15.0, -20.0], [30.0, 15.0, -20.0], 20.0), 1.0)];
    let wall: Vec<DVec3> = (0..=10).map(|i| DVec3::new(20.0, 3.0 + 0.5 * i as f64, -20.0)).collect();
    let solids = [
        planner::Solid::Cylinder { center: [40.0, 4.0], radius: 2.0, height: 30.0 },
        planner::Solid::Box { center: [12.0, -3.0], half: [2.0, 1.0], height: 25.0, yaw: 0.4 },
        planner::Solid::Ground,
    ];
    for shape in [Shape::Single, Shape::Via] {
        let p = Problem {
            solids: &solids,
            // Braking hard as it starts: the step term is active too.
            a0: DVec3::new(-3.0, 2.0, 0.5),
            ..problem(
                &s,
                &nb,
                &wall,
                DVec3::new(0.0, 0.0, -20.0),
                DVec3::new(60.0, 6.0, -18.0),
                DVec3::new(2.0, 0.0, 0.0),
                shape,
            )
        };
        // Points spread over the box (the couplings) with via offsets of a few metres.
        let bounds = p.bounds().unwrap();
        let offsets = [[2.0, -3.0, 0.5], [-4.0, 5.0, -1.0], [1.0, 1.0, 0.0]];
        let mut compared = 0;
        for (n, f) in [0.25, 0.5, 0.7].into_iter().enumerate() {
            let x: Vec<f64> = bounds
                .iter()
                .enumerate()
                .map(
                    |(i, (lo, hi))| {
                        if i < 6 { lo + (f + 0.05 * (i % 3) as f64) * (hi - lo) } else { offsets[n][i - 6] }
                    },
                )
                .collect();
            let Some((e, g)) = p.prepare().evaluate_with_gradient(&x) else { continue };
            let fd = finite_differences(&p, &x);
            for (i, row) in fd.iter().enumerate() {
                let analytic =
                    [g.cost[i], g.constraints[0][i], g.constraints[1][i], g.constraints[2][i], g.constraints[3][i]];
                for (j, (a, n)) in analytic.iter().zip(row).enumerate() {
                    // Kinks (a minimum or maximum changing sample, a cap) break differentiability on
                    // a set of measure zero; away from them the two agree.
                    if (a - n).abs() > 1e-3 * (1.0 + a.abs().max(n.abs())) {
                        panic!(
                            "{shape:?} x = {x:?}: term {j}, coordinate {i}: analytic {a}, finite differences {n}; {e:?}"
                        );
                    }
                    compared += 1;
                }
            }
        }
        assert!(compared > 0);
    }
}

#[test]
fn the_via_point_follows_the_hermite_curve_at_any_fraction() {
    let s = settings(SolverKind::Sqp);
    let base = problem(
        &s,
        &[],
        &[],
        DVec3::new(0.0, 0.0, -20.0),
        DVec3::new(50.0, 10.0, -20.0),
        DVec3::new(2.0, 0.0, 0.0),
        Shape::Via,
    );
    let mid = base.via(DVec3::ZERO);
    // The general form at 0.5 is the midpoint's.
    let general = Problem { via_fraction: 0.5 + 1e-12, ..base.clone() }.via(DVec3::ZERO);
    assert!(general.0.distance(mid.0) < 1e-9 && general.1.distance(mid.1) < 1e-9);
    // At the ends it is the boundary states.
    let start = Problem { via_fraction: 1e-9, ..base.clone() }.via(DVec3::ZERO);
    let end = Problem { via_fraction: 1.0 - 1e-9, ..base.clone() }.via(DVec3::ZERO);
    assert!(start.0.distance(base.p0) < 1e-6 && start.1.distance(base.v0) < 1e-6, "{start:?}");
    assert!(end.0.distance(base.p_goal) < 1e-6 && end.1.distance(base.v_goal) < 1e-6, "{end:?}");
    assert!((Problem { via_fraction: 0.25, ..base.clone() }.via(DVec3::ZERO).2 - 5.0).abs() < 1e-12);
}

#[test]
fn neighbours_spared_by_the_triangle_inequality_change_no_evaluation() {
    // Dense random swarms around random decisions: the separation terms equal a plain pass over
    // every neighbour at every sample (the nearest chord, and R_safe's penalty integral), so the
    // samples the evaluation skips as provably far could not have counted.
    let mut rng = common::Stream(3);
    let s = Settings::paper(SolverKind::Sqp);
    let mut checked = 0;
    for case in 0..150 {
        let half = if case % 2 == 0 { 10.0 } else { 35.0 };
        let nbs: Vec<Neighbour> = (0..30u32)
            .filter_map(|id| rng.plan(half).map(|p| Neighbour::new(id + 2, p, rng.within(0.05, 1.0))))
            .collect();
        let p0 = DVec3::from_array(rng.point(half));
        let p1 = DVec3::from_array(rng.point(half));
        let pb = Problem { window: 10.0, ..problem(&s, &nbs, &[], p0, p1, DVec3::ZERO, Shape::Single) };
        let pb = Problem { t_goal: rng.within(6.0, 20.0), ..pb };
        let prepared = pb.prepare();
        for _ in 0..4 {
            let x = [rng.within(0.1, 0.4), rng.within(0.1, 0.4), rng.within(0.1, 0.4)];
            let (Some(plan), Some((e, _))) = (pb.plan(&x), prepared.evaluate_with_gradient(&x)) else { continue };
            let n = (pb.window / s.sample_dt).ceil() as usize;
            let dt = pb.window / n as f64;
            let times: Vec<f64> = (0..=n).map(|i| pb.t0 + i as f64 * dt).collect();
            let (mut nearest, mut penalty) = (f64::INFINITY, 0.0);
            for nb in &nbs {
                let rel: Vec<DVec3> = times.iter().map(|&t| nb.plan.state(t).p - plan.state(t).p).collect();
                for (i, r) in rel.iter().enumerate() {
                    let d = r.length();
                    if d < s.r_safe {
                        penalty += nb.weight * (s.r_safe - d) * (s.r_safe - d) * dt;
                    }
                    nearest = nearest.min(if i == 0 {
                        d
                    } else {
                        let (a, ab) = (rel[i - 1], *r - rel[i - 1]);
                        let u = if ab.length_squared() > 0.0 {
                            (-a.dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        (a + ab * u).length()
                    });
                }
            }
            let norm = s.r_safe * s.r_safe * pb.window;
            assert!(
                (e.min_neighbour_distance - nearest).abs() < 1e-9,
                "case {case}: {} vs {nearest}",
                e.min_neighbour_distance
            );
            assert!((e.neighbours - penalty / norm).abs() < 1e-9 * (1.0 + penalty), "case {case}");
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked} evaluations checked");
}

/// The largest acceleration step a plan asks: from `a0` at its start, into each later segment,
/// and into each segment's end (its acceleration `STEP_RESPONSE` before).
fn largest_step(plan: &Plan, a0: DVec3) -> f64 {
    let mut worst: f64 = 0.0;
    for (n, seg) in plan.segments().iter().enumerate() {
        let start = seg.state(seg.t_start()).a;
        worst = worst.max(if n == 0 { (start - a0).length() } else { start.length() });
        worst = worst.max(seg.state(seg.t_end() - planner::STEP_RESPONSE).a.length());
    }
    worst
}

#[test]
fn an_acceleration_step_beyond_the_free_bound_costs_and_the_solvers_start_within_it() {
    // 40 m to a goal at rest in 20 s, from rest: k = 0.1 starts at 2 m/s² (0.2 / k), k = 0.3 at
    // 0.67 and ends gently (its acceleration 0.2 s before the end far under END_FREE).
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let off = settings(solver);
        assert_eq!(off.weights.steps, 0.0, "off by default");
        let s = Settings { weights: planner::Weights { steps: 10.0, ..off.weights }, ..off };
        let p = problem(
            &s,
            &[],
            &[],
            DVec3::new(0.0, 0.0, -20.0),
            DVec3::new(40.0, 0.0, -20.0),
            DVec3::ZERO,
            Shape::Single,
        );
        let sharp = p.evaluate(&[0.1; 3]);
        let over: f64 = (2.0 - planner::STEP_FREE) / s.a_max;
        assert!((sharp.steps - over * over).abs() < 1e-9, "{sharp:?}");
        let gentle = p.evaluate(&[0.3; 3]);
        assert_eq!(gentle.steps, 0.0, "{gentle:?}");
        // The same start flown already (the plan in force asks 2 m/s² now): no step.
        let flying = Problem { a0: DVec3::new(2.0, 0.0, 0.0), ..p.clone() };
        let e = flying.evaluate(&[0.1; 3]);
        assert!(e.steps < 1e-12 && (sharp.cost - e.cost - s.weights.steps * sharp.steps).abs() < 1e-9, "{e:?}");
        // From the sharp warm start, both solvers end within the free bounds, arriving exactly.
        let sol = solve(&p, &[0.1; 3], 3).unwrap();
        assert!(sol.evaluation.feasible(&s) && sol.evaluation.steps == 0.0, "{solver:?}: {:?}", sol.evaluation);
        assert!(largest_step(&sol.plan, DVec3::ZERO) <= planner::STEP_FREE, "{solver:?}");
        let end = sol.plan.state(20.0);
        assert!(end.p.distance(p.p_goal) < 1e-9 && end.v.length() < 1e-9, "{solver:?}: exact arrival");
    }
}
