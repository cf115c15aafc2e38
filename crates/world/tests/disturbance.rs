//! Wind, sensor noise and model error: seeded and repeatable, felt, and flown by tau-G without a
//! collision.

use brain::NoClock;
use planner::PlannerKind;
use results::Metrics;
use scenario::Mission;
use world::{RunOptions, World, run};

const STRONG: &str = "\n[disturbance]\nwind_mean = [5.0, 0.0, 0.0]\ngust_std = 3.0\nposition_noise_std = 0.2\n\
                      velocity_noise_std = 0.2\nobstacle_noise_std = 0.2\nmass_error = 0.1\ninertia_error = -0.1\n";

fn crossing(extra: &str) -> Mission {
    let path = format!("{}/../../configs/crossing.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap() + extra;
    Mission::from_toml(&path, &text).unwrap()
}

fn fly(m: Mission, planner: PlannerKind, seed: Option<u64>) -> Metrics {
    let n = m.uavs.len();
    let opts = RunOptions { seed, ..RunOptions::new(planner, n) };
    let mut x = run(m, opts, &NoClock, &mut |_| {}).unwrap().metrics;
    x.wall_time_s = 0.0;
    x
}

#[test]
fn a_calm_section_is_the_ideal_world_and_a_seed_repeats_its_weather() {
    let ideal = fly(crossing(""), PlannerKind::TauG, None);
    let calm = fly(crossing("\n[disturbance]\nwind_mean = [0.0, 0.0, 0.0]\n"), PlannerKind::TauG, None);
    assert!(ideal == calm, "a calm [disturbance] changes nothing");
    let a = fly(crossing(STRONG), PlannerKind::TauG, Some(4));
    let b = fly(crossing(STRONG), PlannerKind::TauG, Some(4));
    let c = fly(crossing(STRONG), PlannerKind::TauG, Some(5));
    assert!(a == b, "same seed, same run");
    assert_ne!(a.arrivals, c.arrivals, "another seed, other gusts and noise");
    let worst = |m: &Metrics| m.arrivals.iter().map(|a| a.max_position_error_m).fold(0.0, f64::max);
    assert!(worst(&a) > 10.0 * worst(&ideal), "the wind is felt: {} vs {}", worst(&a), worst(&ideal));
}

#[test]
fn both_planners_fly_through_strong_wind_and_noise_and_tau_g_hits_nothing() {
    for planner in [PlannerKind::TauG, PlannerKind::Dmpc] {
        for seed in [1, 2, 3] {
            let x = fly(crossing(STRONG), planner, Some(seed));
            assert_eq!(x.sim_time_s, 22.0, "{planner:?} seed {seed}: flown to the end");
            // DMPC's QP has no floor: noisy neighbours' normals can push it down to the ground
            // (seed 2). That is its result, reported; tau-G is the one held to zero collisions.
            if planner == PlannerKind::TauG {
                assert_eq!(x.collisions.total(), 0, "seed {seed}: {:?}", x.collisions);
                assert!(x.min_separation_m.is_some_and(|d| d > 1.0), "{seed}: {:?}", x.min_separation_at);
                for a in &x.arrivals {
                    assert!(a.max_position_error_m < 0.5, "seed {seed}: {a:?}");
                }
                // A miss is a tracking error (the plan met the goal), said as such.
                for m in &x.missed_arrivals {
                    assert_eq!(m.reason, results::MissReason::Tracking, "{m:?}");
                }
            }
        }
    }
}

#[test]
fn a_sensing_period_flown_at_once_is_its_steps_one_by_one_on_any_thread_count() {
    // Hovering through strong gusts: every vehicle moves, each its own way.
    let m = crossing(STRONG);
    let n = m.uavs.len();
    assert!(n >= 2, "enough vehicles to go parallel");
    let mut w = World::new(m.clone(), n, 7).unwrap();
    let mut kin = Vec::new();
    for step in 1..=300 {
        let flown = w.fly(1);
        assert_eq!(flown.first, step);
        kin.extend(flown.kin);
    }
    let states: Vec<_> = (0..n).map(|i| *w.vehicle(i).state()).collect();
    assert_ne!(kin[0].p, kin[kin.len() - n].p, "the gusts moved the first vehicle");
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let (flown, at_end) = pool.install(|| {
            let mut w = World::new(m.clone(), n, 7).unwrap();
            let flown = w.fly(300);
            (flown, (0..n).map(|i| *w.vehicle(i).state()).collect::<Vec<_>>())
        });
        assert_eq!(flown.first, 1);
        assert_eq!(flown.kin, kin, "{threads} threads: the same steps");
        assert_eq!(flown.steps().count(), 300);
        assert_eq!(at_end, states, "{threads} threads: the same end");
    }
}

/// Plans of the kind the planner flies, within urban's limits (|v| <= 6 m/s, |a| <= 3 m/s^2):
/// two tau-G segments joined in position and velocity (the acceleration may jump at the join,
/// as it does where a replan takes over), from rest or moving, of 3 to 15 s each. A fixed draw.
fn plans(n: usize) -> Vec<[taug::Trajectory; 2]> {
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    let mut draw = |lo: f64, hi: f64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut out = Vec::new();
    while out.len() < n {
        let mut vec3 = |r: f64| glam::DVec3::new(draw(-r, r), draw(-r, r), draw(-0.3 * r, 0.3 * r));
        let (p0, v0, p1, v1, p2, v2) =
            (glam::DVec3::new(0.0, 0.0, -20.0), vec3(4.0), vec3(40.0), vec3(4.0), vec3(40.0), vec3(4.0));
        let (t1, t2, k1, k2) = (draw(3.0, 15.0), draw(3.0, 15.0), draw(0.05, 0.4), draw(0.05, 0.4));
        let segment = |t0: f64, d: f64, a: glam::DVec3, va: glam::DVec3, b: glam::DVec3, vb: glam::DVec3, k: f64| {
            taug::Trajectory::new(taug::TrajectoryParams {
                t_start: t0,
                duration: d,
                p0: a.to_array(),
                v0: va.to_array(),
                p_goal: b.to_array(),
                v_goal: vb.to_array(),
                k: [k; 3],
            })
            .ok()
        };
        let (Some(a), Some(b)) =
            (segment(0.0, t1, p0, v0, p0 + p1, v1, k1), segment(t1, t2, p0 + p1, v1, p0 + p1 + p2, v2, k2))
        else {
            continue;
        };
        if [&a, &b].iter().all(|s| s.max_speed().speed <= 6.0 && s.max_acceleration().value <= 3.0) {
            out.push([a, b]);
        }
    }
    out
}

/// The worst distance between the vehicle and its plan, m, flown on Corke's quadrotor with the
/// default controller in `weather` (after 15 s at the plan's start velocity, so the integral
/// has taken up the steady wind as it has in a flight).
fn worst_tracking_error(plan: &[taug::Trajectory; 2], d: &scenario::Disturbance, seed: u64) -> (f64, f64) {
    use vehicle::{Gains, QuadParams, QuadState, Reference, Vehicle};
    let start = plan[0].state(0.0);
    let reference = |t: f64| {
        let s = if t < 0.0 {
            taug::State { p: start.p + start.v * t, v: start.v, a: glam::DVec3::ZERO }
        } else if t < plan[1].t_start() {
            plan[0].state(t)
        } else {
            plan[1].state(t.min(plan[1].t_end()))
        };
        Reference { p: s.p, v: s.v, a: s.a, yaw: 0.0 }
    };
    let params = QuadParams::corke();
    let initial = QuadState::trimmed(start.p - start.v * 15.0, start.v, glam::DVec3::ZERO, 0.0, 9.81);
    let mut vehicle = Vehicle::with_belief(params, world::believed(&params, d), Gains::default(), initial);
    let mut weather = world::Weather::new(d, seed, 1);
    let dt = 1e-3;
    let (from, to) = ((-15.0 / dt) as i64, (plan[1].t_end() / dt).round() as i64);
    let mut worst = (0.0f64, 0.0f64);
    for (step, i) in (from..to).enumerate() {
        let t = i as f64 * dt;
        vehicle.step_in_wind(&reference(t), dt, weather.wind(0));
        weather.advance(step as u64, dt);
        let e = (vehicle.state().p - reference(t + dt).p).length();
        if t >= plan[1].t_start() {
            worst.1 = worst.1.max(e);
        } else if t >= 0.0 {
            worst.0 = worst.0.max(e);
        }
    }
    worst
}

/// The tracking budget: how far the controller lets a vehicle stray from the plans the planner
/// makes. What it is not is the wind: the error follows the step in acceleration each segment
/// starts with (a plan's first, or where the next takes over) at 4 cm per m/s², and the wind and
/// model error the README measures add under 1 cm once the integral has taken them up.
#[test]
fn the_tracking_budget_follows_the_acceleration_steps_in_calm_air_and_in_wind() {
    let calm = scenario::Disturbance::default();
    let light = scenario::Disturbance {
        wind_mean: [2.0, 0.0, 0.0],
        gust_std: 1.0,
        mass_error: 0.1,
        inertia_error: -0.1,
        ..calm
    };
    let strong = scenario::Disturbance { wind_mean: [5.0, 0.0, 0.0], gust_std: 3.0, ..light };
    let plans = plans(24);
    for (name, d) in [("calm", &calm), ("light", &light), ("strong", &strong)] {
        let mut worst = (0.0f64, 0.0f64);
        for (i, p) in plans.iter().enumerate() {
            let (first, second) = worst_tracking_error(p, d, i as u64);
            let steps =
                [p[0].state(0.0).a.length(), (p[1].state(p[1].t_start()).a - p[0].state(p[0].t_end()).a).length()];
            for (e, step) in [first, second].into_iter().zip(steps) {
                // The planner's own budget (it trusts a neighbour's sighting to its plan within it).
                assert!(
                    e <= planner::tracking_budget(step),
                    "{name}, plan {i}: {e:.3} m after a step of {step:.2} m/s²"
                );
                worst = if e > worst.0 { (e, step) } else { worst };
            }
        }
        println!("{name}: worst {:.3} m, after an acceleration step of {:.2} m/s²", worst.0, worst.1);
    }
}

/// `[planner.weights] steps`: a generated swap's first plans from rest, and its replans in the
/// first second, ask acceleration steps of 2 to 3.7 m/s², and its vehicles stray up to 0.385 m
/// from them (rotors clipped, README "Safety"); weighing the steps (10), every vehicle keeps
/// within 0.15 m of its plan, and every arrival is as exact.
#[test]
fn plans_that_start_near_the_acceleration_flown_are_followed_closely() {
    let text = scenario::generate::generate(scenario::generate::Kind::Swap { shell: false }, 20, 1).unwrap();
    let without = Mission::from_toml("swap20.toml", &text).unwrap();
    assert_eq!(without.config.planner.weights.steps, 0.0, "off by default");
    let mut with = without.clone();
    with.config.planner.weights.steps = 10.0;
    let worst = |x: &Metrics| x.per_uav.iter().map(|u| u.max_plan_deviation_m).fold(0.0, f64::max);
    let (a, b) = (fly(with, PlannerKind::TauG, None), fly(without, PlannerKind::TauG, None));
    println!("worst distance from the plan flown: {:.3} m weighing the steps, {:.3} m not", worst(&a), worst(&b));
    for x in [&a, &b] {
        assert_eq!(x.collisions.total(), 0, "{:?}", x.collisions);
        assert!(x.missed_arrivals.is_empty(), "{:?}", x.missed_arrivals);
        assert!(x.min_separation_m.is_some_and(|d| d >= 1.5), "{:?}", x.min_separation_at);
    }
    assert!(worst(&b) > 0.3 && worst(&a) < 0.15, "{} vs {}", worst(&a), worst(&b));
}
