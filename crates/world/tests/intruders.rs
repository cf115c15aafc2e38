//! Bodies that do not talk: the intruder missions flown in process by both tau-G solvers and by
//! DMPC, and a UAV whose agent dies, seen by the others only through its body.

use brain::NoClock;
use planner::{Party, PlannerKind, SolverKind};
use results::{FailedAgent, Metrics, MissReason};
use scenario::Mission;
use world::{AgentFailure, RunOptions, run};

fn load(rel: &str) -> Mission {
    let p = format!("{}/../../configs/{rel}", env!("CARGO_MANIFEST_DIR"));
    Mission::from_toml(&p, &std::fs::read_to_string(&p).unwrap()).unwrap_or_else(|e| panic!("{e}"))
}

fn fly(m: &Mission, opts: RunOptions) -> Metrics {
    run(m.clone(), opts, &NoClock, &mut |_| {}).unwrap().metrics
}

const MISSIONS: [&str; 4] =
    ["stress/intruder_corridor.toml", "stress/intruder_swap.toml", "stress/intruder_waypoint.toml", "intruders.toml"];

#[test]
fn every_intruder_mission_is_flown_safely_and_exactly_by_both_solvers() {
    for name in MISSIONS {
        let m = load(name);
        let p = &m.config.params;
        for solver in [SolverKind::Sqp, SolverKind::Pso] {
            let x = fly(&m, RunOptions { solver: Some(solver), ..RunOptions::new(PlannerKind::TauG, m.uavs.len()) });
            let at = format!("{name} with {solver:?}");
            println!(
                "{at}: intruder {:?} at {:?}, separation {:?}, body replans {}, unresolved {:?}",
                x.min_intruder_distance_m, x.min_intruder_at, x.min_separation_m, x.replans_for_bodies, x.unresolved
            );
            assert_eq!(x.collisions.total(), 0, "{at}: {:?}", x.collisions);
            assert!(x.min_intruder_distance_m.is_some_and(|d| d >= p.r_safe), "{at}: {:?}", x.min_intruder_at);
            assert!(x.min_separation_m.is_none_or(|d| d >= p.r_safe), "{at}: {:?}", x.min_separation_at);
            assert!(x.min_obstacle_distance_m.is_none_or(|d| d >= p.r_safe), "{at}: {:?}", x.min_obstacle_at);
            for u in &x.per_uav {
                assert!(u.max_speed_mps <= 1.01 * p.v_max, "{at}: UAV {} flew {:.3} m/s", u.uav, u.max_speed_mps);
            }
            assert!(x.replans_for_bodies > 0, "{at}: no intruder was ever in the way");
            // Within 0.01 m and 0.01 m/s: the missed list is exactly the arrivals beyond that.
            assert!(x.missed_arrivals.is_empty(), "{at}: {:?}", x.missed_arrivals);
            assert!(!x.arrivals.is_empty());
            // A fast intruder seen late can leave no plan clear of its grown margin; never a
            // neighbour or a building.
            assert!(x.unresolved.iter().all(|u| u.with == Party::Body), "{at}: {:?}", x.unresolved);
        }
    }
}

#[test]
fn dmpc_sees_the_same_bodies_and_hits_no_neighbour_or_building() {
    // Held to tau-G's limits (|v| ≤ v_max, |a| ≤ a_max), the baseline flies the canyon at 6 m/s
    // where its old per-axis box held it to 4.24, and the intruder closing at 11 m/s, seen 15 m
    // ahead, is then too fast for it: it touches it (BENCHMARKS.md). Elsewhere it hits nothing.
    for name in MISSIONS {
        let m = load(name);
        let x = fly(&m, RunOptions::new(PlannerKind::Dmpc, m.uavs.len()));
        let c = x.collisions;
        assert_eq!((c.uav_uav, c.uav_obstacle, c.uav_ground), (0, 0, 0), "{name}: {c:?}");
        if name != "stress/intruder_corridor.toml" {
            assert_eq!(c.total(), 0, "{name}: {c:?}");
            assert!(
                x.min_intruder_distance_m.is_some_and(|d| d >= m.config.params.r_safe),
                "{name}: {:?}",
                x.min_intruder_at
            );
        }
        assert!(x.per_uav.iter().all(|u| u.max_speed_mps <= 1.1 * m.config.params.v_max), "{name}: {:?}", x.per_uav);
    }
}

/// U2 crosses U1's line; its agent dies at 5 s, before it does, and its vehicle holds in U1's
/// way with its last plan, now wrong, still heard.
const SILENT: &str = r#"
[mission]
name = "silent"
end_time = 24.0

[[uav]]
id = 1
start = [0.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [60.0, 0.0, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 20.0

[[uav]]
id = 2
start = [30.0, -20.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [30.0, 20.0, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 20.0
"#;

#[test]
fn a_uav_whose_agent_died_is_avoided_by_its_body() {
    let m = Mission::from_toml("silent.toml", SILENT).unwrap();
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let opts = RunOptions {
            solver: Some(solver),
            fail: Some(AgentFailure { uav: 2, at: 5.0 }),
            ..RunOptions::new(PlannerKind::TauG, 2)
        };
        let x = fly(&m, opts);
        let at = format!("{solver:?}");
        assert_eq!(x.failed_agents, vec![FailedAgent { uav: 2, t_s: 5.0, rejoined_s: None }], "{at}");
        assert_eq!(x.collisions.total(), 0, "{at}: {:?}", x.collisions);
        assert!(x.min_separation_m.is_some_and(|d| d >= m.config.params.r_safe), "{at}: {:?}", x.min_separation_at);
        assert!(x.replans_for_bodies > 0, "{at}: U1 never saw U2's body in its way");
        assert_eq!(x.radio.gone_notices, 1, "{at}: U1 is told that U2's agent is gone");
        // U1 arrives exactly; U2's miss says its agent is gone.
        assert_eq!(x.missed_arrivals.len(), 1, "{at}: {:?}", x.missed_arrivals);
        assert_eq!((x.missed_arrivals[0].uav, x.missed_arrivals[0].reason), (2, MissReason::AgentFailed), "{at}");
    }
    let unknown = RunOptions { fail: Some(AgentFailure { uav: 7, at: 1.0 }), ..RunOptions::new(PlannerKind::TauG, 2) };
    let e = run(m, unknown, &NoClock, &mut |_| {}).unwrap_err();
    assert!(e.to_string().contains("UAV 7"), "{e}");
}
