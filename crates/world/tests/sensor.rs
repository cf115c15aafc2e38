//! The sensor: it cannot see through walls (a building or a body behind a nearer building is not
//! returned), sees only within its field of view, and misses returns at the rate it is given.

use glam::DVec3;
use scenario::Mission;
use world::{View, World};

/// UAV 1 at the origin; wall A 10 m north of it, wall B 20 m north (behind A); UAV 2 behind A,
/// UAV 3 in the open to the east.
const BEHIND: &str = r#"[mission]
name = "behind"
end_time = 10.0

[params]
r_view = 30.0

[[building]]
id = "A"
shape = "cuboid"
center = [12.0, 0.0]
size = [4.0, 40.0]
height = 50.0

[[building]]
id = "B"
shape = "cuboid"
center = [22.0, 0.0]
size = [4.0, 10.0]
height = 50.0

[[uav]]
id = 1
start = [0.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [0.0, -5.0, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 8.0

[[uav]]
id = 2
start = [17.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [17.0, 5.0, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 8.0

[[uav]]
id = 3
start = [0.0, 15.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [0.0, 20.0, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 8.0
"#;

#[test]
fn walls_hide_what_stands_behind_them() {
    let m = Mission::from_toml("behind.toml", BEHIND).unwrap();
    let w = World::new(m, 3, 1).unwrap();
    let p = DVec3::new(0.0, 0.0, -20.0);
    let all_round = |p| View { p, bearing: 0.0 };
    let points = w.scan(0, all_round(p));
    assert!(!points.is_empty());
    // Everything returned is on A's near face (x = 10), nothing of B (x >= 20).
    for q in &points {
        assert!((q.x - 10.0).abs() < 1e-6, "{q}: only A's near face is seen");
    }
    assert!(points.iter().any(|q| q.distance(DVec3::new(10.0, 0.0, -20.0)) < 1e-6), "A's nearest point");
    // From beside B, past A's end, B is seen.
    let beside = DVec3::new(22.0, 25.0, -20.0);
    assert!(w.scan(0, all_round(beside)).iter().any(|q| q.x > 19.9 && q.x < 24.1 && q.y <= 5.0 + 1e-6));
    let seen: Vec<DVec3> = w.bodies(0, all_round(p), 0.0).iter().map(|b| b.p).collect();
    assert!(seen.iter().any(|b| b.distance(DVec3::new(0.0, 15.0, -20.0)) < 1e-6), "UAV 3 in the open: {seen:?}");
    assert!(!seen.iter().any(|b| b.x > 10.0), "UAV 2 is behind A: {seen:?}");
}

fn with_sensor(section: &str) -> World {
    let m = Mission::from_toml("behind.toml", &format!("{BEHIND}\n[sensor]\n{section}\n")).unwrap();
    World::new(m, 3, 1).unwrap()
}

#[test]
fn only_the_field_of_view_is_seen() {
    // A 90° view: facing north (x) the wall A and UAV 3 (east, 90° off) are outside half of it.
    let w = with_sensor("fov_deg = 90.0");
    let p = DVec3::new(0.0, 0.0, -20.0);
    let north = View { p, bearing: 0.0 };
    let points = w.scan(0, north);
    assert!(!points.is_empty() && points.iter().all(|q| (q.y - p.y).abs() <= (q.x - p.x) + 1e-9), "{points:?}");
    assert!(w.bodies(0, north, 0.0).is_empty(), "UAV 3 is 90° off the bearing");
    // Facing south (flying away from A): nothing of A, and UAV 3 still off to the side.
    let south = View::flying(p, DVec3::new(-3.0, 0.0, 0.0));
    assert!(w.scan(0, south).is_empty());
    // Facing east: UAV 3 straight ahead; A's face at 45° and beyond is outside.
    let east = View::flying(p, DVec3::new(0.0, 3.0, 0.0));
    assert_eq!(w.bodies(0, east, 0.0).len(), 1);
    assert!(w.scan(0, east).iter().all(|q| q.y - p.y >= (q.x - p.x) - 1e-9));
}

#[test]
fn a_sensor_that_misses_returns_misses_about_as_often_as_it_is_told_and_the_same_each_run() {
    let all_round = |p| View { p, bearing: 0.0 };
    let p = DVec3::new(0.0, 0.0, -20.0);
    let full = with_sensor("rays = 360").scan(0, all_round(p)).len();
    let w = with_sensor("rays = 360\nmiss = 0.5");
    let half = w.scan(0, all_round(p));
    assert!(full > 100, "{full}");
    let share = half.len() as f64 / full as f64;
    assert!((0.35..0.65).contains(&share), "{} of {full}", half.len());
    assert_eq!(half, with_sensor("rays = 360\nmiss = 0.5").scan(0, all_round(p)), "seeded");
}

#[test]
fn a_bad_sensor_is_named() {
    for (section, field) in
        [("rays = 0", "sensor.rays"), ("fov_deg = 400.0", "sensor.fov_deg"), ("miss = 1.0", "sensor.miss")]
    {
        let e = Mission::from_toml("behind.toml", &format!("{BEHIND}\n[sensor]\n{section}\n")).unwrap_err();
        assert_eq!(e.field, field, "{e}");
    }
}
