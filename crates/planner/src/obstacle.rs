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
    /// The ground, z = 0: every UAV knows its height (an altimeter), map or no map.
    Ground,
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
            Solid::Ground => h,
        }
    }
}

/// The buildings among `solids` as the route layer's prisms (a cone as its base's cylinder); the
/// ground is every route's floor anyway.
pub(crate) fn route_prisms(solids: &[Solid]) -> Vec<route::Prism> {
    solids
        .iter()
        .filter_map(|x| match *x {
            Solid::Box { center, half, height, yaw } => {
                Some(route::Prism { footprint: route::Footprint::Rect { center, half, yaw }, top: height })
            }
            Solid::Cylinder { center, radius, height } | Solid::Cone { center, radius, height } => {
                Some(route::Prism { footprint: route::Footprint::Circle { center, radius }, top: height })
            }
            Solid::Ground => None,
        })
        .collect()
}

/// A solid prepared for many distance queries: its rotation and a bounding cylinder computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bounded {
    solid: Solid,
    /// cos and sin of a box's yaw.
    rotation: (f64, f64),
    /// Footprint centre and a radius that contains the footprint.
    center: DVec2,
    radius: f64,
    /// Its top's altitude (∞ for the ground, which has no footprint).
    top: f64,
}

impl Bounded {
    fn new(solid: Solid) -> Bounded {
        let (center, radius, top, rotation) = match solid {
            Solid::Box { center, half, height, yaw } => {
                let (s, c) = yaw.sin_cos();
                (DVec2::from_array(center), DVec2::from_array(half).length(), height, (c, s))
            }
            Solid::Cone { center, radius, height } | Solid::Cylinder { center, radius, height } => {
                (DVec2::from_array(center), radius, height, (1.0, 0.0))
            }
            Solid::Ground => (DVec2::ZERO, f64::INFINITY, f64::INFINITY, (1.0, 0.0)),
        };
        Bounded { solid, rotation, center, radius, top }
    }

    /// A lower bound on the distance from `p`, from the bounding cylinder alone (0 for the ground).
    #[inline]
    fn lower_bound(&self, p: DVec3) -> f64 {
        if self.radius.is_infinite() {
            return f64::NEG_INFINITY;
        }
        let side = (DVec2::new(p.x, p.y) - self.center).length() - self.radius;
        side.max(-p.z - self.top)
    }

    #[inline]
    fn signed_distance(&self, p: DVec3) -> f64 {
        match self.solid {
            Solid::Box { center, half, height, .. } => {
                let (c, s) = self.rotation;
                let h = -p.z;
                let d = DVec2::new(p.x - center[0], p.y - center[1]);
                let q = DVec3::new((c * d.x + s * d.y).abs(), (-s * d.x + c * d.y).abs(), (h - height / 2.0).abs());
                let e = q - DVec3::new(half[0], half[1], height / 2.0);
                let outside = e.max(DVec3::ZERO).length();
                if outside > 0.0 { outside } else { e.max_element() }
            }
            other => other.signed_distance(p),
        }
    }
}

/// The obstacles of one check: sensed points and solids, prepared for many distance queries.
#[derive(Debug, Clone)]
pub struct Obstacles<'a> {
    points: &'a [DVec3],
    solids: Vec<Bounded>,
}

impl<'a> Obstacles<'a> {
    pub fn new(points: &'a [DVec3], solids: &[Solid]) -> Obstacles<'a> {
        Obstacles { points, solids: solids.iter().copied().map(Bounded::new).collect() }
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty() && self.solids.is_empty()
    }

    /// [`Obstacles::distance`] with its gradient in `p` (zero where it is capped).
    pub fn distance_and_gradient(&self, p: DVec3, cap: f64) -> (f64, DVec3) {
        let mut best = cap * cap;
        let mut nearest: Option<DVec3> = None;
        for o in self.points {
            let d2 = (*o - p).length_squared();
            if d2 < best {
                best = d2;
                nearest = Some(*o);
            }
        }
        let mut best = best.sqrt();
        let mut grad = nearest.map_or(DVec3::ZERO, |o| (p - o) / best.max(1e-12));
        let mut solid: Option<&Bounded> = None;
        for s in &self.solids {
            if s.lower_bound(p) < best {
                let d = s.signed_distance(p);
                if d < best {
                    best = d;
                    solid = Some(s);
                }
            }
        }
        if let Some(s) = solid {
            // Central differences on the one nearest solid: six distances, exact to ~1e-9.
            let h = 1e-6;
            let f = |dp: DVec3| s.signed_distance(p + dp) - s.signed_distance(p - dp);
            grad = DVec3::new(f(DVec3::X * h), f(DVec3::Y * h), f(DVec3::Z * h)) / (2.0 * h);
        }
        (best, grad)
    }

    /// The distance from `p` to the nearest point or solid (solids signed: negative inside),
    /// exact where it is below `cap` and at least `cap` elsewhere (far solids are not measured).
    /// Capped like this it is still 1-Lipschitz in `p`.
    #[inline]
    pub fn distance(&self, p: DVec3, cap: f64) -> f64 {
        let mut best = cap * cap;
        for o in self.points {
            best = best.min((*o - p).length_squared());
        }
        let mut best = best.sqrt();
        for s in &self.solids {
            if s.lower_bound(p) < best {
                best = best.min(s.signed_distance(p));
            }
        }
        best
    }
}
