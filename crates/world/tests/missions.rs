//! The reference missions flown in process: safe, exact arrivals, deterministic.

use brain::NoClock;
use planner::{PlannerKind, SolverKind};
use results::Metrics;
use scenario::{Mission, TaskKind};
use world::{RunOptions, run};

fn mission(name: &str) -> Mission {
    let path = format!("{}/../../configs/{name}", env!("CARGO_MANIFEST_DIR"));
    Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn fly(m: Mission, solver: Option<SolverKind>) -> Metrics {
    let n = m.uavs.len();
    run(m, RunOptions { solver, ..RunOptions::new(PlannerKind::TauG, n) }, &NoClock, &mut |_| {}).unwrap().metrics
}

/// What the README claims of the reference missions: no collision, nobody inside another's PAZ
/// (R_safe = 1.5 m) or a building's, v_max = 6 m/s kept, no conflict left unresolved.
fn assert_safe(m: &Metrics) {
    assert_eq!(m.collisions.total(), 0, "{m:#?}");
    assert!(m.min_separation_m >= Some(1.5), "{:?} at {:?}", m.min_separation_m, m.min_separation_at);
    assert!(m.min_obstacle_distance_m.is_none_or(|d| d >= 1.5), "{:?}", m.min_obstacle_distance_m);
    for u in &m.per_uav {
        assert!(u.max_speed_mps <= 6.0 * 1.01, "UAV {} flew at {:.3} m/s", u.uav, u.max_speed_mps);
    }
    assert_eq!(m.unresolved_conflicts, 0, "{:?}", m.unresolved);
    assert!(m.missed_arrivals.is_empty(), "{:?}", m.missed_arrivals);
}

/// Every arrival within 5 mm and 5 mm/s of its goal.
fn assert_exact(m: &Metrics) {
    for a in &m.arrivals {
        assert!(a.max_position_error_m < 0.005 && a.max_velocity_error_mps < 0.005, "{a:?}");
    }
}

#[test]
fn the_example_for_your_own_mission_flies_round_its_block_on_time_with_each_solver() {
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let m = fly(mission("example.toml"), Some(solver));
        assert_safe(&m);
        assert_eq!(m.arrivals.len(), 3, "{:?}", m.arrivals);
    }
}

#[test]
fn middle10_with_each_solver_is_safe_and_exact() {
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let m = fly(mission("middle10.toml"), Some(solver));
        println!("{solver:?}: min separation {:?} m, solves {}", m.min_separation_m, m.local_solve_ms.count);
        assert_safe(&m);
        assert_eq!(m.arrivals.len(), 11, "ten middle-point crossings and the common arrival");
        assert_exact(&m);
        let last = m.arrivals.last().unwrap();
        assert_eq!((last.time_s, last.uavs.len()), (80.0, 10));
    }
}

#[test]
fn urban_is_safe_aggregates_at_91_s_and_keeps_the_formation() {
    let r = run(mission("urban.toml"), RunOptions::new(PlannerKind::TauG, 5), &NoClock, &mut |_| {}).unwrap();
    // Formation error per phase: velocity regulation, formation change, circle, arrival.
    let ms = mission("urban.toml");
    let circle_end = 141.0 + 2.0 * std::f64::consts::PI * 30.0 / 3.0;
    for (name, from, to) in [
        ("speed-up", 91.0, 121.0),
        ("change", 121.0, 141.0),
        ("circle", 141.0, circle_end),
        ("arrival", circle_end, circle_end + 30.0),
    ] {
        let (mut sum, mut k) = (0.0, 0);
        for s in r.recorder.samples.iter().filter(|s| s.t >= from && s.t <= to) {
            for (i, u) in s.uavs.iter().enumerate() {
                let target = ms.target_state(i, 1, s.t).unwrap();
                sum += (glam::DVec3::from_array(u.p) - target.p).length();
                k += 1;
            }
        }
        let mean = sum / k as f64;
        println!("formation error during the {name}: {mean:.3} m");
        assert!(mean < 0.5, "{name}: {mean}");
    }
    let m = r.metrics;
    println!(
        "urban: min separation {:?} m, min obstacle distance {:?} m",
        m.min_separation_m, m.min_obstacle_distance_m
    );
    assert_safe(&m);
    let agg = m.arrivals.iter().find(|a| a.time_s == 91.0).expect("aggregation at 91 s");
    assert_eq!(agg.uavs.len(), 5);
    assert_eq!(m.arrivals.iter().filter(|a| a.kind == TaskKind::Waypoint).count(), 5, "the middle point, one by one");
    assert_exact(&m);
    // Formation kept from 91 s through the speed-up, the change and the circle, to the stop.
    assert!(m.formation.samples > 5 * 1400, "{:?}", m.formation);
    assert!(m.formation.mean_position_error_m < 0.5, "{:?}", m.formation);
}

#[test]
fn two_runs_of_the_same_config_and_seed_are_identical() {
    let a = fly(mission("middle10.toml"), Some(SolverKind::Pso));
    let b = fly(mission("middle10.toml"), Some(SolverKind::Pso));
    assert_eq!(a, b);
    let urban = || {
        let opts = RunOptions { seed: Some(3), until: Some(60.0), ..RunOptions::new(PlannerKind::TauG, 5) };
        run(mission("urban.toml"), opts, &NoClock, &mut |_| {}).unwrap()
    };
    let (a, b) = (urban(), urban());
    assert_eq!(a.metrics, b.metrics);
    assert_eq!(a.recorder.samples, b.recorder.samples);
}

#[test]
fn asking_for_more_uavs_than_defined_is_an_error() {
    let e = run(
        mission("urban.toml"),
        RunOptions {
            planner: PlannerKind::TauG,
            uavs: 6,
            solver: None,
            seed: None,
            until: None,
            fail: None,
            record_problems: false,
        },
        &NoClock,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("only 5"), "{e}");
}

/// Prints the urban run's headline numbers (for BENCHMARKS.md): `cargo test --release -p world --test missions urban_report -- --ignored --nocapture`.
#[test]
#[ignore]
fn urban_report() {
    struct Wall(std::time::Instant);
    impl brain::Clock for Wall {
        fn now(&self) -> f64 {
            self.0.elapsed().as_secs_f64()
        }
    }
    for name in ["urban.toml", "middle10.toml"] {
        let m = mission(name);
        let n = m.uavs.len();
        let clock = Wall(std::time::Instant::now());
        let r = run(
            m,
            RunOptions {
                planner: PlannerKind::TauG,
                uavs: n,
                solver: None,
                seed: None,
                until: None,
                fail: None,
                record_problems: false,
            },
            &clock,
            &mut |_| {},
        )
        .unwrap()
        .metrics;
        println!(
            "{name}: sim {:.1} s wall {:.3} s ({:.0}x real time), min sep {:?} m, min obstacle {:?} m, collisions {:?}, unresolved {}, replans/uav {:.1}, formation {:?}, solve ms {:?}",
            r.sim_time_s,
            r.wall_time_s,
            r.sim_time_s / r.wall_time_s,
            r.min_separation_m,
            r.min_obstacle_distance_m,
            r.collisions,
            r.unresolved_conflicts,
            r.replans_per_uav_mean,
            r.formation,
            r.local_solve_ms
        );
        for a in &r.arrivals {
            println!(
                "  arrival t={} task {} uavs {:?}: pos mean {:.5} max {:.5} m, vel mean {:.5} max {:.5} m/s",
                a.time_s,
                a.task,
                a.uavs,
                a.mean_position_error_m,
                a.max_position_error_m,
                a.mean_velocity_error_mps,
                a.max_velocity_error_mps
            );
        }
    }
}

#[test]
fn urban_on_sensing_alone_is_flown_without_a_collision() {
    // The paper's setting: no map, only the distance sensor (R_view = 15 m, 36 rays) and what the
    // UAV remembers of it. The walls are found late, so a UAV may pass inside R_safe of one (the
    // README says how close); it must not hit any, and the arrivals stay exact.
    let mut m = mission("urban.toml");
    m.config.planner.use_map = false;
    let x = fly(m, None);
    assert_eq!(x.collisions.total(), 0, "{:?}", x.collisions);
    assert!(x.min_obstacle_distance_m.is_some_and(|d| d > 1.0), "{:?}", x.min_obstacle_at);
    assert!(x.missed_arrivals.is_empty(), "{:?}", x.missed_arrivals);
    assert_exact(&x);
}

#[test]
fn urban_with_pso_seed_2_keeps_its_formation_in_the_air() {
    // Before the ground was an obstacle to the planner (and plans beyond v_max were refused), a
    // particle of this seed found UAV 3 a conflict-free escape down to the ground at 204 s: it
    // flew the last 30 s at ground level, and the formation error averaged 1.0 m.
    let m = mission("urban.toml");
    let n = m.uavs.len();
    let opts = RunOptions { solver: Some(SolverKind::Pso), seed: Some(2), ..RunOptions::new(PlannerKind::TauG, n) };
    let x = run(m, opts, &NoClock, &mut |_| {}).unwrap().metrics;
    assert_safe(&x);
    assert!(x.formation.mean_position_error_m < 0.3, "{:?}", x.formation);
    assert!(x.min_altitude_m > 10.0, "{} at {:?}", x.min_altitude_m, x.min_altitude_at);
}
