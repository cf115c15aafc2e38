//! Deadlines and goals judged along the route round the buildings, not the straight line through them.

use scenario::{ConfigError, Mission};

/// One UAV crossing behind a block: 100 m straight, about 130 m round it.
fn behind_a_block(time: f64, goal: [f64; 3], ceiling: Option<f64>) -> String {
    let ceiling = ceiling.map_or(String::new(), |c| format!("[params]\nceiling = {c}\n\n"));
    format!(
        r#"[mission]
name = "behind"

{ceiling}[[building]]
id = "B1"
shape = "cuboid"
center = [50.0, 0.0]
size = [30.0, 60.0]
height = 60.0

[[uav]]
id = 1
start = [0.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [{}, {}, {}]
velocity = [0.0, 0.0, 0.0]
time = {time}
"#,
        goal[0], goal[1], goal[2]
    )
}

fn error(text: &str) -> ConfigError {
    Mission::from_toml("behind.toml", text).expect_err("the config must be rejected")
}

#[test]
fn a_deadline_the_straight_line_allows_but_the_route_does_not_is_rejected_with_the_least_time() {
    // 100 m in 22 s: the straight line needs 18.7 s, the route round the block more.
    let t = behind_a_block(22.0, [100.0, 0.0, -20.0], None);
    let e = error(&t);
    let shown = e.to_string();
    assert_eq!(e.field, "uav[0].task[0].time", "{shown}");
    assert_eq!(e.line, Some(t.lines().position(|l| l.starts_with("time = 22")).unwrap() + 1), "{shown}");
    for w in ["along the shortest route round the buildings", "corners", "the earliest feasible time is"] {
        assert!(shown.contains(w), "{shown:?} lacks {w:?}");
    }
    // The least time it names is accepted, and the leg knows its route.
    let least: f64 =
        shown.split("the earliest feasible time is ").nth(1).unwrap().trim_end_matches(" s").parse().unwrap();
    let m = Mission::from_toml("behind.toml", &behind_a_block(least + 0.01, [100.0, 0.0, -20.0], None)).unwrap();
    let leg = &m.legs(0)[0];
    let route = leg.route.as_ref().expect("a route round the block");
    assert!(route.length() > 120.0 && !route.corners().is_empty(), "{route:?}");
    assert!((leg.least - least).abs() < 0.01);
}

#[test]
fn a_goal_inside_a_buildings_clearance_or_enclosed_is_rejected() {
    let e = error(&behind_a_block(60.0, [66.55, 0.0, -20.0], None));
    assert_eq!(e.field, "uav[0].task[0].position", "{e}");
    assert!(e.to_string().contains("within the plans' clearance") && e.to_string().contains("B1"), "{e}");
    // A courtyard closed on four sides under a ceiling.
    let closed = r#"[mission]
name = "courtyard"

[params]
ceiling = 30.0

[[building]]
id = "N"
shape = "cuboid"
center = [70.0, 0.0]
size = [2.0, 42.0]
height = 40.0

[[building]]
id = "S"
shape = "cuboid"
center = [30.0, 0.0]
size = [2.0, 42.0]
height = 40.0

[[building]]
id = "E"
shape = "cuboid"
center = [50.0, 20.0]
size = [42.0, 2.0]
height = 40.0

[[building]]
id = "W"
shape = "cuboid"
center = [50.0, -20.0]
size = [42.0, 2.0]
height = 40.0

[[uav]]
id = 1
start = [0.0, 0.0, -20.0]
[[uav.task]]
kind = "waypoint"
position = [50.0, 0.0, -20.0]
velocity = [0.0, 0.0, 0.0]
time = 200.0
"#;
    let e = error(closed);
    assert!(e.to_string().contains("no route reaches") && e.to_string().contains("enclosed"), "{e}");
    assert!(e.to_string().contains("ceiling of 30 m"), "{e}");
    // Without the ceiling it climbs over the walls.
    assert!(Mission::from_toml("open.toml", &closed.replace("[params]\nceiling = 30.0\n", "")).is_ok());
}

#[test]
fn a_goal_above_the_ceiling_and_a_bad_ceiling_are_named() {
    let e = error(&behind_a_block(80.0, [100.0, 0.0, -35.0], Some(30.0)));
    assert_eq!(e.field, "uav[0].task[0].position", "{e}");
    assert!(e.to_string().contains("above the ceiling of 30 m"), "{e}");
    let e = error(&behind_a_block(80.0, [100.0, 0.0, -20.0], Some(-5.0)));
    assert_eq!(e.field, "params.ceiling", "{e}");
}
