//! Conflict detection (MATH.md section 5): predicted PAZ violations over a look-ahead window.

use glam::DVec3;
use serde::Serialize;

use crate::obstacle::Solid;
use crate::plan::Plan;
use crate::problem::Neighbour;

/// What a predicted conflict is with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Party {
    Neighbour(u32),
    Obstacle,
}

/// The first predicted violation of the protected zone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Conflict {
    pub with: Party,
    /// When it is predicted, absolute s.
    pub t: f64,
    /// The smallest predicted distance to that party in the window, m.
    pub distance: f64,
}

/// The look-ahead window of a conflict check: from `t0`, `length` s, in steps of `dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub t0: f64,
    pub length: f64,
    pub dt: f64,
}

/// The earliest predicted conflict of `plan` over `window` against
/// neighbours' plans, obstacle points and known solids closer than `r_safe`; `None` when there is none.
pub fn first_conflict(
    plan: &Plan,
    neighbours: &[Neighbour],
    obstacles: &[DVec3],
    solids: &[Solid],
    window: Window,
    r_safe: f64,
) -> Option<Conflict> {
    let n = (window.length / window.dt).ceil().max(1.0) as usize;
    let step = window.length / n as f64;
    let t0 = window.t0;
    let r2 = r_safe * r_safe;
    for i in 0..=n {
        let t = t0 + i as f64 * step;
        let p = plan.state(t).p;
        let mut found: Option<Conflict> = None;
        for nb in neighbours {
            let d = (nb.plan.state(t).p - p).length();
            if d < r_safe && found.is_none_or(|c| d < c.distance) {
                found = Some(Conflict { with: Party::Neighbour(nb.id), t, distance: d });
            }
        }
        if let Some(c) = found {
            return Some(c);
        }
        if let Some(d2) = obstacles.iter().map(|o| (*o - p).length_squared()).find(|d2| *d2 < r2) {
            return Some(Conflict { with: Party::Obstacle, t, distance: d2.sqrt() });
        }
        if let Some(d) = solids.iter().map(|s| s.signed_distance(p)).find(|d| *d < r_safe) {
            return Some(Conflict { with: Party::Obstacle, t, distance: d });
        }
    }
    None
}
