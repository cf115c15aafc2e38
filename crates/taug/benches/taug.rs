//! Benchmarks of the hot tau-G evaluations: one 3D state and its jet, the closed-form extrema, the max speed.

use divan::{Bencher, black_box};
use taug::{Trajectory, TrajectoryParams};

fn main() {
    divan::main();
}

fn trajectory() -> Trajectory {
    Trajectory::new(TrajectoryParams {
        t_start: 3.0,
        duration: 20.0,
        p0: [10.0, 10.0, -20.0],
        v0: [1.0, -0.5, 0.2],
        p_goal: [60.0, 25.0, -22.0],
        v_goal: [2.0, 0.0, 0.0],
        k: [0.3, 0.25, 0.35],
    })
    .expect("valid benchmark trajectory")
}

#[divan::bench]
fn state_3d(b: Bencher) {
    let traj = trajectory();
    let mut t = 3.0;
    b.bench_local(|| {
        t += 0.137;
        if t > 23.0 {
            t = 3.0;
        }
        black_box(traj.state(black_box(t)))
    });
}

#[divan::bench]
fn build_trajectory(b: Bencher) {
    let params = *trajectory().params();
    b.bench_local(|| Trajectory::new(black_box(params)));
}

#[divan::bench]
fn speed_bound_closed_form(b: Bencher) {
    let traj = trajectory();
    b.bench_local(|| black_box(&traj).speed_bound());
}

#[divan::bench]
fn max_speed(b: Bencher) {
    let traj = trajectory();
    b.bench_local(|| black_box(&traj).max_speed());
}

#[divan::bench]
fn jet_3d(b: Bencher) {
    let traj = trajectory();
    let t = traj.t_start() + 0.4 * traj.duration();
    b.bench_local(|| traj.jet(black_box(t)));
}
