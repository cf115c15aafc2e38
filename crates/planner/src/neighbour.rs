//! What a plan keeps clear of besides solids: a neighbour's plan, or a sensed body predicted
//! ahead with its margin, and who a conflict is with.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::plan::Plan;

/// What a predicted conflict is with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Party {
    Neighbour(u32),
    Obstacle,
    /// A body the sensor sees that is no heard neighbour: an intruder, or a UAV whose plan is silent.
    Body,
}

/// How long past `Neighbour::until` a neighbour still counts, s: more than the coarsest interval
/// the conflict checks bound (`conflict::COARSE`, 1 s).
pub const UNTIL_GRACE: f64 = 1.5;

/// A neighbour's plan with its Laplacian weight l_ij.
#[derive(Debug, Clone, PartialEq)]
pub struct Neighbour {
    pub id: u32,
    /// Shared: the same heard plan goes into every tick's list.
    pub plan: Arc<Plan>,
    pub weight: f64,
    /// The plan's highest speed (what the separation between samples is certified with), m/s.
    pub speed: f64,
    /// Extra separation it is kept at: none for a neighbour's plan, a sensed body's radius and
    /// uncertainty for a body predicted ahead.
    pub inflation: Inflation,
    /// Conflicts with it after this time are its own to resolve, not this UAV's: a UAV with the
    /// right of way to park at its last goal leaves a larger id's conflicts there to it
    /// (`Core::neighbour_list`). Infinite for every other.
    pub until: f64,
}

impl Neighbour {
    pub fn new(id: u32, plan: Plan, weight: f64) -> Neighbour {
        let speed = plan.max_speed();
        Neighbour { id, plan: Arc::new(plan), weight, speed, inflation: Inflation::NONE, until: f64::INFINITY }
    }

    /// The separation that counts at `t`: the distance between centres less the inflation (and
    /// none once it no longer counts).
    #[inline]
    pub fn separation(&self, centres: f64, t: f64) -> f64 {
        if self.counts_at(t) { centres - self.inflation.at(t) } else { f64::INFINITY }
    }

    /// Whether a conflict with it at `t` is this UAV's: up to `until`, and a margin of
    /// `UNTIL_GRACE` beyond, so that no interval the checks bound between two samples (at most
    /// 1 s apart) straddles `until` with an infinite end.
    #[inline]
    pub fn counts_at(&self, t: f64) -> bool {
        t <= self.until + UNTIL_GRACE
    }

    /// Who this is in a conflict: a neighbour by id, or a sensed body.
    pub fn party(&self) -> Party {
        if self.inflation.is_body() { Party::Body } else { Party::Neighbour(self.id) }
    }
}

/// A margin added to a neighbour's separation: a sensed body's radius, growing with the age of
/// the sighting it is predicted from (MATH.md 11); or, for a heard plan older than the radio
/// usually delivers, how far its sender may have strayed from it since.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Inflation {
    /// A sensed body (no heard plan): conflicts with it are `Party::Body`.
    #[serde(default)]
    pub body: bool,
    pub radius: f64,
    /// m/s.
    pub growth: f64,
    /// When the body was seen, s.
    pub since: f64,
    /// The most the margin grows, m.
    pub cap: f64,
}

impl Inflation {
    pub const NONE: Inflation = Inflation { body: false, radius: 0.0, growth: 0.0, since: 0.0, cap: 0.0 };

    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        self.radius + (self.growth * (t - self.since).max(0.0)).min(self.cap)
    }

    pub fn is_body(&self) -> bool {
        self.body
    }
}

/// Laplacian edge weight of MATH.md section 4: nearer neighbours weigh more, 0 beyond R_c.
pub fn edge_weight(distance: f64, r_safe: f64, r_comm: f64) -> f64 {
    ((r_comm - distance) / (r_comm - r_safe)).clamp(0.0, 1.0)
}
