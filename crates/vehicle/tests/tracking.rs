//! Tracking: the controller flies improved tau-G trajectories on the full model within centimetres.

use glam::DVec3;
use taug::{Trajectory, TrajectoryParams};
use vehicle::{Gains, QuadParams, QuadState, Reference, TrackReport, track};

fn fly(params: TrajectoryParams) -> TrackReport {
    let traj = Trajectory::new(params).unwrap();
    let start = traj.state(traj.t_start());
    let initial = QuadState::trimmed(start.p, start.v, start.a, 0.0, 9.81);
    let reference = |t: f64| {
        let s = traj.state(t);
        Reference { p: s.p, v: s.v, a: s.a, yaw: 0.0 }
    };
    let report =
        track(QuadParams::corke(), Gains::default(), initial, reference, traj.t_start(), traj.t_end(), 1e-3).unwrap();
    println!("{report:#?}");
    report
}

fn assert_good(r: &TrackReport) {
    assert!(r.rms_position_error_m < 0.10, "{r:?}");
    assert!(r.arrival_position_error_m < 0.05, "{r:?}");
    assert!(r.arrival_velocity_error_mps < 0.05, "{r:?}");
    assert_eq!(r.rotor_saturated_fraction, 0.0, "{r:?}");
}

/// MATH.md 2.2's example on every axis (z climbs 5 m).
pub fn paper_example_3d(k: f64) -> TrajectoryParams {
    TrajectoryParams {
        t_start: 0.0,
        duration: 10.0,
        p0: [0.0, 0.0, -20.0],
        v0: [-0.4, -0.4, 0.4],
        p_goal: [5.0, 5.0, -25.0],
        v_goal: [0.1, 0.1, -0.1],
        k: [k; 3],
    }
}

#[test]
fn paper_example_in_3d() {
    for k in [0.1, 0.2, 0.3, 0.4] {
        assert_good(&fly(paper_example_3d(k)));
    }
}

#[test]
fn fifty_metres_in_twenty_seconds_ending_at_two_metres_per_second() {
    let r = fly(TrajectoryParams {
        t_start: 0.0,
        duration: 20.0,
        p0: [0.0, 0.0, -20.0],
        v0: [0.0, 0.0, 0.0],
        p_goal: [50.0, 0.0, -20.0],
        v_goal: [2.0, 0.0, 0.0],
        k: [0.3, 0.3, 0.3],
    });
    assert_good(&r);
    // Diagonal and climbing, from a moving start.
    let r = fly(TrajectoryParams {
        t_start: 5.0,
        duration: 20.0,
        p0: [10.0, 10.0, -20.0],
        v0: [1.0, 0.5, 0.0],
        p_goal: [45.0, 45.0, -30.0],
        v_goal: [1.5, 1.2, 0.0],
        k: [0.3, 0.25, 0.35],
    });
    assert_good(&r);
}

#[test]
fn trimmed_state_produces_the_asked_acceleration() {
    let m = vehicle::QuadModel::new(QuadParams::corke());
    for (a, yaw) in [(DVec3::new(1.0, -0.5, -0.3), 0.0), (DVec3::new(-2.0, 1.0, 0.5), 1.2)] {
        let s = QuadState::trimmed(DVec3::new(0.0, 0.0, -20.0), DVec3::ZERO, a, yaw, 9.81);
        let f = 4.0 * (a - DVec3::new(0.0, 0.0, 9.81));
        let w = (f.length() / (4.0 * m.b())).sqrt();
        let d = m.derivative(&s, &[w; 4]);
        assert!((d.v - a).length() < 1e-9, "{:?} vs {a:?}", d.v);
    }
}

#[test]
fn hover_hold_stays_put() {
    let p = DVec3::new(3.0, 4.0, -20.0);
    let r =
        track(QuadParams::corke(), Gains::default(), QuadState::at_rest(p), |_| Reference::hover(p), 0.0, 5.0, 1e-3)
            .unwrap();
    assert!(r.max_position_error_m < 1e-6, "{r:?}");
}

/// The top of the speeds a mission may set (`scenario::TRACKED_SPEED`): from rest at 3 m/s² to
/// 30 m/s along x, then 10 s of cruise. The model has no body drag; blade flapping grows with
/// speed and the integral takes it up.
#[test]
fn thirty_metres_per_second_is_tracked() {
    let (v, a) = (30.0, 3.0);
    let ta = v / a;
    let z = -20.0;
    let reference = move |t: f64| {
        let (x, vx, ax) = if t < ta { (0.5 * a * t * t, a * t, a) } else { (0.5 * a * ta * ta + v * (t - ta), v, 0.0) };
        Reference { p: DVec3::new(x, 0.0, z), v: DVec3::new(vx, 0.0, 0.0), a: DVec3::new(ax, 0.0, 0.0), yaw: 0.0 }
    };
    let initial = QuadState::trimmed(DVec3::new(0.0, 0.0, z), DVec3::ZERO, DVec3::new(a, 0.0, 0.0), 0.0, 9.81);
    let r = track(QuadParams::corke(), Gains::default(), initial, reference, 0.0, ta + 10.0, 1e-3).unwrap();
    assert!(r.max_position_error_m < 0.1, "{r:?}");
    assert!(r.arrival_position_error_m < 0.05, "{r:?}");
    assert!(r.arrival_velocity_error_mps < 0.05, "{r:?}");
}

/// A reference from a level rest at 20 m: `a1` along x for 0.1 s, then `a2` until 0.5 s, then
/// coasting, as the first plans of a swap and a replan at the next sensing instant ask.
fn steps_from_rest(a1: f64, a2: f64) -> TrackReport {
    let (t1, t2) = (0.1f64, 0.5f64);
    let reference = |t: f64| {
        let a = if t < t1 {
            a1
        } else if t < t2 {
            a2
        } else {
            0.0
        };
        let (v1, p1) = (a1 * t.min(t1), 0.5 * a1 * t.min(t1).powi(2));
        let d2 = (t.min(t2) - t1).max(0.0);
        let (v2, p2) = (v1 + a2 * d2, p1 + v1 * d2 + 0.5 * a2 * d2 * d2);
        let p = p2 + v2 * (t - t2).max(0.0);
        Reference { p: DVec3::new(p, 0.0, -20.0), v: DVec3::new(v2, 0.0, 0.0), a: DVec3::new(a, 0.0, 0.0), yaw: 0.0 }
    };
    let initial = QuadState::at_rest(DVec3::new(0.0, 0.0, -20.0));
    track(QuadParams::corke(), Gains::default(), initial, reference, 0.0, 3.0, 1e-3).unwrap()
}

/// What the README's Safety section says of the tracking budget beyond one step from trimmed
/// flight: Corke's quadrotor hovers at 861 of its 1000 rad/s (thrust 1.35 times its weight), so
/// an acceleration step asks several times the pitch torque its rotors have; they clip, the
/// clipped collective lets it sink, and steps in a row stack. When the controller or the mixer
/// changes this, the README's sentence changes with it.
#[test]
fn acceleration_steps_in_a_row_from_rest_saturate_the_rotors_and_stack() {
    let p = QuadParams::corke();
    assert!((p.hover_rotor_speed() - 861.0).abs() < 1.0 && (p.thrust_to_weight() - 1.35).abs() < 0.01);
    let one = steps_from_rest(2.2, 0.0);
    let two = steps_from_rest(2.2, -1.4);
    let hard = steps_from_rest(3.0, -3.0);
    println!("one {one:?}\ntwo {two:?}\nhard {hard:?}");
    // One step of 2.2 m/s² from rest: 0.17 m, more than the 0.045 x 2.2 + 0.02 = 0.12 m budget.
    assert!((0.15..0.20).contains(&one.max_position_error_m) && one.rotor_saturated_fraction > 0.2, "{one:?}");
    // The same and a reversal 0.1 s later: 0.39 m; +3 then -3: 1.2 m.
    assert!((0.35..0.43).contains(&two.max_position_error_m) && two.rotor_saturated_fraction > 0.4, "{two:?}");
    assert!((1.1..1.3).contains(&hard.max_position_error_m), "{hard:?}");
}
