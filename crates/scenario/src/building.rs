//! Buildings as solid shapes on the ground (z = 0, NED), with parry3d-f64 for distance, nearest point and rays.

use glam::DVec3;
use parry3d_f64::math::{Pose, Rotation};
use parry3d_f64::query::{PointQuery, Ray, RayCast};
use parry3d_f64::shape::{Cone, Cuboid, Cylinder};
use serde::{Deserialize, Serialize};

/// A building as written in a config: its shape and footprint, standing on the ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum BuildingSpec {
    /// A box: footprint centre (x, y), footprint size (along x, along y), height, rotation about z.
    Cuboid {
        id: String,
        center: [f64; 2],
        size: [f64; 2],
        height: f64,
        #[serde(default)]
        yaw_deg: f64,
    },
    /// A cone with its base on the ground: base centre, base radius, height.
    Cone { id: String, center: [f64; 2], radius: f64, height: f64 },
    /// A vertical cylinder: base centre, radius, height.
    Cylinder { id: String, center: [f64; 2], radius: f64, height: f64 },
}

impl BuildingSpec {
    pub fn id(&self) -> &str {
        match self {
            BuildingSpec::Cuboid { id, .. } | BuildingSpec::Cone { id, .. } | BuildingSpec::Cylinder { id, .. } => id,
        }
    }

    pub fn center(&self) -> [f64; 2] {
        match self {
            BuildingSpec::Cuboid { center, .. }
            | BuildingSpec::Cone { center, .. }
            | BuildingSpec::Cylinder { center, .. } => *center,
        }
    }

    pub fn height(&self) -> f64 {
        match self {
            BuildingSpec::Cuboid { height, .. }
            | BuildingSpec::Cone { height, .. }
            | BuildingSpec::Cylinder { height, .. } => *height,
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            BuildingSpec::Cuboid { .. } => "cuboid",
            BuildingSpec::Cone { .. } => "cone",
            BuildingSpec::Cylinder { .. } => "cylinder",
        }
    }

    /// The dimensions that must be positive, with their field names.
    pub fn positive_fields(&self) -> Vec<(&'static str, f64)> {
        match self {
            BuildingSpec::Cuboid { size, height, .. } => {
                vec![("size[0]", size[0]), ("size[1]", size[1]), ("height", *height)]
            }
            BuildingSpec::Cone { radius, height, .. } | BuildingSpec::Cylinder { radius, height, .. } => {
                vec![("radius", *radius), ("height", *height)]
            }
        }
    }
}

#[derive(Debug, Clone)]
enum Solid {
    Cuboid(Cuboid),
    Cone(Cone),
    Cylinder(Cylinder),
}

/// A validated building with its collision shape.
#[derive(Debug, Clone)]
pub struct Building {
    spec: BuildingSpec,
    pose: Pose,
    solid: Solid,
}

/// The nearest point of a building's surface to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    pub point: DVec3,
    /// Distance from the query point to `point`; 0 when inside.
    pub distance: f64,
    pub inside: bool,
}

impl Building {
    /// Builds the solid; dimensions must already be checked positive.
    pub fn new(spec: BuildingSpec) -> Self {
        let [cx, cy] = spec.center();
        let h = spec.height();
        // Standing on z = 0 and rising towards -z.
        let centre = DVec3::new(cx, cy, -h / 2.0);
        // parry's cones and cylinders stand along local +y (apex at +y): turn +y to world -z.
        let upright = Rotation::from_rotation_x(-std::f64::consts::FRAC_PI_2);
        let (pose, solid) = match &spec {
            BuildingSpec::Cuboid { size, yaw_deg, .. } => (
                Pose::from_parts(centre, Rotation::from_rotation_z(yaw_deg.to_radians())),
                Solid::Cuboid(Cuboid::new(DVec3::new(size[0] / 2.0, size[1] / 2.0, h / 2.0))),
            ),
            BuildingSpec::Cone { radius, .. } => {
                (Pose::from_parts(centre, upright), Solid::Cone(Cone::new(h / 2.0, *radius)))
            }
            BuildingSpec::Cylinder { radius, .. } => {
                (Pose::from_parts(centre, upright), Solid::Cylinder(Cylinder::new(h / 2.0, *radius)))
            }
        };
        Building { spec, pose, solid }
    }

    pub fn spec(&self) -> &BuildingSpec {
        &self.spec
    }

    pub fn id(&self) -> &str {
        self.spec.id()
    }

    fn shape(&self) -> &dyn ShapeQueries {
        match &self.solid {
            Solid::Cuboid(s) => s,
            Solid::Cone(s) => s,
            Solid::Cylinder(s) => s,
        }
    }

    /// The nearest point of the building to `p` (what a distance sensor reports).
    pub fn nearest(&self, p: DVec3) -> Nearest {
        let proj = self.shape().project(&self.pose, p);
        let distance = if proj.is_inside { 0.0 } else { (proj.point - p).length() };
        Nearest { point: proj.point, distance, inside: proj.is_inside }
    }

    /// Distance from `p` to the building (0 inside).
    pub fn distance(&self, p: DVec3) -> f64 {
        self.nearest(p).distance
    }

    pub fn contains(&self, p: DVec3) -> bool {
        self.nearest(p).inside
    }

    /// Whether the straight segment from `a` to `b` passes through the building.
    pub fn segment_hits(&self, a: DVec3, b: DVec3) -> bool {
        let ray = Ray::new(a, b - a);
        self.shape().ray(&self.pose, &ray, 1.0).is_some()
    }

    /// First hit of a ray from `origin` along unit `dir` within `max_range`, as a distance.
    pub fn ray_distance(&self, origin: DVec3, dir: DVec3, max_range: f64) -> Option<f64> {
        let ray = Ray::new(origin, dir.normalize_or_zero());
        self.shape().ray(&self.pose, &ray, max_range)
    }

    /// The footprint outline on the ground (x, y), for plots and summaries.
    pub fn footprint(&self) -> Vec<[f64; 2]> {
        let [cx, cy] = self.spec.center();
        match &self.spec {
            BuildingSpec::Cuboid { size, yaw_deg, .. } => {
                let (s, c) = yaw_deg.to_radians().sin_cos();
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(u, v)| {
                        let (dx, dy) = (u * size[0] / 2.0, v * size[1] / 2.0);
                        [cx + c * dx - s * dy, cy + s * dx + c * dy]
                    })
                    .collect()
            }
            BuildingSpec::Cone { radius, .. } | BuildingSpec::Cylinder { radius, .. } => (0..32)
                .map(|i| {
                    let a = i as f64 / 32.0 * std::f64::consts::TAU;
                    [cx + radius * a.cos(), cy + radius * a.sin()]
                })
                .collect(),
        }
    }
}

/// The two parry queries the project uses, over the concrete shapes.
trait ShapeQueries {
    fn project(&self, pose: &Pose, p: DVec3) -> parry3d_f64::query::PointProjection;
    fn ray(&self, pose: &Pose, ray: &Ray, max: f64) -> Option<f64>;
}

impl<T: PointQuery + RayCast> ShapeQueries for T {
    fn project(&self, pose: &Pose, p: DVec3) -> parry3d_f64::query::PointProjection {
        self.project_point(pose, p, true)
    }

    fn ray(&self, pose: &Pose, ray: &Ray, max: f64) -> Option<f64> {
        self.cast_ray(pose, ray, max, true)
    }
}
