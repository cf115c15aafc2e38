//! Walls from what the distance sensor has seen: remembered obstacle points merged into upright
//! boxes, so that a UAV planning on sensing alone routes round a block it has seen and checks its
//! plans against the wall between the points, above and below them.
//!
//! Unknown space counts as free, so a route runs straight through a building until its faces
//! come into view; it is searched again as they do. A sensed point is taken to stand on a wall
//! from the ground to above any flight (buildings stand on the ground; their tops are not seen):
//! routes go round what was seen, never over.

use std::collections::BTreeMap;

use glam::{DVec2, DVec3};

use crate::obstacle::Solid;

/// Sensed points are binned into columns this wide, m: a column holding a point is solid.
pub const COLUMN: f64 = 1.0;

/// The top given to a sensed wall, m: above any flight, so no route climbs over it.
pub const TALL: f64 = 1.0e4;

/// A wall's least half thickness, m (a face traced along an axis has none).
const THIN: f64 = 0.05;

/// A sensed wall: an upright box from the ground to `TALL` over the footprint `lo`..`hi` (north,
/// east), the bounds of the points it was made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    pub lo: DVec2,
    pub hi: DVec2,
}

impl Wall {
    fn center(&self) -> [f64; 2] {
        (0.5 * (self.lo + self.hi)).to_array()
    }

    fn half(&self) -> [f64; 2] {
        (0.5 * (self.hi - self.lo)).max(DVec2::splat(THIN)).to_array()
    }

    /// For the route layer: its top unknown, so never climbed over.
    pub fn prism(&self) -> route::Prism {
        route::Prism {
            footprint: route::Footprint::Rect { center: self.center(), half: self.half(), yaw: 0.0 },
            top: f64::INFINITY,
        }
    }

    pub fn solid(&self) -> Solid {
        Solid::Box { center: self.center(), half: self.half(), height: TALL, yaw: 0.0 }
    }
}

/// The columns holding `points` (those not already within `known`) merged into rectangles, each
/// as the wall the bounds of its points make. Deterministic: the same points give the same walls
/// in the same order.
pub fn walls(points: impl Iterator<Item = DVec3>, known: &route::Map) -> Vec<Wall> {
    // Row (north index) → its solid columns (east index) with the bounds of their points.
    let mut rows: BTreeMap<i64, BTreeMap<i64, Wall>> = BTreeMap::new();
    for p in points {
        if !p.is_finite() || p.abs().max_element() > route::BOUND || known.inside(p).is_some() {
            continue;
        }
        let (i, j) = ((p.x / COLUMN).floor() as i64, (p.y / COLUMN).floor() as i64);
        let q = p.truncate();
        let w = rows.entry(i).or_default().entry(j).or_insert(Wall { lo: q, hi: q });
        w.lo = w.lo.min(q);
        w.hi = w.hi.max(q);
    }
    // Runs of adjacent columns in a row; a run repeated in the next row grows its rectangle.
    #[derive(Clone, Copy)]
    struct Open {
        last_row: i64,
        wall: Wall,
    }
    let join = |a: Wall, b: Wall| Wall { lo: a.lo.min(b.lo), hi: a.hi.max(b.hi) };
    let mut open: BTreeMap<(i64, i64), Open> = BTreeMap::new();
    let mut out = Vec::new();
    for (&i, cols) in &rows {
        // Runs of adjacent columns in the row, with the bounds of their points.
        let mut runs: Vec<((i64, i64), Wall)> = Vec::new();
        for (&j, &w) in cols {
            match runs.last_mut() {
                Some(((_, end), run)) if *end + 1 == j => {
                    *end = j;
                    *run = join(*run, w);
                }
                _ => runs.push(((j, j), w)),
            }
        }
        for (key, w) in runs {
            match open.get_mut(&key) {
                Some(r) if r.last_row == i - 1 => {
                    r.last_row = i;
                    r.wall = join(r.wall, w);
                }
                _ => {
                    if let Some(r) = open.insert(key, Open { last_row: i, wall: w }) {
                        out.push(r.wall);
                    }
                }
            }
        }
        // Rectangles not continued in this row are done.
        let ended: Vec<(i64, i64)> = open.iter().filter(|(_, r)| r.last_row < i).map(|(k, _)| *k).collect();
        for key in ended {
            if let Some(r) = open.remove(&key) {
                out.push(r.wall);
            }
        }
    }
    out.extend(open.into_values().map(|r| r.wall));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn empty() -> route::Map {
        route::Map::new(&[], route::Clearance { clearance: 1.6, pad: route::PAD, ceiling: None, lane: 0.0 })
    }

    fn rects(walls: &[Wall]) -> Vec<([f64; 2], [f64; 2])> {
        walls.iter().map(|w| (w.center(), w.half())).collect()
    }

    #[test]
    fn a_traced_wall_is_one_rectangle_and_an_l_is_two() {
        // A face traced along y at x = 10.2, every 0.6 m.
        let wall: Vec<DVec3> = (0..20).map(|k| DVec3::new(10.2, 0.3 + 0.6 * k as f64, -20.0)).collect();
        let r = rects(&walls(wall.iter().copied(), &empty()));
        assert_eq!(r.len(), 1, "{r:?}");
        assert!((r[0].0[0] - 10.2).abs() < 1e-12 && r[0].1[0] == THIN, "as thin as the trace: {r:?}");
        assert!((r[0].1[1] - 5.7).abs() < 1e-9, "as long as the trace: {r:?}");
        let arm: Vec<DVec3> = (0..8).map(|k| DVec3::new(10.5 + k as f64, 0.5, -20.0)).collect();
        let l = walls(wall.iter().chain(arm.iter()).copied(), &empty());
        assert_eq!(l.len(), 2, "{:?}", rects(&l));
        for p in wall.iter().chain(arm.iter()) {
            let covered =
                rects(&l).iter().any(|(c, h)| (p.x - c[0]).abs() <= h[0] + 1e-12 && (p.y - c[1]).abs() <= h[1] + 1e-12);
            assert!(covered, "{p} is covered");
        }
    }

    #[test]
    fn points_of_a_known_building_and_garbage_are_left_out() {
        let block = route::Prism {
            footprint: route::Footprint::Rect { center: [0.0, 0.0], half: [5.0, 5.0], yaw: 0.0 },
            top: 30.0,
        };
        let known =
            route::Map::new(&[block], route::Clearance { clearance: 1.6, pad: route::PAD, ceiling: None, lane: 0.0 });
        let pts = [DVec3::new(5.0, 0.0, -10.0), DVec3::NAN, DVec3::new(1e9, 0.0, -1.0), DVec3::new(30.0, 0.0, -10.0)];
        let r = rects(&walls(pts.into_iter(), &known));
        assert_eq!(r, vec![([30.0, 0.0], [THIN, THIN])]);
    }
}
