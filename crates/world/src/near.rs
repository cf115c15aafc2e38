//! Which UAVs may be closer than a distance, without comparing every pair: a sort along x and a
//! sweep over the slab around each one.

use glam::DVec3;

/// Points sorted along x.
#[derive(Debug, Clone, Default)]
pub struct Sweep {
    /// Point indices by increasing x (ties by index).
    order: Vec<usize>,
    /// Where each point is in `order`.
    rank: Vec<usize>,
    /// The x of `order`'s points.
    xs: Vec<f64>,
}

impl Sweep {
    pub fn new(points: impl Iterator<Item = DVec3>) -> Sweep {
        let xs: Vec<f64> = points.map(|p| p.x).collect();
        let mut order: Vec<usize> = (0..xs.len()).collect();
        order.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]).then(a.cmp(&b)));
        let mut rank = vec![0; xs.len()];
        for (r, &i) in order.iter().enumerate() {
            rank[i] = r;
        }
        let xs = order.iter().map(|&i| xs[i]).collect();
        Sweep { order, rank, xs }
    }

    /// Into `out`, ascending: every other point whose x is within `reach` of point `i`'s (so
    /// every point closer than `reach` to it, and some farther). An infinite or NaN reach gives all.
    pub fn within(&self, i: usize, reach: f64, out: &mut Vec<usize>) {
        out.clear();
        let r = self.rank[i];
        let x = self.xs[r];
        let near = |k: usize| !(self.xs[k] - x).abs().ge(&reach);
        out.extend((r + 1..self.xs.len()).take_while(|&k| near(k)).map(|k| self.order[k]));
        out.extend((0..r).rev().take_while(|&k| near(k)).map(|k| self.order[k]));
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slab_holds_every_point_within_reach() {
        let mut s = 11u64;
        let mut next = || {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 40.0 - 20.0
        };
        let points: Vec<DVec3> = (0..300).map(|_| DVec3::new(next(), next(), next())).collect();
        // Two at the same x, to see ties kept.
        let mut points = points;
        points[7].x = points[3].x;
        let sweep = Sweep::new(points.iter().copied());
        let mut out = Vec::new();
        for reach in [0.5, 3.0, 12.0, f64::INFINITY] {
            for i in 0..points.len() {
                sweep.within(i, reach, &mut out);
                assert!(out.windows(2).all(|w| w[0] < w[1]) && !out.contains(&i));
                for j in 0..points.len() {
                    if j != i && points[i].distance(points[j]) < reach {
                        assert!(out.contains(&j), "{i} {j} at {reach}");
                    }
                }
            }
        }
        sweep.within(3, 1e-12, &mut out);
        assert!(out.contains(&7));
    }
}
