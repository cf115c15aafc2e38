//! The model's physics and sign conventions: hover, roll, pitch, yaw, free fall, the mixer, the ground.

use glam::DVec3;
use vehicle::{Command, QuadModel, QuadParams, QuadState, mix};

fn model() -> QuadModel {
    QuadModel::new(QuadParams::corke())
}

fn hover_speed() -> f64 {
    QuadParams::corke().hover_rotor_speed()
}

/// Integrates with fixed rotor speeds for `seconds` at 1 ms.
fn fly(m: &QuadModel, mut s: QuadState, w: [f64; 4], seconds: f64) -> QuadState {
    for _ in 0..(seconds * 1000.0).round() as usize {
        s = m.step(&s, &w, 1e-3);
    }
    s
}

#[test]
fn derived_parameters_match_the_toolbox() {
    let p = QuadParams::corke();
    assert!((p.cq() - 2.3515e-4).abs() < 1e-8);
    assert!((p.thrust_coef() - 1.32336e-5).abs() < 1e-9);
    assert!((p.torque_coef() - 1.06972e-7).abs() < 1e-11);
    assert!((p.lock_number() - 2.6781).abs() < 1e-3);
    assert!((p.thrust_to_weight() - 1.35).abs() < 0.01);
}

#[test]
fn hover_is_an_equilibrium_at_about_861_rad_s() {
    let w0 = hover_speed();
    assert!((w0 - 861.0).abs() < 1.0, "{w0}");
    let m = model();
    let s = QuadState::at_rest(DVec3::new(0.0, 0.0, -20.0));
    let d = m.derivative(&s, &[w0; 4]);
    assert!(d.v.length() < 1e-12, "{:?}", d.v);
    assert!(d.omega.length() < 1e-12, "{:?}", d.omega);
    let after = fly(&m, s, [w0; 4], 10.0);
    assert!((after.p - s.p).length() < 1e-9, "{:?}", after.p);
    // The mixer asks for the same speeds.
    let rotors = mix(&m, &Command { thrust: 4.0 * 9.81, torque: DVec3::ZERO });
    assert!(rotors.w.iter().all(|w| (w - w0).abs() < 1e-9) && !rotors.saturated);
}

#[test]
fn roll_torque_rolls_right_and_the_vehicle_moves_east() {
    let m = model();
    let w0 = hover_speed();
    // τ_roll = d b (ω4² - ω2²) > 0 with the total thrust unchanged.
    let delta = 2000.0;
    let w = [w0, (w0 * w0 - delta).sqrt(), w0, (w0 * w0 + delta).sqrt()];
    let s = QuadState::at_rest(DVec3::new(0.0, 0.0, -20.0));
    let d = m.derivative(&s, &w);
    assert!(d.omega.x > 0.0 && d.omega.y.abs() < 1e-12 && d.omega.z.abs() < 1e-12, "{:?}", d.omega);
    let after = fly(&m, s, w, 0.5);
    assert!(after.roll > 0.0, "right side down");
    assert!(after.v.y > 0.0, "thrust tilted east");
}

#[test]
fn pitch_torque_raises_the_nose_and_the_vehicle_moves_back() {
    let m = model();
    let w0 = hover_speed();
    // τ_pitch = d b (ω1² - ω3²) > 0: the front rotor pushes harder.
    let delta = 2000.0;
    let w = [(w0 * w0 + delta).sqrt(), w0, (w0 * w0 - delta).sqrt(), w0];
    let s = QuadState::at_rest(DVec3::new(0.0, 0.0, -20.0));
    let d = m.derivative(&s, &w);
    assert!(d.omega.y > 0.0 && d.omega.x.abs() < 1e-12, "{:?}", d.omega);
    let after = fly(&m, s, w, 0.5);
    assert!(after.pitch > 0.0, "nose up");
    assert!(after.v.x < 0.0, "thrust tilted south");
}

#[test]
fn yaw_torque_has_the_sign_of_the_spin_imbalance() {
    let m = model();
    let w0 = hover_speed();
    for delta in [3000.0, -3000.0] {
        // ω1² - ω2² + ω3² - ω4² = 2 delta, total unchanged.
        let hi = (w0 * w0 + delta / 2.0).sqrt();
        let lo = (w0 * w0 - delta / 2.0).sqrt();
        let w = [hi, lo, hi, lo];
        let d = m.derivative(&QuadState::at_rest(DVec3::ZERO.with_z(-20.0)), &w);
        let imbalance = w[0] * w[0] - w[1] * w[1] + w[2] * w[2] - w[3] * w[3];
        assert_eq!(d.omega.z.signum(), imbalance.signum(), "delta {delta}");
        assert!((d.omega.z - m.k() * imbalance / 0.149).abs() < 1e-9);
        // A reaction torque: opposite to the net spin of the rotors (1 and 3 spin negative about z).
        let net_spin: f64 = w.iter().zip(vehicle::SPIN).map(|(w, s)| s * w * w).sum();
        assert_eq!(d.omega.z.signum(), -net_spin.signum());
        assert!(d.v.length() < 1e-9, "pure yaw, no force");
    }
}

#[test]
fn with_rotors_at_their_minimum_it_falls_at_nearly_g() {
    let m = model();
    let w = [QuadParams::corke().rotor_min; 4];
    let s = QuadState::at_rest(DVec3::new(0.0, 0.0, -100.0));
    let d = m.derivative(&s, &w);
    assert!(d.v.z > 9.80 && d.v.z < 9.81, "{}", d.v.z);
    let after = fly(&m, s, w, 1.0);
    assert!((after.v.z - 9.81).abs() < 0.02, "{}", after.v.z);
    assert!((after.p.z - (-100.0 + 9.81 / 2.0)).abs() < 0.02);
}

#[test]
fn the_ground_holds() {
    let m = model();
    let w = [QuadParams::corke().rotor_min; 4];
    let after = fly(&m, QuadState::at_rest(DVec3::new(0.0, 0.0, -1.0)), w, 2.0);
    assert_eq!(after.p.z, 0.0);
    assert!(after.v.z <= 0.0);
}

#[test]
fn mixer_inverts_the_torque_equations_and_clips() {
    let m = model();
    let (b, k, d) = (m.b(), m.k(), 0.315);
    let cmd = Command { thrust: 42.0, torque: DVec3::new(0.3, -0.2, 0.01) };
    let r = mix(&m, &cmd);
    assert!(!r.saturated);
    let w2 = r.w.map(|w| w * w);
    assert!((b * w2.iter().sum::<f64>() - 42.0).abs() < 1e-9);
    assert!((d * b * (w2[3] - w2[1]) - 0.3).abs() < 1e-9);
    assert!((d * b * (w2[0] - w2[2]) + 0.2).abs() < 1e-9);
    assert!((k * (w2[0] - w2[1] + w2[2] - w2[3]) - 0.01).abs() < 1e-9);
    let too_much = mix(&m, &Command { thrust: 100.0, torque: DVec3::ZERO });
    assert!(too_much.saturated && too_much.w.iter().all(|&w| w == 1000.0));
    let none = mix(&m, &Command { thrust: 0.0, torque: DVec3::ZERO });
    assert!(none.saturated && none.w.iter().all(|&w| w == 5.0));
}

#[test]
fn forward_flight_flapping_tilts_thrust_back() {
    let m = model();
    let w0 = hover_speed();
    let s = QuadState { v: DVec3::new(5.0, 0.0, 0.0), ..QuadState::at_rest(DVec3::new(0.0, 0.0, -20.0)) };
    let d = m.derivative(&s, &[w0; 4]);
    assert!(d.v.x < 0.0, "blade flapping acts like drag: {:?}", d.v);
    // Flying east at yaw 90° is forward flight too: the body-frame velocity is what flaps the blades.
    let east = QuadState { v: DVec3::new(0.0, 5.0, 0.0), yaw: std::f64::consts::FRAC_PI_2, ..s };
    let de = m.derivative(&east, &[w0; 4]);
    assert!((de.v.y - d.v.x).abs() < 1e-9 && de.v.x.abs() < 1e-9, "{:?} vs {:?}", de.v, d.v);
}

#[test]
fn fast_sin_cos_agrees_with_the_library() {
    for i in -3000..=3000 {
        let x = i as f64 * 1e-4;
        let (s, c) = vehicle::sin_cos(x);
        assert!((s - x.sin()).abs() <= 2e-16 && (c - x.cos()).abs() <= 2e-16, "{x}");
    }
}
