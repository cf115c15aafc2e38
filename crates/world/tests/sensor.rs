//! The distance sensor cannot see through walls: a building or a body behind a nearer building is not returned.

use glam::DVec3;
use scenario::Mission;
use world::World;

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
    let points = w.scan(p);
    assert!(!points.is_empty());
    // Everything returned is on A's near face (x = 10), nothing of B (x >= 20).
    for q in &points {
        assert!((q.x - 10.0).abs() < 1e-6, "{q}: only A's near face is seen");
    }
    assert!(points.iter().any(|q| q.distance(DVec3::new(10.0, 0.0, -20.0)) < 1e-6), "A's nearest point");
    // From beside B, past A's end, B is seen.
    let beside = DVec3::new(22.0, 25.0, -20.0);
    assert!(w.scan(beside).iter().any(|q| q.x > 19.9 && q.x < 24.1 && q.y <= 5.0 + 1e-6));
    let seen: Vec<DVec3> = w.bodies(0, p, 0.0).iter().map(|b| b.p).collect();
    assert!(seen.iter().any(|b| b.distance(DVec3::new(0.0, 15.0, -20.0)) < 1e-6), "UAV 3 in the open: {seen:?}");
    assert!(!seen.iter().any(|b| b.x > 10.0), "UAV 2 is behind A: {seen:?}");
}
