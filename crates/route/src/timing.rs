//! A route timed to its goal: a chain of tau-G segments through the route's corners whose last one meets the goal's time and velocity exactly.
//!
//! Each corner is turned as a curve: the route is left `d` before the corner and rejoined `d`
//! after it, both at the corner's speed along the legs, so the legs between turns are straight
//! (tau-G with the same coupling on every axis and end velocities along the chord moves along
//! the chord) and keep the route's clearance exactly; the turn itself is checked by the caller.
//! The chain is first made as fast as it can be within the limits (each piece's least duration,
//! at each corner's speed); then every interior piece is slowed by one factor λ ≤ 1 (its
//! velocities times λ, its duration over λ: the same path, time-dilated, so still within the
//! limits) and λ is chosen so that the whole chain takes exactly the time left.

use std::collections::HashMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use taug::{Trajectory, TrajectoryParams};

/// What a chain may ask of the vehicle: |v| ≤ v_max, the acceleration's demand ≤ a_max (upward
/// parts counted a_max / a_climb times, as the planner counts them), couplings in [k_min, k_max].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub v_max: f64,
    pub a_max: f64,
    pub a_climb: f64,
    pub k_min: f64,
    pub k_max: f64,
}

impl Limits {
    /// How much of a_max the acceleration `a` asks: its upward part (NED: a.z < 0) scaled by
    /// a_max / a_climb.
    pub fn demand(&self, a: DVec3) -> f64 {
        let up =
            if a.z < 0.0 && self.a_climb < self.a_max && self.a_climb > 0.0 { self.a_max / self.a_climb } else { 1.0 };
        DVec3::new(a.x, a.y, a.z * up).length()
    }
}

/// A state to be in at a time: position, velocity, NED.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Arrival {
    pub time: f64,
    pub p: DVec3,
    pub v: DVec3,
}

/// A route timed to its goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// The first node after the start: what the local problem plans to.
    pub node: Arrival,
    /// The fixed segments from that node to the goal.
    pub tail: Vec<Trajectory>,
}

/// Why a route cannot be timed to its goal.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ChainError {
    /// The time left is shorter than the least the chain needs, s.
    #[error("the route needs at least {least} s, {left} s are left")]
    TooLate { least: f64, left: f64 },
    /// No piece of the chain fits the limits (a degenerate route).
    #[error("no tau-G chain along this route fits the limits")]
    NoFit,
}

/// Turns are begun this far before a corner at the most, m.
const ROUND: f64 = 4.0;
/// A turn of less than this (rad) is flown straight through its corner (the route layer drops
/// corners that do not turn; any other is rounded: a corner crossed at the bisector's velocity
/// leaves an axis with no distance to go but speed to lose, which no tau-G segment flies).
const STRAIGHT: f64 = 1e-9;
/// The chain is made within these shares of v_max and a_max, so that the local problem's first
/// piece and a neighbour's dodge have room.
const SPEED_SHARE: f64 = 0.9;
const ACCEL_SHARE: f64 = 0.85;

/// One knot of the chain: where, and its velocity at full speed (λ = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Knot {
    p: DVec3,
    v: DVec3,
}

/// A fixed piece between two interior knots, at full speed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    duration: f64,
    k: f64,
}

/// The chain along `points` (the start, the corners, the goal) from `v0` at `t`, timed to `goal`.
/// `keeps_clear` says whether a turn keeps the clearance of what the route went round; a turn
/// that does not is begun nearer its corner, then flown through it at rest.
pub fn chain(
    points: &[DVec3],
    t: f64,
    v0: DVec3,
    goal: Arrival,
    s: &Limits,
    keeps_clear: impl Fn(&Trajectory) -> bool,
) -> Result<Chain, ChainError> {
    Memo::default().chain(points, t, v0, goal, s, keeps_clear)
}

/// The couplings already chosen for pieces of chains: a UAV that replans along one route times
/// the same pieces (every corner but the first, every leg but the first) again and again, and a
/// piece's coupling is a pure function of its ends, duration and limits, so what the memo gives is
/// what the search would (exact: same chains, same flights). Bounded: emptied when full.
#[derive(Debug, Clone, Default)]
pub struct Memo {
    couplings: HashMap<[u64; 18], Option<f64>>,
}

/// Entries a memo holds before it is emptied (about 200 bytes each).
const MEMO_ENTRIES: usize = 2048;

impl Memo {
    /// [`chain`], with the couplings this memo knows.
    pub fn chain(
        &mut self,
        points: &[DVec3],
        t: f64,
        v0: DVec3,
        goal: Arrival,
        s: &Limits,
        keeps_clear: impl Fn(&Trajectory) -> bool,
    ) -> Result<Chain, ChainError> {
        let mut timed = Timed::new(self, points, v0, goal.v, s, keeps_clear)?;
        let left = goal.time - t;
        // At the λ the time left asks, the end pieces may fit no coupling where they did at full
        // speed: stretched a little more, and λ found again, a few times.
        for _ in 0..8 {
            let least = timed.total(1.0);
            // NaN (no time at all) counts as too late.
            if least.is_nan() || least > left + 1e-9 {
                return Err(ChainError::TooLate { least, left });
            }
            let lambda = timed.solve(left);
            if let Ok(c) = timed.build(self, t, goal, lambda) {
                return Ok(c);
            }
            timed.first *= 1.1;
            timed.last *= 1.2;
        }
        Err(ChainError::NoFit)
    }

    /// How many couplings it holds.
    pub fn len(&self) -> usize {
        self.couplings.len()
    }

    pub fn is_empty(&self) -> bool {
        self.couplings.is_empty()
    }

    /// [`best_k`], remembered.
    fn best_k(&mut self, p0: DVec3, v0: DVec3, p1: DVec3, v1: DVec3, duration: f64, s: &Limits) -> Option<f64> {
        let mut key = [0u64; 18];
        let values = [p0, v0, p1, v1].into_iter().flat_map(|x| x.to_array());
        let limits = [duration, s.v_max, s.a_max, s.a_climb, s.k_min, s.k_max];
        for (slot, x) in key.iter_mut().zip(values.chain(limits)) {
            *slot = x.to_bits();
        }
        if let Some(&k) = self.couplings.get(&key) {
            return k;
        }
        let k = best_k(p0, v0, p1, v1, duration, s);
        if self.couplings.len() >= MEMO_ENTRIES {
            self.couplings.clear();
        }
        self.couplings.insert(key, k);
        k
    }
}

/// The least time the chain along `points` needs from `v0` to `v_goal`, s, every turn at its
/// widest; None when no chain fits.
pub fn least_time(points: &[DVec3], v0: DVec3, v_goal: DVec3, s: &Limits) -> Option<f64> {
    least_time_checked(points, v0, v_goal, s, |_| true)
}

/// [`least_time`] with the turns held to `keeps_clear`, as [`chain`] holds them.
pub fn least_time_checked(
    points: &[DVec3],
    v0: DVec3,
    v_goal: DVec3,
    s: &Limits,
    keeps_clear: impl Fn(&Trajectory) -> bool,
) -> Option<f64> {
    Timed::new(&mut Memo::default(), points, v0, v_goal, s, keeps_clear).ok().map(|x| x.total(1.0))
}

/// Where a turn leaves the route and rejoins it, at what speed along the legs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Turn {
    /// Where it begins, with its velocity, and where it ends, with its velocity.
    entry: Knot,
    exit: Knot,
    /// The turn's own piece (none for a corner flown straight through or at rest).
    piece: Option<Piece>,
}

/// The chain's knots and fixed pieces at full speed, and how its first and last pieces stretch.
struct Timed {
    start: DVec3,
    goal: DVec3,
    knots: Vec<Knot>,
    /// Between consecutive knots.
    pieces: Vec<Piece>,
    interior: f64,
    /// Stretch factors found for the first and the last piece.
    first: f64,
    last: f64,
    settings: Limits,
    v0: DVec3,
    v_goal: DVec3,
}

impl Timed {
    fn new(
        memo: &mut Memo,
        points: &[DVec3],
        v0: DVec3,
        v_goal: DVec3,
        s: &Limits,
        keeps_clear: impl Fn(&Trajectory) -> bool,
    ) -> Result<Timed, ChainError> {
        let n = points.len();
        if n < 3 {
            return Err(ChainError::NoFit);
        }
        let lim = Limits { v_max: s.v_max * SPEED_SHARE, a_max: s.a_max * ACCEL_SHARE, ..*s };
        let turns: Vec<Turn> = (1..n - 1).map(|i| turn(memo, points, i, &lim, &keeps_clear)).collect();
        // The legs between the turns: each accelerates to a cruise, cruises and slows to the next
        // turn's speed, as far as its length allows; the first from the start's speed along it,
        // the last to the goal's.
        let mut knots: Vec<Knot> = Vec::new();
        let mut pieces: Vec<Piece> = Vec::new();
        let push = |knots: &mut Vec<Knot>, pieces: &mut Vec<Piece>, k: Knot, piece: Option<Piece>| {
            if let Some(p) = piece {
                pieces.push(p);
            }
            knots.push(k);
        };
        for i in 0..turns.len() + 1 {
            let (a, a_fixed) = match i {
                0 => (Knot { p: points[0], v: v0 }, true),
                _ => (turns[i - 1].exit, false),
            };
            let b = match turns.get(i) {
                Some(t) => t.entry,
                None => Knot { p: points[n - 1], v: v_goal },
            };
            let cruise = leg_knots(a, b, &lim);
            // The pieces into each knot of the leg (the first and last pieces of the chain are
            // timed at λ: none here).
            let mut prev = if a_fixed { None } else { Some(a) };
            for k in cruise {
                let piece = match prev {
                    Some(from) => Some(fitted(memo, from, k, &lim).ok_or(ChainError::NoFit)?),
                    None => None,
                };
                push(&mut knots, &mut pieces, k, piece);
                prev = Some(k);
            }
            if let Some(t) = turns.get(i) {
                let into = match prev {
                    Some(from) => Some(fitted(memo, from, t.entry, &lim).ok_or(ChainError::NoFit)?),
                    None => None,
                };
                push(&mut knots, &mut pieces, t.entry, into);
                if t.exit != t.entry {
                    let piece = t.piece.ok_or(ChainError::NoFit)?;
                    push(&mut knots, &mut pieces, t.exit, Some(piece));
                }
            }
        }
        let interior = pieces.iter().map(|p| p.duration).sum();
        let mut timed = Timed {
            start: points[0],
            goal: points[n - 1],
            knots,
            pieces,
            interior,
            first: 1.0,
            last: 1.0,
            settings: lim,
            v0,
            v_goal,
        };
        // Stretch the first and last pieces until some coupling fits them at full speed.
        for end in [End::First, End::Last] {
            for _ in 0..16 {
                let (a, b) = timed.end_states(end, 1.0);
                let duration = timed.end_duration(end, 1.0);
                if memo.best_k(a.p, a.v, b.p, b.v, duration, &lim).is_some() {
                    break;
                }
                match end {
                    End::First => timed.first *= 1.2,
                    End::Last => timed.last *= 1.2,
                }
            }
        }
        Ok(timed)
    }

    /// The first or last piece's end states at λ.
    fn end_states(&self, end: End, lambda: f64) -> (Knot, Knot) {
        match end {
            End::First => {
                let n = self.knots[0];
                (Knot { p: self.start, v: self.v0 }, Knot { p: n.p, v: n.v * lambda })
            }
            End::Last => {
                let n = self.knots[self.knots.len() - 1];
                (Knot { p: n.p, v: n.v * lambda }, Knot { p: self.goal, v: self.v_goal })
            }
        }
    }

    /// The first or last piece's duration at λ: at the mean of its end speeds along it, long
    /// enough to change velocity at a fraction of a_max, stretched until some coupling fits it.
    fn end_duration(&self, end: End, lambda: f64) -> f64 {
        let (a, b) = self.end_states(end, lambda);
        let stretch = match end {
            End::First => self.first,
            End::Last => self.last,
        };
        stretch * mean_rule(a, b, &self.settings)
    }

    /// The chain's duration at λ, s: decreasing in λ.
    fn total(&self, lambda: f64) -> f64 {
        self.end_duration(End::First, lambda) + self.interior / lambda + self.end_duration(End::Last, lambda)
    }

    /// The λ in (0, 1] at which the chain takes `left` s (`left` at least `total(1)`).
    fn solve(&self, left: f64) -> f64 {
        let (mut lo, mut hi) = (1e-6f64, 1.0f64);
        if self.total(hi) >= left {
            return hi;
        }
        for _ in 0..100 {
            let mid = (lo * hi).sqrt();
            if self.total(mid) > left { lo = mid } else { hi = mid }
        }
        hi
    }

    fn build(&self, memo: &mut Memo, t: f64, goal: Arrival, lambda: f64) -> Result<Chain, ChainError> {
        let first = self.end_duration(End::First, lambda);
        let last = self.end_duration(End::Last, lambda);
        let n0 = self.knots[0];
        let node = Arrival { time: t + first, p: n0.p, v: n0.v * lambda };
        let mut tail = Vec::with_capacity(self.pieces.len() + 1);
        let mut at = node.time;
        for (i, piece) in self.pieces.iter().enumerate() {
            let (a, b) = (self.knots[i], self.knots[i + 1]);
            let duration = piece.duration / lambda;
            // Time-dilated from a fitted piece: the same ρ on every axis, so valid.
            tail.push(segment(at, duration, a.p, a.v * lambda, b.p, b.v * lambda, piece.k).ok_or(ChainError::NoFit)?);
            at += duration;
        }
        // The last piece ends exactly at the goal's time, whatever the rounding of the sums.
        let (a, b) = self.end_states(End::Last, lambda);
        let duration = goal.time - at;
        if duration.is_nan() || duration <= 0.5 * last {
            return Err(ChainError::NoFit);
        }
        let k = memo.best_k(a.p, a.v, b.p, b.v, duration, &self.settings).ok_or(ChainError::NoFit)?;
        tail.push(segment(at, duration, a.p, a.v, goal.p, goal.v, k).ok_or(ChainError::NoFit)?);
        Ok(Chain { node, tail })
    }
}

/// A piece's duration at the mean of its end speeds along its chord, and at least what changing
/// the velocity takes at 0.6 a_max.
fn mean_rule(a: Knot, b: Knot, s: &Limits) -> f64 {
    let chord = b.p - a.p;
    let l = chord.length();
    let u = chord / l.max(1e-12);
    let mean = 0.5 * (a.v.dot(u).max(0.0) + b.v.dot(u).max(0.0));
    let turn = (b.v - a.v).length() / (0.6 * s.a_max);
    // A piece with no speed along it at either end still takes a moment.
    let floor = if mean > 1e-6 { 0.0 } else { 0.2 };
    (l / mean.max(1e-9)).max(turn).max(floor)
}

/// A piece from `a` to `b`, at the mean rule's duration or, stretched 10 % at a time, the first
/// that some coupling fits within the limits.
fn fitted(memo: &mut Memo, a: Knot, b: Knot, s: &Limits) -> Option<Piece> {
    let mut duration = mean_rule(a, b, s);
    for _ in 0..40 {
        if let Some(k) = memo.best_k(a.p, a.v, b.p, b.v, duration, s) {
            return Some(Piece { duration, k });
        }
        duration *= 1.1;
    }
    None
}

/// The knots inside a leg from `a` to `b`: where it reaches its cruise (at an acceleration it can
/// hold) and where it leaves it, both at the cruise speed along the leg; none for a leg too
/// short to speed up between its ends.
fn leg_knots(a: Knot, b: Knot, s: &Limits) -> Vec<Knot> {
    let chord = b.p - a.p;
    let l = chord.length();
    if l < 1e-6 {
        return Vec::new();
    }
    let u = chord / l;
    let (sa, sb) = (a.v.dot(u).max(0.0), b.v.dot(u).max(0.0));
    let accel = CRUISE_ACCEL * s.a_max;
    // A little under the limit: a piece speeding up to it may overshoot a hair.
    let cruise = (accel * l + 0.5 * (sa * sa + sb * sb)).sqrt().min(0.97 * s.v_max);
    if cruise <= sa.max(sb) * 1.05 {
        return Vec::new();
    }
    let (up, down) = ((cruise * cruise - sa * sa) / (2.0 * accel), (cruise * cruise - sb * sb) / (2.0 * accel));
    let v = u * cruise;
    let k1 = Knot { p: a.p + u * up.min(l), v };
    let k2 = Knot { p: b.p - u * down.min(l), v };
    if l - up - down > 0.5 { vec![k1, k2] } else { vec![Knot { p: a.p + u * (l * up / (up + down)), v }] }
}

/// Legs speed up and slow down at this share of a_max (a tau-G piece's peak acceleration is above
/// its mean).
const CRUISE_ACCEL: f64 = 0.4;

/// How corner `i` of `points` is turned.
fn turn(memo: &mut Memo, points: &[DVec3], i: usize, lim: &Limits, keeps_clear: &impl Fn(&Trajectory) -> bool) -> Turn {
    let n = points.len();
    let (prev, c, next) = (points[i - 1], points[i], points[i + 1]);
    let (l_in, l_out) = (c.distance(prev), next.distance(c));
    let (u_in, u_out) = ((c - prev) / l_in.max(1e-12), (next - c) / l_out.max(1e-12));
    let angle = u_in.dot(u_out).clamp(-1.0, 1.0).acos();
    if angle < STRAIGHT {
        let k = Knot { p: c, v: (u_in + u_out).normalize_or(u_in) * lim.v_max };
        return Turn { entry: k, exit: k, piece: None };
    }
    // A corner's share of each leg: the first and last legs are split with the start and the
    // goal, the others between their two corners.
    let d_in = if i == 1 { 0.5 * l_in } else { 0.45 * l_in };
    let d_out = if i == n - 2 { 0.5 * l_out } else { 0.45 * l_out };
    let mut d = ROUND.min(d_in).min(d_out);
    // Begun at d, then nearer; at the last flown through the corner at rest.
    for _ in 0..3 {
        if d < 0.05 {
            break;
        }
        let (e, x) = (c - u_in * d, c + u_out * d);
        // The turn's lateral acceleration is about v² θ / d.
        let mut speed = (lim.a_max * d / angle).sqrt().min(0.97 * lim.v_max);
        for _ in 0..4 {
            let (entry, exit) = (Knot { p: e, v: u_in * speed }, Knot { p: x, v: u_out * speed });
            if let Some(piece) = fit(memo, entry, exit, lim)
                && segment(0.0, piece.duration, e, entry.v, x, exit.v, piece.k).is_some_and(|x| keeps_clear(&x))
            {
                return Turn { entry, exit, piece: Some(piece) };
            }
            speed *= 0.6;
        }
        d *= 0.5;
    }
    let rest = Knot { p: c, v: DVec3::ZERO };
    Turn { entry: rest, exit: rest, piece: None }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum End {
    First,
    Last,
}

/// One tau-G segment with the same coupling on every axis, if those ends allow it.
fn segment(t0: f64, duration: f64, p0: DVec3, v0: DVec3, p1: DVec3, v1: DVec3, k: f64) -> Option<Trajectory> {
    Trajectory::new(TrajectoryParams {
        t_start: t0,
        duration,
        p0: p0.to_array(),
        v0: v0.to_array(),
        p_goal: p1.to_array(),
        v_goal: v1.to_array(),
        k: [k; 3],
    })
    .ok()
}

/// The coupling among a few in [k_min, k_max] that keeps the segment within the limits with the
/// most room, if any does.
fn best_k(p0: DVec3, v0: DVec3, p1: DVec3, v1: DVec3, duration: f64, s: &Limits) -> Option<f64> {
    let mut best: Option<(f64, f64)> = None;
    for i in 0..=8 {
        let k = s.k_min + (s.k_max - s.k_min) * i as f64 / 8.0;
        let Some(x) = segment(0.0, duration, p0, v0, p1, v1, k) else { continue };
        // Each peak is refined only while it can still leave the coupling the most room: the
        // load that would win (within a hair, so that the exact tests below decide every tie).
        let within = best.map_or(1.0 + 1e-9, |(_, b)| b.min(1.0 + 1e-9)) * (1.0 + 1e-12);
        let Some(peak) = x.max_speed_within(within * s.v_max) else { continue };
        let speed = peak.speed / s.v_max;
        if speed > 1.0 + 1e-9 || best.is_some_and(|(_, b)| speed >= b) {
            continue;
        }
        let Some(accel) = x.max_acceleration_by_within(|a| s.demand(a), within * s.a_max) else { continue };
        let load = speed.max(accel.value / s.a_max);
        if load <= 1.0 + 1e-9 && best.is_none_or(|(_, b)| load < b) {
            best = Some((k, load));
        }
    }
    best.map(|(k, _)| k)
}

/// The least duration (on a grid 8 % apart) and its coupling for one piece within the limits.
/// Steps doubling along the grid find a duration that fits, then halving back between it and
/// the last that did not finds the least: a piece's needs fall as it is given longer, so what
/// fits is the grid's tail, and about 12 tries replace up to 60.
fn fit(memo: &mut Memo, a: Knot, b: Knot, s: &Limits) -> Option<Piece> {
    let l = a.p.distance(b.p);
    let lower = (l / s.v_max).max((b.v - a.v).length() / s.a_max).max(1e-3);
    let at = |j: i32| lower * 1.08f64.powi(j);
    let mut fits = |j: i32| memo.best_k(a.p, a.v, b.p, b.v, at(j), s).map(|k| Piece { duration: at(j), k });
    if let Some(p) = fits(0) {
        return Some(p);
    }
    let (mut bad, mut found) = (0, None);
    for j in [1, 2, 4, 8, 16, 32, 59] {
        if let Some(p) = fits(j) {
            found = Some((j, p));
            break;
        }
        bad = j;
    }
    let (mut good, mut piece) = found?;
    while good - bad > 1 {
        let mid = (bad + good) / 2;
        match fits(mid) {
            Some(p) => (good, piece) = (mid, p),
            None => bad = mid,
        }
    }
    Some(piece)
}
