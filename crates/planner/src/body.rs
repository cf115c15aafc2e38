//! Bodies the distance sensor sees that do not talk: intruders, and UAVs whose plans are not
//! heard. Each is predicted at constant velocity with a radius that grows with the prediction's
//! age (MATH.md 11), and planned around like a neighbour's plan with that margin.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use taug::{Trajectory, TrajectoryParams};

use crate::neighbour::{Inflation, Neighbour};
use crate::plan::Plan;

/// A body the sensor sees: its centre, its measured velocity and its radius.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodySeen {
    pub p: DVec3,
    pub v: DVec3,
    pub radius: f64,
}

/// How bodies are predicted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyModel {
    /// The predicted radius grows this fast with the sighting's age, m/s: how far the body may
    /// stray from constant velocity.
    pub growth: f64,
    /// A body out of sight is predicted for this long before it is forgotten, s.
    pub memory: f64,
    /// A body this close to where a heard neighbour's plan puts it is that neighbour, m: the
    /// tracking budget ([`tracking_budget`]) and the sensor's noise. One farther off is not where
    /// its plan says, so it is planned round as a body too.
    pub association: f64,
    /// A sighting this close to where an earlier one's motion brings it continues it, m.
    pub continuity: f64,
    /// The margin stops growing after this long, s: a body is seen again every sensing period,
    /// and a margin grown for the whole window would wall off everything near a parked one.
    pub horizon: f64,
}

impl Default for BodyModel {
    fn default() -> Self {
        BodyModel { growth: 0.5, memory: 2.0, association: tracking_budget(2.0 * 3.0), continuity: 1.0, horizon: 3.0 }
    }
}

/// How far a vehicle strays from its plan per m/s² of the acceleration step a new plan starts
/// with, and at least, m: Corke's quadrotor under its controller, in calm air and in wind
/// (`crates/world/tests/disturbance.rs` holds every segment it flies to this). One step from
/// trimmed flight: from a level rest, or with steps in a row, the rotors clip and the errors
/// stack (`crates/vehicle/tests/tracking.rs`).
pub const TRACKING_PER_STEP: f64 = 0.045;
pub const TRACKING_FLOOR: f64 = 0.02;

/// The farthest a vehicle is off its plan after an acceleration step of `step` m/s² (a new plan
/// within a_max starts at most 2 a_max from the one in force), m.
pub fn tracking_budget(step: f64) -> f64 {
    TRACKING_PER_STEP * step + TRACKING_FLOOR
}

/// A body's latest sighting and when it was.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sighting {
    t: f64,
    body: BodySeen,
}

/// The bodies a UAV knows of.
#[derive(Debug, Clone, Default)]
pub struct Bodies {
    seen: Vec<Sighting>,
}

impl Bodies {
    /// Takes the scan of `t`: a sighting replaces the one it continues (the nearest old one its
    /// motion could have brought there), old ones out of sight stay until `memory` passes.
    pub fn observe(&mut self, t: f64, scan: &[BodySeen], model: &BodyModel) {
        let mut kept: Vec<Sighting> = Vec::with_capacity(scan.len());
        let mut old = std::mem::take(&mut self.seen);
        for b in scan {
            let continues = old
                .iter()
                .enumerate()
                .map(|(i, o)| (i, (o.body.p + o.body.v * (t - o.t)).distance(b.p) - model.growth * (t - o.t)))
                .filter(|(_, d)| *d <= model.continuity + b.radius)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, _)) = continues {
                old.swap_remove(i);
            }
            kept.push(Sighting { t, body: *b });
        }
        kept.extend(old.into_iter().filter(|o| t - o.t <= model.memory));
        self.seen = kept;
    }

    pub fn len(&self) -> usize {
        self.seen.len()
    }

    pub fn is_empty(&self) -> bool {
        self.seen.is_empty()
    }

    /// The bodies to plan around at `t`: every one that is not a heard neighbour (whose plan is
    /// already there), as a constant-velocity plan with a growing margin. Their ids count down
    /// from `u32::MAX` (no UAV's), in sighting order. `last_heard` is where each neighbour was
    /// when last heard from (or empty): it only orders the search.
    pub fn moving_obstacles(
        &self,
        t: f64,
        neighbours: &[Neighbour],
        last_heard: &[DVec3],
        model: &BodyModel,
    ) -> Vec<Neighbour> {
        let mut out = Vec::new();
        if self.seen.is_empty() {
            return out;
        }
        // Where each heard plan puts its UAV now, each asked once and only if needed: a sighting
        // is nearly always the neighbour last heard nearest to it, so that one is asked first.
        let mut heard: Vec<Option<DVec3>> = vec![None; neighbours.len()];
        let mut is_near = |n: usize, here: DVec3| {
            heard[n].get_or_insert_with(|| neighbours[n].plan.state(t).p).distance(here) <= model.association
        };
        let hints = (last_heard.len() == neighbours.len()).then(|| Hints::new(last_heard));
        for (k, Sighting { t: ts, body: b }) in self.seen.iter().enumerate() {
            let here = b.p + b.v * (t - ts);
            let first = hints.as_ref().and_then(|h| h.nearest(here));
            let known = first.is_some_and(|n| is_near(n, here)) || (0..neighbours.len()).any(|n| is_near(n, here));
            if known {
                continue;
            }
            let Some(plan) = constant_velocity(*ts, b.p, b.v, 60.0) else { continue };
            out.push(Neighbour {
                id: u32::MAX - k as u32,
                plan: std::sync::Arc::new(plan),
                weight: 1.0,
                speed: b.v.length(),
                inflation: Inflation {
                    body: true,
                    radius: b.radius,
                    growth: model.growth,
                    since: *ts,
                    cap: model.growth * (model.horizon + (t - ts)),
                },
                until: f64::INFINITY,
            });
        }
        out
    }
}

/// Where the neighbours were last heard, sorted along x: the one nearest to a point is found by
/// looking outwards from the point's x until the x gap alone is farther than the best so far.
struct Hints<'a> {
    at: &'a [DVec3],
    /// Indices of the finite positions by increasing x.
    order: Vec<usize>,
}

impl<'a> Hints<'a> {
    fn new(at: &'a [DVec3]) -> Hints<'a> {
        let mut order: Vec<usize> = (0..at.len()).filter(|&n| at[n].is_finite()).collect();
        order.sort_by(|&a, &b| at[a].x.total_cmp(&at[b].x));
        Hints { at, order }
    }

    /// The index of a position nearest to `p` (None without any finite one, or for a `p` that is not).
    fn nearest(&self, p: DVec3) -> Option<usize> {
        if !p.is_finite() {
            return None;
        }
        let start = self.order.partition_point(|&n| self.at[n].x < p.x);
        let mut best: Option<(f64, usize)> = None;
        // One side of `p`'s x, outwards; false once the x gap alone is beyond the best.
        let mut visit = |n: usize| {
            let d = self.at[n].distance_squared(p);
            if best.is_some_and(|(b, _)| (self.at[n].x - p.x).powi(2) > b) {
                return false;
            }
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, n));
            }
            true
        };
        let _ = self.order[start..].iter().all(|&n| visit(n));
        let _ = self.order[..start].iter().rev().all(|&n| visit(n));
        best.map(|(_, n)| n)
    }
}

/// Uniform motion from `p` with velocity `v` from `t0` on, for `span` s, as a plan.
pub(crate) fn constant_velocity(t0: f64, p: DVec3, v: DVec3, span: f64) -> Option<Plan> {
    let end = p + v * span;
    let seg = Trajectory::new(TrajectoryParams {
        t_start: t0,
        duration: span,
        p0: p.to_array(),
        v0: v.to_array(),
        p_goal: end.to_array(),
        v_goal: v.to_array(),
        k: [0.3; 3],
    })
    .ok()?;
    Some(Plan::single(seg))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(x: f64, vx: f64) -> BodySeen {
        BodySeen { p: DVec3::new(x, 0.0, -20.0), v: DVec3::new(vx, 0.0, 0.0), radius: 0.5 }
    }

    #[test]
    fn a_body_out_of_sight_is_predicted_for_a_while_then_forgotten() {
        let m = BodyModel::default();
        let mut b = Bodies::default();
        b.observe(0.0, &[body(0.0, 2.0)], &m);
        b.observe(0.1, &[body(0.2, 2.0)], &m);
        assert_eq!(b.len(), 1, "the same body again");
        b.observe(1.0, &[], &m);
        let obs = b.moving_obstacles(1.0, &[], &[], &m);
        assert_eq!(obs.len(), 1);
        assert!((obs[0].plan.state(1.0).p.x - 2.0).abs() < 1e-9, "predicted at constant velocity");
        assert!((obs[0].inflation.at(1.0) - (0.5 + 0.9 * m.growth)).abs() < 1e-9, "its margin grew");
        b.observe(3.0, &[], &m);
        assert!(b.is_empty(), "forgotten after {} s", m.memory);
    }

    #[test]
    fn a_body_where_a_heard_neighbour_is_that_neighbour() {
        let m = BodyModel::default();
        let mut b = Bodies::default();
        b.observe(0.0, &[body(5.0, 0.0), body(20.0, 0.0)], &m);
        let nb =
            Neighbour::new(2, constant_velocity(0.0, DVec3::new(5.2, 0.0, -20.0), DVec3::ZERO, 60.0).unwrap(), 1.0);
        let obs = b.moving_obstacles(0.0, &[nb], &[], &m);
        assert_eq!(obs.len(), 1);
        assert_eq!(obs[0].plan.state(0.0).p.x, 20.0);
    }

    /// A neighbour sighted farther from its plan than any vehicle flying a plan within a_max strays
    /// (the tracking budget) is not on its plan: it is planned round as a body too.
    #[test]
    fn a_neighbour_off_its_plan_by_more_than_the_tracking_budget_is_a_body() {
        let m = BodyModel::default();
        assert!((m.association - (0.045 * 6.0 + 0.02)).abs() < 1e-12, "a step of 2 a_max at a_max = 3");
        let plan = |x: f64| {
            Neighbour::new(2, constant_velocity(0.0, DVec3::new(x, 0.0, -20.0), DVec3::ZERO, 60.0).unwrap(), 1.0)
        };
        for (off, is_body) in [(0.25, false), (0.35, true), (0.9, true)] {
            let mut b = Bodies::default();
            b.observe(0.0, &[body(5.0 + off, 0.0)], &m);
            let obs = b.moving_obstacles(0.0, &[plan(5.0)], &[], &m);
            assert_eq!(obs.len() == 1, is_body, "{off} m off its plan");
        }
    }

    #[test]
    fn where_the_neighbours_were_heard_orders_the_search_and_changes_nothing() {
        let m = BodyModel::default();
        let mut b = Bodies::default();
        let seen: Vec<BodySeen> = (0..12).map(|i| body(3.0 * i as f64, 0.5)).collect();
        b.observe(0.0, &seen, &m);
        // Every other sighting is a heard neighbour, some a little off where the body is.
        let nbs: Vec<Neighbour> = (0..12)
            .step_by(2)
            .map(|i| {
                let p = DVec3::new(3.0 * i as f64 + 0.02 * i as f64, 0.0, -20.0);
                Neighbour::new(i as u32, constant_velocity(0.0, p, DVec3::new(0.5, 0.0, 0.0), 60.0).unwrap(), 1.0)
            })
            .collect();
        let ids = |v: Vec<Neighbour>| v.iter().map(|n| (n.id, n.plan.state(2.0).p)).collect::<Vec<_>>();
        let plain = ids(b.moving_obstacles(1.0, &nbs, &[], &m));
        let right: Vec<DVec3> = nbs.iter().map(|n| n.plan.state(0.0).p).collect();
        let wrong: Vec<DVec3> = right.iter().rev().copied().collect();
        let lost = vec![DVec3::NAN; nbs.len()];
        assert_eq!(plain.len(), 6, "{plain:?}");
        for hints in [right, wrong, lost] {
            assert_eq!(ids(b.moving_obstacles(1.0, &nbs, &hints, &m)), plain);
        }
    }

    #[test]
    fn the_hint_is_a_nearest_last_heard_position() {
        let mut x = 7u64;
        let mut next = move || {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (x >> 11) as f64 / (1u64 << 53) as f64 * 80.0 - 40.0
        };
        let mut at: Vec<DVec3> = (0..90).map(|_| DVec3::new(next(), next(), next() * 0.1)).collect();
        at[5] = DVec3::NAN;
        at[9].x = at[4].x;
        let hints = Hints::new(&at);
        for _ in 0..500 {
            let p = DVec3::new(next() * 1.2, next() * 1.2, next() * 0.1);
            let n = hints.nearest(p).expect("finite points");
            let best = at.iter().filter(|q| q.is_finite()).map(|q| q.distance_squared(p)).fold(f64::INFINITY, f64::min);
            assert_eq!(at[n].distance_squared(p), best);
        }
        assert_eq!(hints.nearest(DVec3::NAN), None);
        assert_eq!(Hints::new(&[DVec3::NAN]).nearest(DVec3::ZERO), None);
    }
}
