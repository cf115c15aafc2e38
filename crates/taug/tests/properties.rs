//! Property tests over random valid inputs: boundary conditions, derivatives, extrema, the 17-number form.

use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// A fixed seed: CI runs the same cases every time (set PROPTEST_RNG_SEED to explore others).
fn config(cases: u32) -> ProptestConfig {
    let seed = std::env::var("PROPTEST_RNG_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x7a05);
    ProptestConfig { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..ProptestConfig::default() }
}
use taug::{Axis, Trajectory, TrajectoryParams};

/// A random axis that tau-G accepts, with ρ kept off the edge cases that have their own tests.
fn axis_strategy(k_lo: f64, k_hi: f64) -> impl Strategy<Value = Axis> {
    (-100.0..100.0f64, -6.0..6.0f64, -100.0..100.0f64, -6.0..6.0f64, 0.5..60.0f64, k_lo..k_hi)
        .prop_filter_map("tau-G must accept the axis", |(x0, v0, xt, vt, t, k)| {
            Axis::new(x0, v0, xt, vt, t, k).ok().filter(|a| !a.is_uniform() && a.rho() > -1.99)
        })
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + a.abs().max(b.abs()))
}

/// The speed scale of an axis: the largest |v| on the segment.
fn v_scale(axis: &Axis) -> f64 {
    axis.max_abs_velocity().v.abs().max(1e-3)
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn boundary_conditions_hold(axis in axis_strategy(0.02, 0.98)) {
        let s0 = axis.state(0.0);
        let st = axis.state(axis.duration());
        prop_assert!(rel(s0.x, axis.x0()) <= 1e-9);
        prop_assert!(rel(s0.v, axis.v0()) <= 1e-9);
        prop_assert!(rel(st.x, axis.x_goal()) <= 1e-9);
        prop_assert!(rel(st.v, axis.v_goal()) <= 1e-9);
        // Just before T the state is already at the goal to within the boundary tolerance.
        let near = axis.state(axis.duration() * (1.0 - 1e-12));
        prop_assert!((near.x - axis.x_goal()).abs() <= 1e-9 * (1.0 + axis.x_goal().abs() + axis.chi0().abs()));
        prop_assert!(s0.a.is_finite());
    }

    #[test]
    fn acceleration_vanishes_at_t_for_k_below_one_half(axis in axis_strategy(0.05, 0.45)) {
        let t = axis.duration();
        prop_assert_eq!(axis.state(t).a, 0.0);
        // Near T, |a| ~ (T - t)^(1/k - 2): it shrinks towards T at that rate.
        let a1 = axis.state(t * (1.0 - 1e-6)).a.abs();
        let a2 = axis.state(t * (1.0 - 1e-8)).a.abs();
        prop_assert!(a2 <= a1);
        if a1 > 1e-200 {
            let expected = (1e-2f64).powf(1.0 / axis.k() - 2.0);
            prop_assert!((a2 / a1 / expected - 1.0).abs() < 0.05, "ratio {} expected {}", a2 / a1, expected);
        }
    }

    #[test]
    fn closed_form_extrema_agree_with_dense_sampling(axis in axis_strategy(0.05, 0.45)) {
        let t_end = axis.duration();
        let scale = v_scale(&axis);
        for e in axis.velocity_extrema().iter() {
            prop_assert!(e.t > 0.0 && e.t < t_end);
            let s = axis.state(e.t);
            prop_assert!((s.v - e.v).abs() <= 1e-9 * scale, "v {} vs {}", s.v, e.v);
            // Stationary: v(t* ± h) is on the same side of v*.
            let h = 1e-4 * t_end;
            let (l, r) = (axis.state(e.t - h).v - e.v, axis.state(e.t + h).v - e.v);
            prop_assert!(l * r >= -1e-18 * scale * scale, "not an extremum: {} {}", l, r);
        }
        let n = 4000;
        let dense = (0..=n).map(|i| axis.state(t_end * i as f64 / n as f64).v.abs()).fold(0.0, f64::max);
        let peak = axis.max_abs_velocity().v.abs();
        prop_assert!(peak >= dense - 1e-9 * scale, "closed form {} below sampled {}", peak, dense);
        prop_assert!(peak <= dense + 1e-3 * scale, "closed form {} far above sampled {}", peak, dense);
    }

    #[test]
    fn velocity_is_the_derivative_of_position(axis in axis_strategy(0.1, 0.45), s in 0.05..0.95f64) {
        let t = s * axis.duration();
        let h = 1e-5 * axis.duration();
        let st = axis.state(t);
        let fd_v = (axis.state(t + h).x - axis.state(t - h).x) / (2.0 * h);
        let fd_a = (axis.state(t + h).v - axis.state(t - h).v) / (2.0 * h);
        let scale = v_scale(&axis);
        prop_assert!((fd_v - st.v).abs() <= 1e-6 * scale, "v {} fd {}", st.v, fd_v);
        let a_scale = scale / axis.duration() * 100.0;
        prop_assert!((fd_a - st.a).abs() <= 1e-6 * a_scale, "a {} fd {}", st.a, fd_a);
    }
}

fn params_strategy() -> impl Strategy<Value = Trajectory> {
    let v3 = |r: f64| [-r..r, -r..r, -r..r];
    (-50.0..200.0f64, 0.5..60.0f64, v3(150.0), v3(6.0), v3(150.0), v3(6.0), [0.05..0.45f64, 0.05..0.45, 0.05..0.45])
        .prop_filter_map("valid trajectory", |(t_start, duration, p0, v0, p_goal, v_goal, k)| {
            Trajectory::new(TrajectoryParams { t_start, duration, p0, v0, p_goal, v_goal, k }).ok()
        })
}

proptest! {
    #![proptest_config(config(500))]

    #[test]
    fn seventeen_numbers_round_trip(traj in params_strategy()) {
        let flat = traj.params().to_array();
        prop_assert_eq!(flat.len(), TrajectoryParams::LEN);
        let rebuilt = Trajectory::from_array(flat).unwrap();
        prop_assert_eq!(rebuilt.params(), traj.params());
        for ((ta, a), (tb, b)) in traj.sample(0.25).zip(rebuilt.sample(0.25)) {
            prop_assert_eq!(ta, tb);
            prop_assert_eq!(a, b);
        }
    }

    #[test]
    fn max_speed_is_the_sampled_maximum(traj in params_strategy()) {
        let n = 2000;
        let dense = (0..=n)
            .map(|i| traj.state(traj.t_start() + traj.duration() * i as f64 / n as f64).v.length())
            .fold(0.0, f64::max);
        let peak = traj.max_speed();
        prop_assert!(peak.speed >= dense * (1.0 - 1e-9), "{} < {}", peak.speed, dense);
        prop_assert!(peak.speed <= traj.speed_bound() * (1.0 + 1e-9));
        prop_assert!((traj.state(peak.t).v.length() - peak.speed).abs() <= 1e-9 * (1.0 + peak.speed));
    }

    #[test]
    fn max_acceleration_is_the_sampled_maximum(traj in params_strategy()) {
        let n = 2000;
        let dense = (0..n)
            .map(|i| traj.state(traj.t_start() + traj.duration() * i as f64 / n as f64).a.length())
            .fold(0.0, f64::max);
        let peak = traj.max_acceleration();
        prop_assert!(peak.value >= dense * (1.0 - 1e-9), "{} < {}", peak.value, dense);
        prop_assert!((traj.state(peak.t).a.length() - peak.value).abs() <= 1e-6 * (1.0 + peak.value));
    }

    #[test]
    fn a_peak_within_a_limit_is_the_peak_and_one_beyond_it_is_none(traj in params_strategy(), f in 0.5..0.999f64) {
        let speed = traj.max_speed();
        prop_assert_eq!(traj.max_speed_within(speed.speed * (1.0 + 1e-12)), Some(speed));
        if speed.speed > 0.0 {
            prop_assert_eq!(traj.max_speed_within(speed.speed * f), None);
        }
        let by = |a: glam::DVec3| a.truncate().length() + 1.4 * a.z.abs();
        let accel = traj.max_acceleration_by(by);
        prop_assert_eq!(traj.max_acceleration_by_within(by, accel.value * (1.0 + 1e-12)), Some(accel));
        if accel.value > 0.0 {
            prop_assert_eq!(traj.max_acceleration_by_within(by, accel.value * f), None);
        }
    }

    #[test]
    fn the_jet_is_the_derivative_of_the_state(axis in axis_strategy(0.05, 0.45), f in 0.02..0.98f64) {
        let t = f * axis.duration();
        let j = axis.jet(t);
        prop_assert_eq!(j.state, axis.state(t));
        let rebuilt = |k: f64, x0: f64, xt: f64| Axis::new(x0, axis.v0(), xt, axis.v_goal(), axis.duration(), k).ok();
        let (k, x0, xt) = (axis.k(), axis.x0(), axis.x_goal());
        // Central differences where both neighbours are valid axes.
        let check = |name: &str, d: taug::AxisState, lo: Option<Axis>, hi: Option<Axis>, h: f64| -> Result<(), TestCaseError> {
            let (Some(lo), Some(hi)) = (lo, hi) else { return Ok(()) };
            let (a, b) = (lo.state(t), hi.state(t));
            let fd = [(b.x - a.x) / (2.0 * h), (b.v - a.v) / (2.0 * h), (b.a - a.a) / (2.0 * h)];
            for (an, (num, what)) in [d.x, d.v, d.a].into_iter().zip(fd.into_iter().zip(["x", "v", "a"])) {
                prop_assert!((an - num).abs() <= 1e-4 * (1.0 + an.abs().max(num.abs())), "d{what}/d{name}: {an} vs {num}");
            }
            Ok(())
        };
        let h = 1e-6;
        check("k", j.dk, rebuilt(k - h, x0, xt), rebuilt(k + h, x0, xt), h)?;
        let h = 1e-6 * (1.0 + axis.chi0().abs());
        check("x0", j.dx0, rebuilt(k, x0 - h, xt), rebuilt(k, x0 + h, xt), h)?;
        check("xT", j.dxt, rebuilt(k, x0, xt - h), rebuilt(k, x0, xt + h), h)?;
    }
}

#[test]
fn the_peak_of_a_measure_of_the_acceleration_is_the_peak_of_its_norm_for_the_norm() {
    let traj = Trajectory::new(TrajectoryParams {
        t_start: 2.0,
        duration: 7.0,
        p0: [0.0, 1.0, -20.0],
        v0: [2.0, -1.0, 0.5],
        p_goal: [30.0, 4.0, -26.0],
        v_goal: [1.0, 0.0, 0.0],
        k: [0.3, 0.2, 0.35],
    })
    .unwrap();
    let plain = traj.max_acceleration();
    let by = traj.max_acceleration_by(|a| a.length());
    assert!((plain.value - by.value).abs() < 1e-12 && (plain.t - by.t).abs() < 1e-9, "{plain:?} {by:?}");
    // Upward (NED -z) counted twice: the peak moves to where the climb is hardest.
    let up = traj.max_acceleration_by(|a| glam::DVec3::new(a.x, a.y, if a.z < 0.0 { 2.0 * a.z } else { a.z }).length());
    assert!(up.value >= plain.value);
}
