//! Missions that need routes, nobody tuned on: generated cities and mazes at a few sizes and
//! seeds, flown in process with both solvers: no collision, the PAZ and the buildings' clearance
//! kept, every arrival exact.

use brain::NoClock;
use planner::{PlannerKind, SolverKind};
use scenario::generate::{Kind, generate};
use scenario::{Mission, Task};
use world::{RunOptions, run};

fn fly(kind: Kind, n: usize, seed: u64, solver: SolverKind) {
    let text = generate(kind, n, seed).unwrap();
    let m = Mission::from_toml("generated.toml", &text).unwrap();
    let opts = RunOptions { solver: Some(solver), ..RunOptions::new(PlannerKind::TauG, n) };
    let x = run(m.clone(), opts, &NoClock, &mut |_| {}).unwrap().metrics;
    let at = format!("{kind:?}, {n} UAVs, seed {seed}, {solver:?}");
    println!("{at}: separation {:?}, buildings {:?}", x.min_separation_m, x.min_obstacle_distance_m);
    assert_eq!(x.collisions.total(), 0, "{at}: {:?}", x.collisions);
    let r_safe = m.config.params.r_safe;
    assert!(x.min_separation_m.is_none_or(|d| d >= r_safe), "{at}: {:?}", x.min_separation_at);
    assert!(x.min_obstacle_distance_m.is_none_or(|d| d >= r_safe), "{at}: {:?}", x.min_obstacle_at);
    assert!(x.missed_arrivals.is_empty(), "{at}: {:?}", x.missed_arrivals);
    assert_eq!(x.arrivals.iter().map(|a| a.uavs.len()).sum::<usize>(), n, "{at}: every UAV arrives");
    assert!(x.arrivals.iter().all(|a| a.max_position_error_m < 0.01 && a.max_velocity_error_mps < 0.01), "{at}");
}

#[test]
fn generated_cities_are_flown_round_their_blocks_exactly() {
    for (n, seed, solver) in [(12, 41, SolverKind::Sqp), (16, 42, SolverKind::Pso), (16, 43, SolverKind::Sqp)] {
        fly(Kind::City, n, seed, solver);
    }
}

#[test]
fn generated_mazes_are_flown_through_their_gaps_exactly() {
    // 32 UAVs at seed 5: one whose route was too long for its time stood still, replanned late
    // from its own slow start at every instant, until the late plan was kept to its first node.
    for (n, seed, solver) in
        [(10, 44, SolverKind::Pso), (16, 45, SolverKind::Sqp), (16, 46, SolverKind::Pso), (32, 5, SolverKind::Pso)]
    {
        fly(Kind::Maze, n, seed, solver);
    }
}

#[test]
fn a_route_with_more_corners_than_a_plan_carries_is_flown_exactly() {
    // UAV 23 of a generated 24-UAV maze (seed 11), alone: its route to a goal 257 s away has more
    // corners than one plan's 64 segments hold. The plan carries the first part and the rest is
    // planned on as it runs out; before, no plan could carry it and the UAV never left its start.
    let text = generate(Kind::Maze, 24, 11).unwrap();
    let mut parts = text.split("\n[[uav]]\n");
    let head = parts.next().unwrap();
    let uav = parts.find(|p| p.starts_with("id = 23\n")).unwrap().replacen("id = 23\n", "id = 1\n", 1);
    let m = Mission::from_toml("maze24-uav23.toml", &format!("{head}\n[[uav]]\n{uav}")).unwrap();
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let opts = RunOptions { solver: Some(solver), ..RunOptions::new(PlannerKind::TauG, 1) };
        let x = run(m.clone(), opts, &NoClock, &mut |_| {}).unwrap().metrics;
        assert_eq!(x.collisions.total(), 0, "{solver:?}: {:?}", x.collisions);
        assert!(x.missed_arrivals.is_empty(), "{solver:?}: {:?}", x.missed_arrivals);
        assert!(x.arrivals.iter().all(|a| a.max_position_error_m < 0.01 && a.max_velocity_error_mps < 0.01));
        assert!(x.min_obstacle_distance_m.is_none_or(|d| d >= m.config.params.r_safe), "{solver:?}");
    }
}

/// UAVs 3, 4 and 22 of a generated 24-UAV maze (seed 23), as 1, 2 and 3. UAV 2 gives way to
/// UAV 1 (a smaller id) down the corridor to its goal and is late; the late plan to its goal
/// crosses UAV 3's route after the arrival. Without the right of way to park it found no plan
/// clear of UAV 3's (a larger id's, whose plan no flown plan of UAV 2 crossed) and hovered 4 m
/// short of its goal to the mission's end; now it parks there, late, and UAV 3 flies round it.
#[test]
fn a_late_uav_parks_at_its_last_goal_and_a_larger_id_flies_round_it() {
    let text = generate(Kind::Maze, 24, 23).unwrap();
    let mut parts = text.split("\n[[uav]]\n");
    let head = parts.next().unwrap().to_string();
    let uavs: Vec<String> = parts.map(str::to_string).collect();
    let mut mission = head;
    for (new, old) in [(1, 3), (2, 4), (3, 22)] {
        let uav = uavs.iter().find(|p| p.starts_with(&format!("id = {old}\n"))).unwrap();
        mission += &format!("\n[[uav]]\n{}", uav.replacen(&format!("id = {old}\n"), &format!("id = {new}\n"), 1));
    }
    let m = Mission::from_toml("maze24-parks.toml", &mission).unwrap();
    let goal = match m.config.uavs[1].tasks[0] {
        scenario::config::TaskSpec::Waypoint { position, .. } => position,
        ref other => panic!("{other:?}"),
    };
    for solver in [SolverKind::Sqp, SolverKind::Pso] {
        let opts = RunOptions { solver: Some(solver), ..RunOptions::new(PlannerKind::TauG, 3) };
        let r = run(m.clone(), opts, &NoClock, &mut |_| {}).unwrap();
        let x = &r.metrics;
        let end = r.recorder.samples.last().unwrap().uavs[1].p;
        println!("{solver:?}: {:?} {:?} end {end:?} goal {goal:?}", x.missed_arrivals, x.min_separation_m);
        assert_eq!(x.collisions.total(), 0, "{solver:?}: {:?}", x.collisions);
        assert!(x.min_separation_m >= Some(m.config.params.r_safe), "{solver:?}: {:?}", x.min_separation_m);
        // Late, as it gave way, but at its goal in the end (it was 6 m short).
        let off = glam::DVec3::from_array(end).distance(glam::DVec3::from_array(goal));
        assert!(off < 0.01, "{solver:?}: UAV 2 ends {off} m from its goal");
        assert!(x.missed_arrivals.iter().all(|a| a.uav == 2), "{solver:?}: {:?}", x.missed_arrivals);
    }
}

#[test]
fn a_uav_past_its_last_task_holds_short_of_the_wall_ahead() {
    // Its last waypoint is flown through at 3 m/s with a wall 40 m further on and the mission
    // going on 20 s: it brakes to a hold and keeps checking instead of flying on into the wall.
    let text = r#"[mission]
name = "past"
end_time = 40.0

[[building]]
id = "W"
shape = "cuboid"
center = [105.0, 0.0]
size = [10.0, 80.0]
height = 60.0

[[uav]]
id = 1
start = [0.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [60.0, 0.0, -20.0]
velocity = [3.0, 0.0, 0.0]
time = 20.0

[[uav]]
id = 2
start = [0.0, 10.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [60.0, 10.0, -20.0]
velocity = [3.0, 0.0, 0.0]
time = 20.0
"#;
    let m = Mission::from_toml("past.toml", text).unwrap();
    let x = run(m.clone(), RunOptions::new(PlannerKind::TauG, 2), &NoClock, &mut |_| {}).unwrap().metrics;
    assert_eq!(x.collisions.total(), 0, "{:?}", x.collisions);
    assert!(x.missed_arrivals.is_empty(), "{:?}", x.missed_arrivals);
    assert!(x.min_obstacle_distance_m.is_some_and(|d| d > 20.0), "{:?}", x.min_obstacle_distance_m);
}

#[test]
fn cities_on_sensing_alone_are_flown_round_the_walls_seen_without_a_collision() {
    // No map: routes and checks only against the walls the sensor found. Deadlines made for a
    // UAV that knows the map may be missed (each for a stated reason); nothing may be hit. Seed 8
    // with SQP: a late UAV's plan, checked only to its missed deadline's time, flew into a block.
    for (n, seed, solver) in [(16, 47, SolverKind::Sqp), (16, 48, SolverKind::Pso), (16, 8, SolverKind::Sqp)] {
        let text = generate(Kind::City, n, seed).unwrap();
        let mut m = Mission::from_toml("generated.toml", &text).unwrap();
        m.config.planner.use_map = false;
        let opts = RunOptions { solver: Some(solver), ..RunOptions::new(PlannerKind::TauG, n) };
        let x = run(m.clone(), opts, &NoClock, &mut |_| {}).unwrap().metrics;
        let at = format!("sensing only, {n} UAVs, seed {seed}, {solver:?}");
        println!(
            "{at}: separation {:?}, buildings {:?}, {} late",
            x.min_separation_m,
            x.min_obstacle_distance_m,
            x.missed_arrivals.len()
        );
        assert_eq!(x.collisions.total(), 0, "{at}: {:?}", x.collisions);
        let r_safe = m.config.params.r_safe;
        assert!(x.min_separation_m.is_none_or(|d| d >= r_safe), "{at}: {:?}", x.min_separation_at);
        assert!(x.min_obstacle_distance_m.is_none_or(|d| d >= r_safe), "{at}: {:?}", x.min_obstacle_at);
        // Late, but not lost: no UAV strays over the city (a wall whose top was not seen was
        // once climbed over at 10 km, and its UAV flew 790 m past its goal at 90 m).
        let top = m.buildings.iter().map(|b| b.spec().height()).fold(0.0, f64::max);
        for u in &x.per_uav {
            let uav = m.uavs.iter().find(|v| v.id == u.uav).unwrap();
            let Some(Task::Waypoint { position, .. }) = uav.tasks.last() else { unreachable!() };
            let straight = uav.start.distance(*position);
            assert!(
                u.flown_length_m < 3.0 * straight + 100.0,
                "{at}: U{} flew {} m for {straight} m",
                u.uav,
                u.flown_length_m
            );
        }
        for miss in &x.missed_arrivals {
            assert!(
                miss.said_at.is_none_or(|p| -p[2] < top),
                "{at}: U{} was over the roofs: {:?}",
                miss.uav,
                miss.said_at
            );
        }
    }
}
