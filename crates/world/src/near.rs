//! Which UAVs may be closer than a distance, without comparing every pair: cubic cells of about
//! the distance, so a query visits the cells around a point, not every point.

use std::collections::HashMap;

use glam::DVec3;

/// Points in cubic cells of one size, for "which points are within r of here" with r about the
/// size: a query visits the cells the ball's box touches, not every point.
#[derive(Debug, Clone, Default)]
pub struct Cells {
    size: f64,
    cells: HashMap<[i64; 3], Vec<usize>>,
    /// Points with a non-finite coordinate: in no cell, so offered to every query.
    lost: Vec<usize>,
}

impl Cells {
    /// The points (None: not indexed) in cells of `size` (positive and finite).
    pub fn new(points: impl Iterator<Item = Option<DVec3>>, size: f64) -> Cells {
        let mut out = Cells { size, cells: HashMap::new(), lost: Vec::new() };
        for (i, p) in points.enumerate() {
            let Some(p) = p else { continue };
            match out.cell(p) {
                Some(c) => out.cells.entry(c).or_default().push(i),
                None => out.lost.push(i),
            }
        }
        out
    }

    fn cell(&self, p: DVec3) -> Option<[i64; 3]> {
        let c = (p / self.size).floor();
        // Beyond ±2^53 cells (or NaN) the cell is not a number to index by.
        let ok = |x: f64| x.is_finite() && x.abs() < 9.0e15;
        (ok(c.x) && ok(c.y) && ok(c.z)).then_some([c.x as i64, c.y as i64, c.z as i64])
    }

    /// Into `out`, ascending: every indexed point within `reach` of `p` (and some farther). A
    /// reach that is not finite, or spans too many cells to visit, gives every indexed point.
    pub fn within(&self, p: DVec3, reach: f64, out: &mut Vec<usize>) {
        out.clear();
        let (lo, hi) = (self.cell(p - DVec3::splat(reach)), self.cell(p + DVec3::splat(reach)));
        let span = |a: i64, b: i64| (b - a + 1) as f64;
        match (lo, hi) {
            (Some(lo), Some(hi))
                if reach.is_finite()
                    && span(lo[0], hi[0]) * span(lo[1], hi[1]) * span(lo[2], hi[2])
                        <= 4.0 * self.cells.len() as f64 =>
            {
                for x in lo[0]..=hi[0] {
                    for y in lo[1]..=hi[1] {
                        for z in lo[2]..=hi[2] {
                            if let Some(c) = self.cells.get(&[x, y, z]) {
                                out.extend_from_slice(c);
                            }
                        }
                    }
                }
            }
            _ => self.cells.values().for_each(|c| out.extend_from_slice(c)),
        }
        out.extend_from_slice(&self.lost);
        out.sort_unstable();
    }
}

/// A seeded stream of uniform numbers in [lo, hi), for tests that scatter points.
#[cfg(test)]
pub(crate) fn uniform(seed: u64, lo: f64, hi: f64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (s >> 11) as f64 / (1u64 << 53) as f64 * (hi - lo) + lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cells_hold_every_point_within_reach() {
        let mut next = uniform(5, -100.0, 100.0);
        let mut points: Vec<Option<DVec3>> = (0..400).map(|_| Some(DVec3::new(next(), next(), next() * 0.1))).collect();
        points[5] = None;
        points[9] = Some(DVec3::new(f64::NAN, 0.0, 0.0));
        points[11] = Some(DVec3::new(-0.0, 0.0, 0.0));
        for size in [7.0, 40.0, 1000.0] {
            let cells = Cells::new(points.iter().copied(), size);
            let mut out = Vec::new();
            for reach in [0.0, 3.0, 40.0, 1e300, f64::INFINITY, f64::NAN] {
                for here in points.iter().flatten().copied().chain([DVec3::splat(1e20)]) {
                    cells.within(here, reach, &mut out);
                    assert!(out.windows(2).all(|w| w[0] < w[1]));
                    assert!(!out.contains(&5) && out.contains(&9));
                    for (j, q) in points.iter().enumerate() {
                        if let Some(q) = q
                            && !here.distance(*q).gt(&reach)
                        {
                            assert!(out.contains(&j), "{j} from {here} at {reach} in cells of {size}");
                        }
                    }
                }
            }
        }
    }
}
