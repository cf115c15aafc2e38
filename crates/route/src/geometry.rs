//! Prisms standing on the ground, their footprints inflated into convex polygons, and the exact test of a 3D segment against one.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// A footprint on the ground (x, y), NED.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Footprint {
    /// A rectangle: centre, half sizes along its own x and y, rotation about z (rad).
    Rect { center: [f64; 2], half: [f64; 2], yaw: f64 },
    /// A disc: centre and radius (a cylinder's, or a cone's base).
    Circle { center: [f64; 2], radius: f64 },
}

/// A solid standing on the ground: a footprint rising to `top` m (altitude; NED z = -top). A cone
/// is its base's cylinder: a route around or over that clears the cone too.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Prism {
    pub footprint: Footprint,
    /// Infinite for a wall whose top is unknown: routes go round it, never over.
    pub top: f64,
}

/// How many sides the polygon around a circle has: an octagon holds the circle within 8 % of its
/// radius, and a route around a trunk turns through four corners at most.
const CIRCLE_SIDES: usize = 8;

/// A convex polygon, counter-clockwise, with each edge's outward unit normal.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    pub vertices: Vec<DVec2>,
    normals: Vec<DVec2>,
    lo: DVec2,
    hi: DVec2,
}

impl Polygon {
    fn new(vertices: Vec<DVec2>) -> Polygon {
        let n = vertices.len();
        let normals = (0..n)
            .map(|i| {
                let e = vertices[(i + 1) % n] - vertices[i];
                DVec2::new(e.y, -e.x).normalize_or_zero()
            })
            .collect();
        let lo = vertices.iter().copied().fold(DVec2::splat(f64::INFINITY), DVec2::min);
        let hi = vertices.iter().copied().fold(DVec2::splat(f64::NEG_INFINITY), DVec2::max);
        Polygon { vertices, normals, lo, hi }
    }

    /// The footprint grown by `by` m: a polygon that contains every point within `by` of it.
    pub fn inflated(footprint: &Footprint, by: f64) -> Polygon {
        match *footprint {
            Footprint::Rect { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let (hx, hy) = (half[0] + by, half[1] + by);
                let vertices = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(u, v)| {
                        let (dx, dy) = (u * hx, v * hy);
                        DVec2::new(center[0] + c * dx - s * dy, center[1] + s * dx + c * dy)
                    })
                    .collect();
                Polygon::new(vertices)
            }
            Footprint::Circle { center, radius } => {
                // Circumscribed: its sides touch the circle of radius + by.
                let apothem = radius + by;
                let r = apothem / (std::f64::consts::PI / CIRCLE_SIDES as f64).cos();
                let vertices = (0..CIRCLE_SIDES)
                    .map(|i| {
                        let a = (i as f64 + 0.5) / CIRCLE_SIDES as f64 * std::f64::consts::TAU;
                        DVec2::new(center[0] + r * a.cos(), center[1] + r * a.sin())
                    })
                    .collect();
                Polygon::new(vertices)
            }
        }
    }

    /// The lower and upper corners of its bounding box.
    pub fn lo(&self) -> DVec2 {
        self.lo
    }

    pub fn hi(&self) -> DVec2 {
        self.hi
    }

    /// Whether `p` is strictly inside (by more than `eps`).
    pub fn contains(&self, p: DVec2, eps: f64) -> bool {
        self.vertices.iter().zip(&self.normals).all(|(q, n)| n.dot(p - *q) < -eps)
    }

    /// The part of the segment from `a` to `b` inside the polygon, as parameters `(s_in, s_out)`
    /// along it (0 at `a`, 1 at `b`), if it passes through the interior (Cyrus-Beck clipping).
    pub fn clip(&self, a: DVec2, b: DVec2) -> Option<(f64, f64)> {
        if a.max(b).cmplt(self.lo).any() || a.min(b).cmpgt(self.hi).any() {
            return None;
        }
        let d = b - a;
        let (mut s_in, mut s_out) = (0.0f64, 1.0f64);
        for (q, n) in self.vertices.iter().zip(&self.normals) {
            // Inside this edge's half-plane: n · (a + s d - q) <= 0.
            let num = n.dot(a - *q);
            let den = n.dot(d);
            if den.abs() < 1e-15 {
                if num >= -1e-12 {
                    return None;
                }
                continue;
            }
            let s = -num / den;
            if den < 0.0 {
                s_in = s_in.max(s);
            } else {
                s_out = s_out.min(s);
            }
            if s_in >= s_out - 1e-12 {
                return None;
            }
        }
        Some((s_in, s_out))
    }
}

/// A prism prepared for routing: the polygon no route may enter below `ceiling_of_block`, and the
/// polygon whose corners are the route's nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Inflated {
    /// The footprint grown by the clearance.
    pub block: Polygon,
    /// The footprint grown by the clearance and the corner pad: where a route turns.
    pub corners: Polygon,
    /// The roof's altitude plus the clearance, m.
    pub top: f64,
}

impl Inflated {
    pub fn new(prism: &Prism, clearance: f64, pad: f64) -> Inflated {
        Inflated {
            block: Polygon::inflated(&prism.footprint, clearance),
            corners: Polygon::inflated(&prism.footprint, clearance + pad),
            top: prism.top + clearance,
        }
    }

    /// Whether the straight segment from `a` to `b` (NED) enters the inflated prism: its part over
    /// the grown footprint dips below the grown roof somewhere. Altitude is linear along the
    /// segment, so its lowest point over the footprint is one end of that part.
    pub fn blocks(&self, a: DVec3, b: DVec3) -> bool {
        let (ha, hb) = (-a.z, -b.z);
        if ha >= self.top && hb >= self.top {
            return false;
        }
        match self.block.clip(a.truncate(), b.truncate()) {
            None => false,
            Some((s0, s1)) => {
                let h = |s: f64| ha + s * (hb - ha);
                h(s0).min(h(s1)) < self.top
            }
        }
    }

    /// Whether the point (NED) is inside the inflated prism.
    pub fn contains(&self, p: DVec3) -> bool {
        -p.z < self.top && self.block.contains(p.truncate(), 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_through_a_box_is_clipped_where_it_enters_and_leaves() {
        let f = Footprint::Rect { center: [0.0, 0.0], half: [5.0, 5.0], yaw: 0.0 };
        let p = Polygon::inflated(&f, 1.0);
        let (s0, s1) = p.clip(DVec2::new(-10.0, 0.0), DVec2::new(10.0, 0.0)).unwrap();
        assert!((s0 - 0.2).abs() < 1e-12 && (s1 - 0.8).abs() < 1e-12, "{s0} {s1}");
        assert!(p.clip(DVec2::new(-10.0, 7.0), DVec2::new(10.0, 7.0)).is_none());
        // Along a side: not inside.
        assert!(p.clip(DVec2::new(-10.0, 6.0), DVec2::new(10.0, 6.0)).is_none());
        assert!(p.contains(DVec2::new(5.9, 5.9), 0.0));
        assert!(!p.contains(DVec2::new(6.1, 0.0), 0.0));
    }

    #[test]
    fn a_segment_over_the_roof_does_not_block_one_that_dips_does() {
        let prism = Prism { footprint: Footprint::Circle { center: [0.0, 0.0], radius: 3.0 }, top: 20.0 };
        let x = Inflated::new(&prism, 1.5, 1.0);
        assert!(!x.blocks(DVec3::new(-10.0, 0.0, -22.0), DVec3::new(10.0, 0.0, -22.0)));
        assert!(x.blocks(DVec3::new(-10.0, 0.0, -20.0), DVec3::new(10.0, 0.0, -20.0)));
        // Climbing across: low over the near side.
        assert!(x.blocks(DVec3::new(-5.0, 0.0, -10.0), DVec3::new(5.0, 0.0, -40.0)));
        // Climbing before it: over the footprint it is already high.
        assert!(!x.blocks(DVec3::new(-5.0, 0.0, -21.6), DVec3::new(-30.0, 0.0, -10.0)));
        // The octagon holds the grown circle.
        for i in 0..360 {
            let a = (i as f64).to_radians();
            let q = DVec2::new(a.cos(), a.sin()) * 4.49;
            assert!(x.block.contains(q, 0.0), "{q}");
        }
    }
}
