//! Benchmarks: one RK4 physics step of one vehicle, the controller, and both together.

use divan::{Bencher, black_box};
use glam::DVec3;
use vehicle::{Controller, Gains, QuadModel, QuadParams, QuadState, Reference, Vehicle};

fn main() {
    divan::main();
}

fn moving_state() -> QuadState {
    QuadState {
        p: DVec3::new(10.0, 5.0, -20.0),
        v: DVec3::new(3.0, -1.0, 0.2),
        yaw: 0.3,
        pitch: -0.05,
        roll: 0.02,
        omega: DVec3::new(0.01, -0.02, 0.005),
    }
}

#[divan::bench]
fn physics_step_rk4(b: Bencher) {
    let model = QuadModel::new(QuadParams::corke());
    let w = [850.0, 870.0, 860.0, 865.0];
    let s = moving_state();
    b.bench_local(|| model.step(black_box(&s), black_box(&w), 1e-3));
}

#[divan::bench]
fn controller_and_mixer(b: Bencher) {
    let model = QuadModel::new(QuadParams::corke());
    let mut c = Controller::new(Gains::default());
    let s = moving_state();
    let r = Reference { p: DVec3::new(10.1, 5.0, -20.0), v: DVec3::new(3.0, -1.0, 0.0), ..Reference::default() };
    b.bench_local(|| c.rotors(&model, black_box(&s), black_box(&r), 1e-3));
}

#[divan::bench]
fn vehicle_step(b: Bencher) {
    let mut v = Vehicle::new(QuadParams::corke(), Gains::default(), moving_state());
    let r = Reference { p: DVec3::new(10.1, 5.0, -20.0), v: DVec3::new(3.0, -1.0, 0.0), ..Reference::default() };
    b.bench_local(|| v.step(black_box(&r), 1e-3));
}

#[divan::bench]
fn derivative_only(b: Bencher) {
    let model = QuadModel::new(QuadParams::corke());
    let w = [850.0, 870.0, 860.0, 865.0];
    let s = moving_state();
    b.bench_local(|| model.derivative(black_box(&s), black_box(&w)));
}

#[divan::bench]
fn sin_cos_small(b: Bencher) {
    b.bench_local(|| vehicle::sin_cos(black_box(0.05)));
}

#[divan::bench]
fn sin_cos_libm(b: Bencher) {
    b.bench_local(|| black_box(0.05f64).sin_cos());
}
