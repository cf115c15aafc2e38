//! The reference missions load and say what SCENARIO.md says; leader paths, slots and buildings behave.

use glam::DVec3;
use scenario::{Mission, Task};

fn load(name: &str) -> Mission {
    let path = format!("{}/../../configs/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    Mission::from_toml(&path, &text).unwrap_or_else(|e| panic!("{e}"))
}

fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).length() <= tol
}

#[test]
fn both_configs_load() {
    let urban = load("urban.toml");
    assert_eq!(urban.uavs.len(), 5);
    assert_eq!(urban.buildings.len(), 6);
    let middle = load("middle10.toml");
    assert_eq!(middle.uavs.len(), 10);
    assert!(middle.buildings.is_empty());
    for (n, u) in middle.uavs.iter().enumerate() {
        let n = n as f64 + 1.0;
        assert_eq!(u.tasks[0].arrival_time(), 28.0 + 2.0 * n);
        assert!((u.start - DVec3::new(100.0, 100.0, -20.0)).length() - 60.0 < 1e-9);
        match u.tasks[1] {
            Task::Waypoint { position, velocity, time } => {
                assert_eq!(time, 80.0);
                assert_eq!(position, DVec3::new(180.0, 100.0 + 5.0 * (n - 5.5), -20.0));
                assert_eq!(velocity, DVec3::ZERO);
            }
            ref other => panic!("{other:?}"),
        }
    }
}

#[test]
fn the_urban_leader_flies_the_scenario() {
    let m = load("urban.toml");
    let l = m.leader.as_ref().unwrap();
    let at = |t: f64| l.state(t);
    assert!(close(at(91.0).p, DVec3::new(150.0, 100.0, -20.0), 1e-12));
    assert!(close(at(91.0).v, DVec3::new(1.0, 0.0, 0.0), 1e-12));
    assert!(close(at(121.0).v, DVec3::new(3.0, 0.0, 0.0), 1e-12));
    assert!(close(at(141.0).p, DVec3::new(270.0, 100.0, -20.0), 1e-9), "west point of the circle");
    let arcs = l.arcs();
    assert_eq!(arcs.len(), 1);
    assert!(close(arcs[0].center, DVec3::new(270.0, 130.0, -20.0), 1e-9) && arcs[0].radius == 30.0);
    let circle_end = 141.0 + 2.0 * std::f64::consts::PI * 30.0 / 3.0;
    // A quarter of the way round, clockwise from the west point heading north: the north point.
    let quarter = at(141.0 + (circle_end - 141.0) / 4.0);
    assert!(close(quarter.p, DVec3::new(300.0, 130.0, -20.0), 1e-9), "{:?}", quarter.p);
    assert!(close(quarter.v, DVec3::new(0.0, 3.0, 0.0), 1e-9), "moving east at the north point");
    assert!(close(at(circle_end).p, DVec3::new(270.0, 100.0, -20.0), 1e-9));
    assert!((l.end_time() - (circle_end + 30.0)).abs() < 1e-9);
    assert!(close(l.end_state().p, DVec3::new(315.0, 100.0, -20.0), 1e-9));
    assert_eq!(l.end_state().v.length(), 0.0);
}

#[test]
fn the_leader_is_continuous_in_position_and_velocity() {
    let m = load("urban.toml");
    let l = m.leader.as_ref().unwrap();
    let h = 1e-3;
    let mut t = 80.0;
    while t < 240.0 {
        let (a, b) = (l.state(t), l.state(t + h));
        assert!((b.p - a.p).length() <= 3.0 * h + 1e-9, "position jumps at {t}");
        assert!((b.v - a.v).length() <= 0.31 * h + 1e-9, "velocity jumps at {t}: {:?} -> {:?}", a.v, b.v);
        // Velocity is the derivative of position (to O(h) where the acceleration jumps between pieces).
        let fd = (b.p - a.p) / h;
        assert!((fd - (a.v + b.v) / 2.0).length() < 1e-3 * h.sqrt(), "at {t}");
        t += h;
    }
}

#[test]
fn formation_slots_are_at_least_4_m_apart() {
    let m = load("urban.toml");
    let f = m.formations.as_ref().unwrap();
    assert_eq!(f.formations.len(), 2);
    for formation in &f.formations {
        let slots: Vec<DVec3> = formation.slots.values().copied().collect();
        assert_eq!(slots.len(), 5, "{}", formation.name);
        for (i, a) in slots.iter().enumerate() {
            for b in &slots[i + 1..] {
                assert!(a.distance(*b) >= 4.0, "{}: {a:?} {b:?}", formation.name);
            }
        }
    }
    assert_eq!(f.name_at(100.0), "triangle");
    assert_eq!(f.name_at(150.0), "linear");
}

#[test]
fn slot_targets_are_smooth_and_their_velocity_is_their_derivative() {
    let m = load("urban.toml");
    let h = 1e-4;
    // Entering and leaving the circle the heading rate jumps, and so does the velocity of an
    // off-centre slot (the formation turns rigidly with the leader): the planner's replans absorb it.
    let circle = (141.0, 141.0 + 2.0 * std::f64::consts::PI * 30.0 / 3.0);
    for uav in 0..m.uavs.len() {
        let mut t = 60.0;
        while t < 236.0 {
            if [circle.0, circle.1].iter().any(|&c| (t - c).abs() < 2.0 * h) {
                t += 0.05;
                continue;
            }
            let a = m.target_state(uav, 1, t).unwrap();
            let b = m.target_state(uav, 1, t + h).unwrap();
            let fd = (b.p - a.p) / h;
            assert!((fd - a.v).length() < 1e-3, "U{} at {t}: {fd:?} vs {:?}", uav + 1, a.v);
            assert!(a.v.length() <= 6.0, "slot faster than v_max at {t}");
            t += 0.05;
        }
    }
    // At T = 91 the triangle: U1 on the leader, U5 8 m behind and 8 m right (east).
    let u5 = m.target_state(4, 1, 91.0).unwrap();
    assert!(close(u5.p, DVec3::new(142.0, 108.0, -20.0), 1e-12));
    assert!(close(u5.v, DVec3::new(1.0, 0.0, 0.0), 1e-12));
    // After the change the line abreast: U5 10 m right of the leader.
    let l = m.leader_state(150.0).unwrap();
    let u5 = m.target_state(4, 1, 150.0).unwrap();
    assert!((u5.p.distance(l.p) - 10.0).abs() < 1e-9);
}

#[test]
fn straight_lines_from_u1_u3_u4_to_the_middle_point_cross_buildings() {
    let m = load("urban.toml");
    let mid = DVec3::new(100.0, 100.0, -20.0);
    for (uav, building) in [(1, "B1"), (3, "B2"), (4, "B3")] {
        let start = m.uav(uav).unwrap().start;
        let hits: Vec<&str> = m.buildings.iter().filter(|b| b.segment_hits(start, mid)).map(|b| b.id()).collect();
        assert_eq!(hits, vec![building], "U{uav}");
    }
    for uav in [2, 5] {
        let start = m.uav(uav).unwrap().start;
        assert!(m.buildings.iter().all(|b| !b.segment_hits(start, mid)), "U{uav}");
    }
}

#[test]
fn building_queries() {
    let m = load("urban.toml");
    let b1 = &m.buildings[0];
    assert!((b1.distance(DVec3::new(50.0, 50.0, -50.0)) - 10.0).abs() < 1e-9, "above the 40 m roof");
    assert!((b1.distance(DVec3::new(50.0, 30.0, -20.0)) - 10.0).abs() < 1e-9, "beside the wall");
    assert!(b1.contains(DVec3::new(45.0, 55.0, -20.0)));
    let n = b1.nearest(DVec3::new(30.0, 50.0, -20.0));
    assert!(close(n.point, DVec3::new(40.0, 50.0, -20.0), 1e-9) && !n.inside);
    // The cone B2: radius 12 at the ground, apex 35 m up; at 20 m its radius is 12 (15/35).
    let b2 = &m.buildings[1];
    let r20 = 12.0 * 15.0 / 35.0;
    let slant = (35.0f64).atan2(12.0).sin(); // cos of the half-angle
    let d = b2.distance(DVec3::new(55.0, 120.0, -20.0));
    assert!((d - (10.0 - r20) * slant).abs() < 1e-6, "{d}");
    assert!(b2.contains(DVec3::new(55.0, 110.0 + r20 - 0.1, -20.0)));
    assert!(!b2.contains(DVec3::new(55.0, 110.0, -36.0)), "above the apex");
    let hit = b1.ray_distance(DVec3::new(30.0, 50.0, -20.0), DVec3::X, 100.0).unwrap();
    assert!((hit - 10.0).abs() < 1e-9);
    assert_eq!(b1.footprint().len(), 4);
}
