//! The numbers MATH.md section 2 states, reproduced: the paper's example, extrema, validity, degenerate axes.

use taug::{Axis, AxisError, TauD, Trajectory, TrajectoryParams};

fn paper_axis(k: f64) -> Axis {
    Axis::new(0.0, -0.4, 5.0, 0.1, 10.0, k).unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn paper_example_table() {
    // (k, [(x, v, a) at t = 0, 5, 10]) from MATH.md 2.2, rounded to 4 decimals.
    let table = [
        (0.1, [(0.0, -0.4, 0.8437), (4.1612, 0.5337, -0.4020), (5.0, 0.1, 0.0)]),
        (0.2, [(0.0, -0.4, 0.4500), (3.0836, 0.9716, -0.2112), (5.0, 0.1, 0.0)]),
        (0.3, [(0.0, -0.4, 0.3229), (2.2296, 0.9970, -0.0014), (5.0, 0.1, 0.0)]),
        (0.4, [(0.0, -0.4, 0.2625), (1.6353, 0.9185, 0.1052), (5.0, 0.1, 0.0)]),
    ];
    for (k, rows) in table {
        let axis = paper_axis(k);
        for (t, (x, v, a)) in [0.0, 5.0, 10.0].into_iter().zip(rows) {
            let s = axis.state(t);
            assert!(close(s.x, x, 1e-4) && close(s.v, v, 1e-4) && close(s.a, a, 1e-4), "k={k} t={t}: {s:?}");
        }
    }
}

#[test]
fn lee_peak_time_for_original_tau_g() {
    for k in [0.1, 0.2, 0.3, 0.4] {
        let axis = Axis::original_tau_g(0.0, 10.0, 4.0, k).unwrap();
        assert_eq!(axis.rho(), 0.0);
        let ext: Vec<_> = axis.velocity_extrema().iter().collect();
        assert_eq!(ext.len(), 1);
        let t_star = 4.0 * (k / (2.0 - k)).sqrt();
        assert!(close(ext[0].t, t_star, 1e-12), "k={k}");
        assert!(close(ext[0].v, axis.state(t_star).v, 1e-9));
    }
}

#[test]
fn extrema_of_the_paper_example_agree_with_dense_sampling() {
    for k in [0.1, 0.2, 0.3, 0.4] {
        let axis = paper_axis(k);
        let ext: Vec<_> = axis.velocity_extrema().iter().collect();
        // Dense search of v's interior maxima and minima.
        let n = 200_000;
        let v: Vec<f64> = (0..=n).map(|i| axis.state(10.0 * i as f64 / n as f64).v).collect();
        let mut found = vec![];
        for i in 1..n {
            if (v[i] - v[i - 1]) * (v[i + 1] - v[i]) < 0.0 {
                found.push((10.0 * i as f64 / n as f64, v[i]));
            }
        }
        assert_eq!(ext.len(), found.len(), "k={k}: {ext:?} vs {found:?}");
        for (e, (t, vv)) in ext.iter().zip(found) {
            assert!(close(e.t, t, 1e-3) && close(e.v, vv, 1e-6), "k={k}: {e:?} vs {t} {vv}");
        }
    }
}

#[test]
fn two_extrema_example() {
    // x0 = 0, xT = 5, v0 = -5, vT = 0, T = 10, k = 0.3: -6.30 m/s at 1.12 s, +6.30 m/s at 6.38 s.
    let axis = Axis::new(0.0, -5.0, 5.0, 0.0, 10.0, 0.3).unwrap();
    assert!(close(axis.rho(), 3.0, 1e-12));
    let ext: Vec<_> = axis.velocity_extrema().iter().collect();
    assert_eq!(ext.len(), 2);
    assert!(close(ext[0].t, 1.12, 5e-3) && close(ext[0].v, -6.30, 5e-3), "{:?}", ext[0]);
    assert!(close(ext[1].t, 6.38, 5e-3) && close(ext[1].v, 6.30, 5e-3), "{:?}", ext[1]);
    for e in &ext {
        assert!(close(axis.state(e.t).v, e.v, 1e-9));
        assert!(axis.state(e.t).a.abs() < 1e-9);
    }
    let peak = axis.max_abs_velocity();
    assert!(peak.v.abs() > 6.29 && peak.v.abs() > 5.0);
}

#[test]
fn extrema_count_follows_the_rho_table() {
    let k: f64 = 0.3;
    let sigma = (k / (2.0 - k)).sqrt();
    let lower = -2.0 * sigma / (1.0 + sigma);
    let upper = 2.0 * sigma / (1.0 - sigma);
    // Choose Δv0 so that ρ = k Δv0 T / χ0 hits the wanted value (x0 = 0, xT = 10, vT = 0, T = 10).
    let with_rho = |rho: f64| Axis::new(0.0, -rho * 10.0 / (k * 10.0), 10.0, 0.0, 10.0, k).unwrap();
    for (rho, expected) in [
        (-1.9, 0),
        (-1.0, 0),
        (lower - 1e-3, 0),
        (lower + 1e-3, 1),
        (0.0, 1),
        (upper - 1e-3, 1),
        (upper + 1e-3, 2),
        (5.0, 2),
    ] {
        let axis = with_rho(rho);
        assert!(close(axis.rho(), rho, 1e-9));
        assert_eq!(axis.velocity_extrema().len(), expected, "rho={rho}");
    }
}

#[test]
fn rho_minus_one_is_the_linear_guide() {
    // ρ = -1: χ0 = 10, k = 0.25, T = 4 needs Δv0 = -10.
    let axis = Axis::new(0.0, 10.0, 10.0, 0.0, 4.0, 0.25).unwrap();
    assert_eq!(axis.rho(), -1.0);
    for i in 0..=40 {
        let t = 0.1 * i as f64;
        let s = axis.state(t);
        let u: f64 = 1.0 - t / 4.0; // u = 1 - s exactly
        assert!(close(s.x, 10.0 - 10.0 * u.powi(4), 1e-12), "t={t}");
        assert!(close(s.v, 10.0 * u.powi(3), 1e-12), "t={t}");
        assert!(s.x.is_finite() && s.v.is_finite() && s.a.is_finite());
    }
    assert!(axis.velocity_extrema().is_empty());
}

#[test]
fn rho_minus_two_is_the_double_root() {
    let axis = Axis::new(0.0, 8.0, 10.0, 0.0, 10.0, 0.25).unwrap();
    assert_eq!(axis.rho(), -2.0);
    for i in 0..=100 {
        let t = 0.1 * i as f64;
        let s = axis.state(t);
        let u: f64 = (1.0 - t / 10.0).powi(2);
        assert!(close(s.x, 10.0 - 10.0 * u.powi(4), 1e-12), "t={t}: {s:?}");
        assert!(s.v >= -1e-12, "no overshoot with a double root");
    }
    let end = axis.state(10.0);
    assert_eq!((end.x, end.v, end.a), (10.0, 0.0, 0.0));
}

#[test]
fn rho_below_minus_two_is_rejected_with_the_bound() {
    // ρ = 0.3 * (-10) * 10 / 10 = -3; valid k for this axis is at most 0.2.
    let err = Axis::new(0.0, 10.0, 10.0, 0.0, 10.0, 0.3).unwrap_err();
    match err {
        AxisError::Invalid { k, rho, k_max } => {
            assert_eq!(k, 0.3);
            assert!(close(rho, -3.0, 1e-12));
            assert!(close(k_max, 0.2, 1e-12));
        }
        other => panic!("{other:?}"),
    }
    assert!(Axis::new(0.0, 10.0, 10.0, 0.0, 10.0, 0.2).is_ok());
    assert!(err.to_string().contains("-2"), "{err}");
}

#[test]
fn zero_gap_cases() {
    // χ0 = 0 and Δv0 = 0: uniform motion, whatever k.
    let axis = Axis::new(1.0, 2.0, 21.0, 2.0, 10.0, 0.3).unwrap();
    assert!(axis.is_uniform());
    for t in [0.0, 3.3, 10.0, 12.0] {
        let s = axis.state(t);
        assert_eq!((s.x, s.v, s.a), (1.0 + 2.0 * t, 2.0, 0.0));
    }
    // At rest and staying there.
    let rest = Axis::new(-20.0, 0.0, -20.0, 0.0, 5.0, 0.3).unwrap();
    assert!(rest.is_uniform());
    assert_eq!(rest.state(2.0).x, -20.0);
    // χ0 = 0 with Δv0 ≠ 0: an error value, not a NaN.
    let err = Axis::new(0.0, 1.0, 20.0, 2.0, 10.0, 0.3).unwrap_err();
    assert!(matches!(err, AxisError::Degenerate { .. }), "{err:?}");
    // Nearly zero gap, ρ ≈ 1e10: also degenerate.
    let err = Axis::new(0.0, 1.0, 20.0 + 1e-12, 2.0, 10.0, 0.3).unwrap_err();
    assert!(matches!(err, AxisError::Degenerate { .. }), "{err:?}");
}

#[test]
fn bad_inputs_are_errors() {
    assert_eq!(Axis::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.3), Err(AxisError::Duration(0.0)));
    assert_eq!(Axis::new(0.0, 0.0, 1.0, 0.0, -1.0, 0.3), Err(AxisError::Duration(-1.0)));
    assert!(matches!(Axis::new(0.0, 0.0, 1.0, 0.0, f64::NAN, 0.3), Err(AxisError::Duration(_))));
    assert_eq!(Axis::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0), Err(AxisError::Coupling(0.0)));
    assert_eq!(Axis::new(0.0, 0.0, 1.0, 0.0, 1.0, 1.0), Err(AxisError::Coupling(1.0)));
    assert!(matches!(Axis::new(f64::INFINITY, 0.0, 1.0, 0.0, 1.0, 0.3), Err(AxisError::NotFinite { name: "x0", .. })));
}

#[test]
fn acceleration_at_t_for_k_at_and_above_one_half() {
    let half = paper_axis(0.5);
    let rho = half.rho();
    let expected = -2.0 * half.chi0() * (rho + 2.0).powi(2) / 100.0;
    assert!(close(half.state(10.0).a, expected, 1e-12));
    assert!(close(half.state(10.0 - 1e-7).a, expected, 1e-5));
    let above = paper_axis(0.7);
    assert!(above.state(10.0).a.is_infinite());
    assert_eq!(above.state(10.0).v, 0.1);
}

#[test]
fn after_the_end_the_goal_velocity_carries_on() {
    let traj = Trajectory::new(TrajectoryParams {
        t_start: 5.0,
        duration: 10.0,
        p0: [0.0, 0.0, -20.0],
        v0: [-0.4, 1.0, 0.0],
        p_goal: [5.0, 8.0, -20.0],
        v_goal: [0.1, 2.0, 0.0],
        k: [0.3, 0.2, 0.4],
    })
    .unwrap();
    let s = traj.state(17.0);
    assert!(close(s.p.x, 5.2, 1e-12) && close(s.p.y, 12.0, 1e-12) && s.p.z == -20.0);
    assert_eq!(s.v.to_array(), [0.1, 2.0, 0.0]);
    assert_eq!(s.a.to_array(), [0.0, 0.0, 0.0]);
    // Before the start: the start state extrapolated with v0.
    let b = traj.state(4.0);
    assert!(close(b.p.x, 0.4, 1e-12) && close(b.p.y, -1.0, 1e-12));
}

#[test]
fn tau_d_sets_its_own_arrival_time_and_cannot_close_an_opening_gap() {
    // Closing gap: χ0 = -5 (goal ahead), χ̇0 = 1 → τ0 = -5; with k = 0.2 it arrives at 25 s.
    let d = TauD::new(-5.0, 1.0, 0.2).unwrap();
    assert!(close(d.arrival_time(), 25.0, 1e-12));
    assert!(close(d.gap(0.0).0, -5.0, 1e-12) && close(d.gap(0.0).1, 1.0, 1e-12));
    assert_eq!(d.gap(25.0).0, 0.0);
    // The paper's example has τ0 = χ0/Δv0 > 0: tau-D fails, improved tau-G does it in the chosen T.
    let axis = paper_axis(0.2);
    let tau0 = axis.chi0() / axis.dv0();
    assert!(tau0 > 0.0);
    assert!(TauD::new(axis.chi0(), axis.dv0(), 0.2).is_err());
    assert_eq!(axis.state(10.0).x, 5.0);
}
