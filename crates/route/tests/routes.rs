//! Routes among blocks, over roofs, under a ceiling, to enclosed goals; every leg checked against parry's own distances.

use glam::DVec3;
use parry3d_f64::math::{Pose, Rotation};
use parry3d_f64::query::distance;
use parry3d_f64::shape::{Cuboid, Cylinder, Segment};
use proptest::prelude::*;
use route::{Clearance, Footprint, Map, Prism, Route, RouteError};

const CLEAR: Clearance = Clearance { clearance: 1.6, pad: 2.0, ceiling: None, lane: 0.0 };

fn block(x: f64, y: f64, sx: f64, sy: f64, top: f64) -> Prism {
    Prism { footprint: Footprint::Rect { center: [x, y], half: [sx / 2.0, sy / 2.0], yaw: 0.0 }, top }
}

/// The distance from a route leg to a prism, by parry (cones and cylinders both as cylinders).
fn leg_distance(a: DVec3, b: DVec3, p: &Prism) -> f64 {
    let seg = Segment::new(a, b);
    match p.footprint {
        Footprint::Rect { center, half, yaw } => {
            let pose = Pose::from_parts(DVec3::new(center[0], center[1], -p.top / 2.0), Rotation::from_rotation_z(yaw));
            let shape = Cuboid::new(DVec3::new(half[0], half[1], p.top / 2.0));
            distance(&Pose::IDENTITY, &seg, &pose, &shape).unwrap().distance
        }
        Footprint::Circle { center, radius } => {
            let upright = Rotation::from_rotation_x(-std::f64::consts::FRAC_PI_2);
            let pose = Pose::from_parts(DVec3::new(center[0], center[1], -p.top / 2.0), upright);
            distance(&Pose::IDENTITY, &seg, &pose, &Cylinder::new(p.top / 2.0, radius)).unwrap().distance
        }
    }
}

fn assert_clear(route: &Route, prisms: &[Prism], clearance: f64) {
    for w in route.points.windows(2) {
        for (k, p) in prisms.iter().enumerate() {
            let d = leg_distance(w[0], w[1], p);
            assert!(d >= clearance - 1e-6, "leg {:?} -> {:?} is {d} m from prism {k}", w[0], w[1]);
        }
    }
}

/// A Manhattan grid: `n` x `n` blocks of `size` m with `street` m between them, heights cycling.
fn city(n: usize, size: f64, street: f64) -> Vec<Prism> {
    let pitch = size + street;
    let mut out = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let top = [25.0, 40.0, 55.0, 70.0][(i * 3 + j) % 4];
            out.push(block(
                street + pitch * i as f64 + size / 2.0,
                street + pitch * j as f64 + size / 2.0,
                size,
                size,
                top,
            ));
        }
    }
    out
}

#[test]
fn a_clear_line_is_the_route() {
    let map = Map::new(&[block(50.0, 50.0, 20.0, 20.0, 40.0)], CLEAR);
    let r = map.route(DVec3::new(0.0, 0.0, -20.0), DVec3::new(100.0, 0.0, -20.0)).unwrap();
    assert!(r.is_direct());
}

#[test]
fn a_block_in_the_way_is_gone_round_by_its_corners() {
    let prisms = [block(50.0, 0.0, 20.0, 20.0, 40.0)];
    let map = Map::new(&prisms, CLEAR);
    let (a, b) = (DVec3::new(0.0, 0.0, -20.0), DVec3::new(100.0, 0.0, -20.0));
    let r = map.route(a, b).unwrap();
    assert_eq!(r.corners().len(), 2, "{r:?}");
    assert_clear(&r, &prisms, 1.6);
    // Round the corners at 10 + 3.6 m off the axis: 2 x |(40 - 3.6, 13.6)| + 27.2.
    let side = (40.0f64 - 3.6).hypot(13.6);
    assert!((r.length() - (2.0 * side + 27.2)).abs() < 1e-6, "{}", r.length());
    // The same inputs, the same route.
    assert_eq!(map.route(a, b).unwrap(), r);
}

#[test]
fn a_low_roof_is_climbed_over_when_that_is_shorter_but_not_through_the_ceiling() {
    // A long, low block across the way: round it is about 70 m further, over it 2 x 6.6 m.
    let prisms = [block(50.0, 0.0, 10.0, 120.0, 24.0)];
    let (a, b) = (DVec3::new(0.0, 0.0, -20.0), DVec3::new(100.0, 0.0, -20.0));
    let r = Map::new(&prisms, CLEAR).route(a, b).unwrap();
    let top = r.points.iter().map(|p| -p.z).fold(0.0, f64::max);
    assert!((top - (24.0 + 1.6 + 1.0)).abs() < 1e-9, "{r:?}");
    assert_clear(&r, &prisms, 1.6);
    // With a ceiling at 25 m it must go round.
    let low = Map::new(&prisms, Clearance { ceiling: Some(25.0), ..CLEAR });
    let r = low.route(a, b).unwrap();
    assert!(r.points.iter().all(|p| -p.z <= 25.0 + 1e-9), "{r:?}");
    assert!(r.length() > 160.0, "{}", r.length());
    assert_clear(&r, &prisms, 1.6);
}

#[test]
fn an_enclosed_goal_and_a_goal_inside_a_building_have_no_route() {
    // Four walls round the goal.
    let walls = [
        block(50.0, 40.0, 40.0, 4.0, 60.0),
        block(50.0, 60.0, 40.0, 4.0, 60.0),
        block(30.0, 50.0, 4.0, 40.0, 60.0),
        block(70.0, 50.0, 4.0, 40.0, 60.0),
    ];
    let map = Map::new(&walls, Clearance { ceiling: Some(50.0), ..CLEAR });
    let from = DVec3::new(0.0, 0.0, -20.0);
    assert_eq!(map.route(from, DVec3::new(50.0, 50.0, -20.0)), Err(RouteError::Unreachable));
    assert_eq!(map.route(from, DVec3::new(50.0, 41.0, -20.0)), Err(RouteError::GoalBlocked { prism: 0 }));
    // Without the ceiling it climbs over the walls.
    let r = Map::new(&walls, CLEAR).route(from, DVec3::new(50.0, 50.0, -20.0)).unwrap();
    assert_clear(&r, &walls, 1.6);
    // But not over walls whose tops are unknown (sensed, not mapped): no route, rather than one
    // ten kilometres up.
    let unknown = walls.map(|w| Prism { top: f64::INFINITY, ..w });
    assert_eq!(Map::new(&unknown, CLEAR).route(from, DVec3::new(50.0, 50.0, -20.0)), Err(RouteError::Unreachable));
    let mut open = unknown.to_vec();
    open.pop();
    let r = Map::new(&open, CLEAR).route(from, DVec3::new(50.0, 50.0, -20.0)).unwrap();
    assert!(r.points.iter().all(|p| p.z == -20.0), "round the open side, at the flight's altitude: {r:?}");
}

#[test]
fn a_cylinder_is_gone_round_and_a_wall_with_a_gap_is_passed_through_it() {
    let trunk = [Prism { footprint: Footprint::Circle { center: [50.0, 0.5], radius: 4.0 }, top: 40.0 }];
    let r = Map::new(&trunk, CLEAR).route(DVec3::new(0.0, 0.0, -20.0), DVec3::new(100.0, 0.0, -20.0)).unwrap();
    assert!(!r.is_direct());
    assert_clear(&r, &trunk, 1.6);
    // A wall across x = 50 with a 14 m gap at y = 30.
    let wall = [block(50.0, -20.0, 2.0, 86.0, 60.0), block(50.0, 80.0, 2.0, 86.0, 60.0)];
    let map = Map::new(&wall, Clearance { ceiling: Some(40.0), ..CLEAR });
    let r = map.route(DVec3::new(0.0, 0.0, -20.0), DVec3::new(100.0, 0.0, -20.0)).unwrap();
    assert_clear(&r, &wall, 1.6);
    assert!(r.points.iter().any(|p| p.y > 23.0 && p.y < 37.0), "through the gap: {r:?}");
}

#[test]
fn every_street_point_of_a_city_reaches_every_other() {
    let prisms = city(5, 30.0, 15.0);
    let map = Map::new(&prisms, Clearance { ceiling: Some(20.0), ..CLEAR });
    // Street crossings at 20 m, under every roof.
    let pts: Vec<DVec3> = (0..6)
        .flat_map(|i| (0..6).map(move |j| DVec3::new(7.5 + 45.0 * i as f64, 7.5 + 45.0 * j as f64, -20.0)))
        .collect();
    for (k, a) in pts.iter().enumerate() {
        let b = pts[(k * 7 + 11) % pts.len()];
        if *a == b {
            continue;
        }
        let r = map.route(*a, b).unwrap_or_else(|e| panic!("{a} -> {b}: {e}"));
        assert_clear(&r, &prisms, 1.6);
        // Never longer than the Manhattan distance.
        let manhattan = (a.x - b.x).abs() + (a.y - b.y).abs();
        assert!(r.length() <= manhattan + 1e-6, "{a} -> {b}: {} > {manhattan}", r.length());
    }
}

#[test]
fn a_building_kilometres_away_changes_no_route_through_the_city() {
    // The far building stretches the grid beyond what a dense grid holds: the sparse one is
    // searched instead, and must find the same routes.
    let prisms = city(5, 30.0, 15.0);
    let far: Vec<Prism> = prisms.iter().copied().chain([block(400_000.0, -300_000.0, 20.0, 20.0, 40.0)]).collect();
    let (near_map, far_map) = (Map::new(&prisms, CLEAR), Map::new(&far, CLEAR));
    for k in 0..12 {
        let a = DVec3::new(7.5 + 45.0 * (k % 6) as f64, 7.5, -12.0);
        let b = DVec3::new(7.5 + 45.0 * ((k * 5 + 2) % 6) as f64, 232.5, -18.0);
        let r = near_map.route(a, b).unwrap_or_else(|e| panic!("{a} -> {b}: {e}"));
        assert!(a.x == b.x || !r.is_direct(), "{a} -> {b} crosses the blocks");
        assert_eq!(far_map.route(a, b).unwrap(), r, "{a} -> {b}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Random boxes and trunks, random start and goal: a route, if any, keeps the clearance of
    /// every building on every leg, and starts and ends where asked.
    #[test]
    fn every_leg_keeps_the_clearance(
        seeds in prop::collection::vec((0.0f64..200.0, 0.0f64..200.0, 4.0f64..30.0, 4.0f64..30.0, 10.0f64..60.0, any::<bool>()), 1..20),
        a in (0.0f64..200.0, 0.0f64..200.0, 5.0f64..50.0),
        b in (0.0f64..200.0, 0.0f64..200.0, 5.0f64..50.0),
    ) {
        let prisms: Vec<Prism> = seeds.iter().map(|&(x, y, sx, sy, top, round)| if round {
            Prism { footprint: Footprint::Circle { center: [x, y], radius: sx / 2.0 }, top }
        } else {
            block(x, y, sx, sy, top)
        }).collect();
        let map = Map::new(&prisms, CLEAR);
        let (from, to) = (DVec3::new(a.0, a.1, -a.2), DVec3::new(b.0, b.1, -b.2));
        prop_assume!(map.inside(from).is_none());
        if let Ok(r) = map.route(from, to) {
            prop_assert_eq!(r.points[0], from);
            prop_assert_eq!(*r.points.last().unwrap(), to);
            assert_clear(&r, &prisms, 1.6);
            prop_assert!(r.length() >= from.distance(to) - 1e-9);
        }
    }
}
