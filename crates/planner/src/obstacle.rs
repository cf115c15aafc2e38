//! Known obstacles as simple solids on the ground with closed-form signed distances (fast enough for the cost).
//!
//! The same buildings the world models with parry3d-f64; the world's tests
//! check these distances against parry's. Signed: negative inside, so the
//! optimizer still has a gradient out of a building.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// A solid standing on the ground (z = 0, NED: heights are -z).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Solid {
    /// Footprint centre, half sizes along its own x and y, height, rotation about z (rad).
    Box {
        center: [f64; 2],
        half: [f64; 2],
        height: f64,
        yaw: f64,
    },
    /// Base centre, base radius, height (apex above the centre).
    Cone {
        center: [f64; 2],
        radius: f64,
        height: f64,
    },
    Cylinder {
        center: [f64; 2],
        radius: f64,
        height: f64,
    },
}

fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).length()
}

impl Solid {
    /// Signed distance from `p` to the solid: positive outside, negative inside.
    #[inline]
    pub fn signed_distance(&self, p: DVec3) -> f64 {
        let h = -p.z;
        match *self {
            Solid::Box { center, half, height, yaw } => {
                let (s, c) = yaw.sin_cos();
                let d = DVec2::new(p.x - center[0], p.y - center[1]);
                let q = DVec3::new((c * d.x + s * d.y).abs(), (-s * d.x + c * d.y).abs(), (h - height / 2.0).abs());
                let e = q - DVec3::new(half[0], half[1], height / 2.0);
                let outside = e.max(DVec3::ZERO).length();
                if outside > 0.0 { outside } else { e.max_element() }
            }
            Solid::Cylinder { center, radius, height } => {
                let r = DVec2::new(p.x - center[0], p.y - center[1]).length();
                let e = DVec2::new(r - radius, (h - height / 2.0).abs() - height / 2.0);
                let outside = e.max(DVec2::ZERO).length();
                if outside > 0.0 { outside } else { e.max_element() }
            }
            Solid::Cone { center, radius, height } => {
                // The half cross-section in the (r, h) plane: the triangle (0,0), (R,0), (0,H).
                let r = DVec2::new(p.x - center[0], p.y - center[1]).length();
                let q = DVec2::new(r, h);
                let base = segment_distance(q, DVec2::ZERO, DVec2::new(radius, 0.0));
                let slant = segment_distance(q, DVec2::new(radius, 0.0), DVec2::new(0.0, height));
                let d = base.min(slant);
                let inside = h >= 0.0 && h <= height * (1.0 - r / radius);
                if inside { -d } else { d }
            }
        }
    }
}
