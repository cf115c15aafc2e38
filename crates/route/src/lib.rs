//! The route layer: the shortest collision-free route among prisms standing on the ground, from a
//! visibility graph over their inflated footprints searched with A*, and its timing to a goal as
//! a chain of tau-G segments (`timing`). No I/O.
//!
//! Method (ARCHITECTURE.md says why): every prism's footprint is grown by the clearance into a
//! convex polygon that no route may enter below the grown roof, and by the clearance and a pad
//! into a polygon whose corners are the graph's nodes. An edge is a straight 3D segment tested
//! exactly against every grown prism (`geometry::Inflated::blocks`). A route is searched at each of a
//! few *cruise altitudes*: the start's and the goal's (corners in between by distance), and the
//! roofs a climb would clear, each with a climb over the start and a descent over the goal; the
//! shortest wins. Ties and orders are fixed, so the same inputs give the same route.

pub mod bound;
mod geometry;
mod grid;
mod timing;

use glam::DVec3;
use pathfinding::directed::astar::astar;
use serde::{Deserialize, Serialize};

pub use geometry::{Footprint, Inflated, Polygon, Prism};
pub use timing::{Arrival, Chain, ChainError, Limits, Memo, chain, least_time, least_time_checked};

/// How much farther out than the clearance routes turn by default, m: room for a turn flown as a
/// curve (it cuts its corner by about a third of the distance it is begun before it) and for a
/// dodge off the route.
pub const PAD: f64 = 2.0;

/// How the map is grown.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clearance {
    /// No route comes nearer than this to a prism, m (the plans' clearance).
    pub clearance: f64,
    /// Routes turn this much farther out, m: room for a turn flown as a curve, and for the
    /// planner to dodge off the route.
    pub pad: f64,
    /// Routes stay below this altitude, m, if set.
    pub ceiling: Option<f64>,
    /// Routes keep right, m: each is offset half this to the right of the shortest line through
    /// its corners, so that two UAVs flying a street opposite ways fly it this far apart rather
    /// than head-on (0: the shortest route).
    pub lane: f64,
}

/// A route: its points from the start to the goal (NED), every turn a corner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Route {
    pub points: Vec<DVec3>,
}

impl Route {
    pub fn length(&self) -> f64 {
        self.points.windows(2).map(|w| w[0].distance(w[1])).sum()
    }

    /// The corners between the start and the goal.
    pub fn corners(&self) -> &[DVec3] {
        let n = self.points.len();
        if n <= 2 { &[] } else { &self.points[1..n - 1] }
    }

    /// Whether it is the straight line.
    pub fn is_direct(&self) -> bool {
        self.points.len() <= 2
    }
}

/// Why there is no route.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum RouteError {
    /// The goal lies within the clearance of prism `prism` (index).
    #[error("the goal is within the clearance of building {prism}")]
    GoalBlocked { prism: usize },
    /// Nothing connects the start to the goal (the goal is enclosed, or the start is).
    #[error("no route reaches the goal: it is enclosed by buildings, or the start is")]
    Unreachable,
    /// The start or the goal is not finite or farther than [`BOUND`] from the origin.
    #[error("the start or the goal is beyond {BOUND} m: no route is searched")]
    Far,
}

/// Routes are searched within this distance of the origin on each axis, m (integer costs in
/// micrometres stay far from overflowing).
pub const BOUND: f64 = 1e6;

fn within(p: DVec3) -> bool {
    p.abs().max_element() <= BOUND
}

/// The buildings a route keeps clear of, prepared.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    prisms: Vec<Inflated>,
    clearance: Clearance,
    /// Which prisms each cell of the ground overlaps, and those too large to list.
    grid: grid::Grid,
    unlisted: Vec<usize>,
}

/// Costs in micrometres: A* wants an ordered cost, and integers keep the search exact.
fn cost(d: f64) -> u64 {
    (d * 1e6).round() as u64
}

/// Climb to clear a roof by this much besides the clearance, m.
const OVER_ROOF: f64 = 1.0;

/// At most this many roofs are tried as cruise altitudes, the lowest first.
const MAX_CRUISES: usize = 4;

impl Map {
    pub fn new(prisms: &[Prism], clearance: Clearance) -> Map {
        // Corners half a lane beyond the pad: the offset to the right brings right turns back.
        let pad = clearance.pad + 0.5 * clearance.lane.max(0.0);
        let prisms: Vec<Inflated> = prisms.iter().map(|p| Inflated::new(p, clearance.clearance, pad)).collect();
        let grid = grid::Grid::new(&prisms);
        let unlisted = grid.unlisted(prisms.len());
        Map { prisms, clearance, grid, unlisted }
    }

    pub fn is_empty(&self) -> bool {
        self.prisms.is_empty()
    }

    pub fn clearance(&self) -> Clearance {
        self.clearance
    }

    /// Whether the straight segment from `a` to `b` keeps the clearance of every prism, leaving
    /// out those that hold `a` (a UAV already within one flies out of it).
    pub fn clear(&self, a: DVec3, b: DVec3) -> bool {
        self.keeps_clear(a, b, true)
    }

    /// Whether no prism but, with `leave`, those holding `a` comes within the clearance of the
    /// segment: the prisms of the cells it crosses, and the unlisted ones.
    fn keeps_clear(&self, a: DVec3, b: DVec3, leave: bool) -> bool {
        let ok = |k: usize| {
            let x = &self.prisms[k];
            (leave && x.contains(a)) || !x.blocks(a, b)
        };
        self.unlisted.iter().all(|&k| ok(k)) && self.grid.all(a.truncate(), b.truncate(), ok)
    }

    /// The prism (index) whose clearance holds `p`, if any.
    pub fn inside(&self, p: DVec3) -> Option<usize> {
        let q = p.truncate();
        let mut found: Option<usize> = None;
        let hit = |k: usize| {
            if self.prisms[k].contains(p) {
                found = Some(found.map_or(k, |f: usize| f.min(k)));
            }
            true
        };
        let _ = self.grid.all(q, q, hit);
        for &k in &self.unlisted {
            if self.prisms[k].contains(p) {
                found = Some(found.map_or(k, |f| f.min(k)));
            }
        }
        found
    }

    /// The shortest route from `from` to `to` (NED) that keeps the clearance, through the corners
    /// of the grown footprints, at the best of a few cruise altitudes.
    pub fn route(&self, from: DVec3, to: DVec3) -> Result<Route, RouteError> {
        if !(within(from) && within(to)) {
            return Err(RouteError::Far);
        }
        if let Some(prism) = self.inside(to) {
            return Err(RouteError::GoalBlocked { prism });
        }
        if self.clear(from, to) {
            return Ok(Route { points: vec![from, to] });
        }
        let mut best = self.search(from, to, Cruise::Between);
        let (h0, h1) = (-from.z, -to.z);
        // Roofs to climb over, the lowest first, each only while it can still be shorter (and
        // known: a wall whose top was never seen is not climbed to ten kilometres).
        let mut roofs: Vec<f64> = self
            .prisms
            .iter()
            .map(|x| x.top + OVER_ROOF)
            .filter(|h| h.is_finite() && *h > h0.min(h1) && self.clearance.ceiling.is_none_or(|c| *h <= c))
            .collect();
        roofs.sort_by(f64::total_cmp);
        roofs.dedup();
        let straight = from.distance(to);
        let mut tried = 0;
        for h in roofs {
            if tried >= MAX_CRUISES {
                break;
            }
            let climb = (h - h0).max(0.0) + (h - h1).max(0.0) - (h0 - h1).abs();
            if best.as_ref().is_some_and(|b| straight + climb >= b.length()) {
                continue;
            }
            tried += 1;
            if let Some(r) = self.search(from, to, Cruise::At(h))
                && best.as_ref().is_none_or(|b| r.length() < b.length() - 1e-9)
            {
                best = Some(r);
            }
        }
        best.ok_or(RouteError::Unreachable)
    }

    /// A* over the visibility graph at one cruise altitude.
    fn search(&self, from: DVec3, to: DVec3, cruise: Cruise) -> Option<Route> {
        let (h0, h1) = (-from.z, -to.z);
        // The prisms that can stand in the way at this cruise: their corners are the nodes.
        let mut nodes: Vec<DVec3> = vec![from, to];
        // Each corner node's neighbours on its polygon, for the tangent test.
        let mut sides: Vec<Option<(glam::DVec2, glam::DVec2)>> = vec![None, None];
        if let Cruise::At(c) = cruise {
            nodes.push(DVec3::new(from.x, from.y, -c));
            nodes.push(DVec3::new(to.x, to.y, -c));
            sides.extend([None, None]);
        }
        // At a cruise altitude the prisms below it are climbed over, so only the taller ones turn it.
        let low = match cruise {
            Cruise::Between => h0.min(h1),
            Cruise::At(c) => c,
        };
        for x in self.prisms.iter().filter(|x| x.top > low) {
            let vs = &x.corners.vertices;
            for (k, v) in vs.iter().enumerate() {
                let h = match cruise {
                    Cruise::Between => {
                        let (a, b) = (v.distance(from.truncate()), v.distance(to.truncate()));
                        if a + b > 0.0 { h0 + (h1 - h0) * a / (a + b) } else { h0 }
                    }
                    Cruise::At(c) => c,
                };
                let p = DVec3::new(v.x, v.y, -h);
                if within(p) && self.inside(p).is_none() && self.clearance.ceiling.is_none_or(|c| h <= c + 1e-9) {
                    nodes.push(p);
                    sides.push(Some((vs[(k + vs.len() - 1) % vs.len()], vs[(k + 1) % vs.len()])));
                }
            }
        }
        let goal = 1usize;
        // A shortest path leaves a corner only along a line that does not cut into the corner's
        // own polygon there (a tangent): both of its neighbours lie on one side of the line.
        let tangent = |i: usize, j: usize| -> bool {
            let Some((prev, next)) = sides[i] else { return true };
            let (a, d) = (nodes[i].truncate(), (nodes[j] - nodes[i]).truncate());
            let (s0, s1) = (d.perp_dot(prev - a), d.perp_dot(next - a));
            s0 * s1 >= 0.0 || (s0 * s1).is_nan()
        };
        let visible = |i: usize, j: usize| -> bool {
            tangent(i, j) && tangent(j, i) && self.keeps_clear(nodes[i], nodes[j], i == 0)
        };
        let (path, _) = astar(
            &0usize,
            |&i| {
                let here = nodes[i];
                (1..nodes.len())
                    .filter(|&j| j != i && visible(i, j))
                    .map(|j| (j, cost(here.distance(nodes[j]))))
                    .collect::<Vec<_>>()
            },
            |&i| (nodes[i].distance(to) * 1e6).floor() as u64,
            |&i| i == goal,
        )?;
        let mut points: Vec<DVec3> = path.iter().map(|&i| nodes[i]).collect();
        simplify(&mut points);
        self.keep_right(&mut points);
        Some(Route { points })
    }

    /// Offsets the route to its right by half the lane (a miter at each corner), where that
    /// keeps the corner and both its legs clear: a leg flown one way and the same leg flown the
    /// other way are then a lane apart. The corners were found half a lane farther out, so a
    /// right turn comes back to the pad and a left turn goes out by a lane. NED: seen from above,
    /// x north and y east, the right of a heading (x, y) is (-y, x).
    fn keep_right(&self, points: &mut [DVec3]) {
        let half = 0.5 * self.clearance.lane;
        if half <= 0.0 {
            return;
        }
        let right = |a: DVec3, b: DVec3| {
            let u = (b - a).truncate().normalize_or_zero();
            glam::DVec2::new(-u.y, u.x)
        };
        let original: Vec<DVec3> = points.to_vec();
        for i in 1..points.len().saturating_sub(1) {
            let (a, c, b) = (points[i - 1], original[i], original[i + 1]);
            let (n_in, n_out) = (right(original[i - 1], c), right(c, b));
            let bend = 1.0 + n_in.dot(n_out);
            if n_in == glam::DVec2::ZERO || n_out == glam::DVec2::ZERO || bend < 0.2 {
                continue;
            }
            // The miter, at most two half lanes long.
            let mut miter = (n_in + n_out) * (half / bend);
            if miter.length() > 2.0 * half {
                miter = miter.normalize() * 2.0 * half;
            }
            let q = c + miter.extend(0.0);
            if self.inside(q).is_none() && self.clear(a, q) && self.clear(q, b) {
                points[i] = q;
            }
        }
    }
}

/// Where a search puts its corners.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Cruise {
    /// Between the start's and the goal's altitudes, by distance.
    Between,
    /// At this altitude, m, climbed to over the start and left over the goal.
    At(f64),
}

/// Drops corners that do not turn (within a millimetre of the line through their neighbours).
fn simplify(points: &mut Vec<DVec3>) {
    let mut i = 1;
    while i + 1 < points.len() {
        let (a, b, c) = (points[i - 1], points[i], points[i + 1]);
        let ac = c - a;
        let off = if ac.length_squared() > 0.0 { (b - a).cross(ac).length() / ac.length() } else { 0.0 };
        if off < 1e-3 || b.distance(a) < 1e-6 {
            points.remove(i);
        } else {
            i += 1;
        }
    }
}
