//! Conflict detection (MATH.md sections 5 and 9): predicted PAZ violations over a look-ahead
//! window, certified between samples.
//!
//! Distances are sampled every `dt`. Between two samples a distance cannot fall faster than the
//! speeds allow: a distance between two plans is Lipschitz with the sum of their speed bounds,
//! a distance to a static point or to a convex solid with the plan's own. So on an interval of
//! length h with end values d0 and d1 the distance stays above `(d0 + d1 - w h) / 2`. Where that
//! bound falls below the threshold the interval is bisected (a few levels: to under 2 ms), so a
//! closest approach between samples is found, and elsewhere the samples alone certify.
//!
//! Before that, a coarse pass drops the neighbours that cannot come near (`relevant`): the same
//! bound on intervals of about a second, from a tenth of the samples, each interval whose bound
//! is below the threshold halved on the fine samples until its parts clear it or a fine
//! interval does not. An interval's bound is never above the bound of an interval inside it, so
//! a dropped neighbour could not have raised a conflict: the result is the one the full check
//! gives (`conflict_among`).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::neighbour::{Neighbour, Party};
use crate::obstacle::{Obstacles, Solid};
use crate::plan::Plan;

/// The first predicted violation of the protected zone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Conflict {
    pub with: Party,
    /// When it is predicted, absolute s.
    pub t: f64,
    /// A certified lower bound on the distance to that party around `t`, m.
    pub distance: f64,
}

/// The look-ahead window of a conflict check: from `t0`, `length` s, in steps of `dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub t0: f64,
    pub length: f64,
    pub dt: f64,
}

impl Window {
    fn times(&self) -> impl Iterator<Item = f64> + '_ {
        let n = self.steps();
        let step = self.length / n as f64;
        (0..=n).map(move |i| self.t0 + i as f64 * step)
    }

    fn steps(&self) -> usize {
        (self.length / self.dt).ceil().max(1.0) as usize
    }
}

/// Bisection depth below a sampling interval: 0.1 s / 2^6 < 2 ms.
const DEPTH: u32 = 6;

/// The smallest sampled distance so far, and when.
#[derive(Debug, Clone, Copy)]
struct Seen {
    d: f64,
    t: f64,
}

impl Seen {
    fn new() -> Seen {
        Seen { d: f64::INFINITY, t: f64::NAN }
    }
}

/// A certified lower bound on the smallest value over the interval from `a` to `b` (time, value)
/// of a function whose Lipschitz constant is `w`.
fn interval_bound(w: f64, a: (f64, f64), b: (f64, f64)) -> f64 {
    (0.5 * (a.1 + b.1 - w * (b.0 - a.0))).min(a.1).min(b.1)
}

/// A certified lower bound on the smallest value of `d` over the interval from `a` to `b`
/// (time, distance), given `d`'s Lipschitz constant `w`, refined by bisection while it is below
/// `r`. An interval is not refined when its bound is already above a distance sampled elsewhere
/// (`seen`): it cannot hold the minimum.
fn lower_bound(d: &dyn Fn(f64) -> f64, w: f64, a: (f64, f64), b: (f64, f64), r: f64, seen: &mut Seen) -> f64 {
    fn go(d: &dyn Fn(f64) -> f64, w: f64, a: (f64, f64), b: (f64, f64), r: f64, depth: u32, seen: &mut Seen) -> f64 {
        for (t, v) in [a, b] {
            if v < seen.d {
                *seen = Seen { d: v, t };
            }
        }
        let bound = interval_bound(w, a, b);
        if bound >= r || bound >= seen.d || depth == 0 {
            return bound;
        }
        let tm = 0.5 * (a.0 + b.0);
        let m = (tm, d(tm));
        go(d, w, a, m, r, depth - 1, seen).min(go(d, w, m, b, r, depth - 1, seen))
    }
    go(d, w, a, b, r, DEPTH, seen)
}

/// A certified lower bound on the plan's height above the ground (NED: -z) from `from` to `to`,
/// refined where it falls below `r` (`speed` bounds the plan's speed). Past the look-ahead
/// window only the ground is looked at: it does not move, and a plan that reaches it later may
/// not be replanned away in time (a tau-G axis that starts moving away from its goal keeps
/// moving away for a time that grows with the segment's duration).
pub fn ground_clearance(plan: &Plan, speed: f64, from: f64, to: f64, r: f64) -> f64 {
    if to.is_nan() || from.is_nan() || to <= from {
        return f64::INFINITY;
    }
    let n = (to - from).ceil().max(1.0) as usize;
    let step = (to - from) / n as f64;
    let height = |t: f64| -plan.state(t).p.z;
    let mut seen = Seen::new();
    let mut a = (from, height(from));
    let mut least = f64::INFINITY;
    for i in 1..=n {
        let tb = if i == n { to } else { from + i as f64 * step };
        let b = (tb, height(tb));
        least = least.min(lower_bound(&height, speed, a, b, r, &mut seen));
        a = b;
    }
    least
}

/// The cap on measured obstacle distances for a check against `r` with Lipschitz constant `w`:
/// far enough above `r` that an interval between two capped samples never needs refining.
fn cap(r: f64, w: f64, dt: f64) -> f64 {
    r + w * dt + 0.5
}

/// One party a plan is checked against: its distance to the plan in time, that distance at the
/// window's samples, and how fast the distance can change (its Lipschitz constant).
struct Track<'a> {
    party: Party,
    w: f64,
    samples: Vec<f64>,
    distance: Box<dyn Fn(f64) -> f64 + 'a>,
}

/// The tracks of every neighbour and, if any, of the obstacles (points, solids and the ground as
/// one distance), sampled at `times`. Obstacle distances are capped above `r` where they stop
/// mattering.
#[allow(clippy::too_many_arguments)]
fn tracks<'a>(
    plan: &'a Plan,
    own_speed: f64,
    neighbours: impl Iterator<Item = &'a Neighbour>,
    field: &'a Obstacles<'a>,
    times: &[f64],
    here: &[DVec3],
    r: f64,
    dt: f64,
) -> Vec<Track<'a>> {
    let mut out: Vec<Track<'a>> = neighbours
        .map(|nb| Track {
            party: nb.party(),
            w: own_speed + nb.speed + nb.inflation.growth,
            samples: times
                .iter()
                .zip(here)
                .map(|(&t, p)| nb.separation((nb.plan.state(t).p - *p).length(), t))
                .collect(),
            distance: Box::new(move |t| nb.separation((nb.plan.state(t).p - plan.state(t).p).length(), t)),
        })
        .collect();
    if !field.is_empty() {
        let far = cap(r, own_speed, dt);
        out.push(Track {
            party: Party::Obstacle,
            w: own_speed,
            samples: here.iter().map(|p| field.distance(*p, far)).collect(),
            distance: Box::new(move |t| field.distance(plan.state(t).p, far)),
        });
    }
    out
}

/// The seconds between the samples of the coarse pass.
const COARSE: f64 = 1.0;

/// Which of `neighbours` may come closer than `r` to `plan` over `window`, by index: those for
/// which some interval between two consecutive samples of the fine check has a certified bound
/// below `r`. A neighbour left out stays at least `r` away over the whole window, and no fine
/// interval of the conflict check against `r` could flag it.
pub fn relevant(plan: &Plan, own_speed: f64, neighbours: &[Neighbour], window: Window, r: f64) -> Vec<usize> {
    let times: Vec<f64> = window.times().collect();
    relevant_at(own_speed, neighbours, &times, |i| plan.state(times[i]).p, r, Refine::ToSamples)
}

/// How far `relevant_at` looks into an interval of the coarse pass whose bound is below `r`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Refine {
    /// Not at all: the neighbour is kept.
    No,
    /// Halving it on the fine samples until every part's bound is at least `r` (dropped) or a
    /// fine interval's is not (kept).
    ToSamples,
}

/// `relevant` at the fine sample `times`, with the own position at the i-th of them `here(i)`
/// (asked once at most per sample, and only where needed). First intervals of about `COARSE` s;
/// an interval's bound is never above the bound of an interval inside it (both are certified
/// from the same Lipschitz constant), so where a coarse one is at least `r` every fine one in it
/// is too.
fn relevant_at(
    own_speed: f64,
    neighbours: &[Neighbour],
    times: &[f64],
    here: impl Fn(usize) -> DVec3,
    r: f64,
    refine: Refine,
) -> Vec<usize> {
    let stride = match times {
        [a, b, ..] if b > a => ((COARSE / (b - a)).round() as usize).max(1),
        _ => 1,
    };
    // Every `stride`-th fine sample and the last.
    let last = times.len().saturating_sub(1);
    let idx: Vec<usize> = (0..last).step_by(stride).chain(std::iter::once(last)).collect();
    let mine: Vec<std::cell::OnceCell<DVec3>> = vec![std::cell::OnceCell::new(); times.len()];
    let own = |i: usize| *mine[i].get_or_init(|| here(i));
    (0..neighbours.len())
        .filter(|&n| {
            let nb = &neighbours[n];
            let w = own_speed + nb.speed + nb.inflation.growth;
            let d = |i: usize| (i, nb.separation((nb.plan.state(times[i]).p - own(i)).length(), times[i]));
            let pass = Pass { d: &d, times, w, r, refine };
            let mut before = d(idx[0]);
            before.1 < r
                || (1..idx.len()).any(|k| {
                    let now = d(idx[k]);
                    let found = pass.near(before, now);
                    before = now;
                    found
                })
        })
        .collect()
}

/// One neighbour's pass in `relevant_at`: its distance at the i-th fine sample (`d(i)` is
/// `(i, distance)`), the samples' times, the pair's Lipschitz constant and the threshold.
struct Pass<'a> {
    d: &'a dyn Fn(usize) -> (usize, f64),
    times: &'a [f64],
    w: f64,
    r: f64,
    refine: Refine,
}

impl Pass<'_> {
    /// Whether the interval between samples a and b (index, distance) may hold a fine interval
    /// whose bound is below r.
    fn near(&self, a: (usize, f64), b: (usize, f64)) -> bool {
        if interval_bound(self.w, (self.times[a.0], a.1), (self.times[b.0], b.1)) >= self.r {
            return false;
        }
        if self.refine == Refine::No || b.0 - a.0 <= 1 {
            return true;
        }
        let m = (self.d)((a.0 + b.0) / 2);
        self.near(a, m) || self.near(m, b)
    }
}

/// How long a neighbour is certified clear of a plan (`clear_until`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certified {
    /// Clear from the start until then (`NEG_INFINITY`: not even at the start).
    pub until: f64,
    /// When asking again is worth it: the end of the first interval that could not be
    /// certified (from earlier, the same plans most likely fail there again), or the start when
    /// the whole span was.
    pub retry: f64,
}

/// Until when, from `t0` and for at most `span` s, `nb` is certified to stay far enough from
/// `plan` that no check against `r` with samples at most `dt` apart finds a conflict with it: at
/// least `r + w dt / 2` away, `w` the pair's Lipschitz constant, by the bound of the coarse pass.
/// A fine interval's bound is then at least `r` wherever its ends are, on any grid, so leaving
/// `nb` out of such a check over a window inside `[t0, until]` changes nothing, and the answer
/// holds for as long as neither plan changes.
pub fn clear_until(plan: &Plan, own_speed: f64, nb: &Neighbour, t0: f64, span: f64, dt: f64, r: f64) -> Certified {
    let w = own_speed + nb.speed + nb.inflation.growth;
    // The bound is computed in floating point: a micrometre more than the margin covers it.
    let far = r + 0.5 * w * dt + 1e-6;
    let n = (span / COARSE).ceil().max(1.0) as usize;
    let step = span / n as f64;
    let d = |t: f64| nb.separation((nb.plan.state(t).p - plan.state(t).p).length(), t);
    let mut before = d(t0);
    if before < far {
        return Certified { until: f64::NEG_INFINITY, retry: t0 + step };
    }
    let mut until = t0;
    for k in 1..=n {
        let t = t0 + k as f64 * step;
        let now = d(t);
        // Only the interval's length matters; `before` is at least `far` already.
        if interval_bound(w, (0.0, before), (step, now)) < far {
            return Certified { until, retry: t };
        }
        (before, until) = (now, t);
    }
    Certified { until, retry: t0 }
}

/// The earliest predicted conflict of `plan` over `window` against neighbours' plans, obstacle
/// points and known solids closer than `r_safe`, certified between samples; `None` when there is
/// none. `own_speed` bounds the plan's speed (its exact maximum is best). The neighbours that
/// cannot come near are dropped first (`relevant`); the result is `conflict_among`'s.
pub fn first_conflict(
    plan: &Plan,
    own_speed: f64,
    neighbours: &[Neighbour],
    obstacles: &[DVec3],
    solids: &[Solid],
    window: Window,
    r_safe: f64,
) -> Option<Conflict> {
    check(plan, own_speed, neighbours, obstacles, solids, window, r_safe, true)
}

/// `first_conflict` without the coarse pass: every neighbour sampled at every step.
pub fn conflict_among(
    plan: &Plan,
    own_speed: f64,
    neighbours: &[Neighbour],
    obstacles: &[DVec3],
    solids: &[Solid],
    window: Window,
    r_safe: f64,
) -> Option<Conflict> {
    check(plan, own_speed, neighbours, obstacles, solids, window, r_safe, false)
}

#[allow(clippy::too_many_arguments)]
fn check(
    plan: &Plan,
    own_speed: f64,
    neighbours: &[Neighbour],
    obstacles: &[DVec3],
    solids: &[Solid],
    window: Window,
    r_safe: f64,
    prefilter: bool,
) -> Option<Conflict> {
    let times: Vec<f64> = window.times().collect();
    let field = Obstacles::new(obstacles, solids);
    let keep: Vec<usize> = if prefilter {
        relevant_at(own_speed, neighbours, &times, |i| plan.state(times[i]).p, r_safe, Refine::ToSamples)
    } else {
        (0..neighbours.len()).collect()
    };
    if keep.is_empty() && field.is_empty() {
        return None;
    }
    let here: Vec<DVec3> = times.iter().map(|&t| plan.state(t).p).collect();
    let kept = keep.iter().map(|&n| &neighbours[n]);
    let tracks = tracks(plan, own_speed, kept, &field, &times, &here, r_safe, window.dt);
    // Interval by interval in time order; at the first with a conflict, the closest party.
    for i in 0..times.len().saturating_sub(1) {
        let mut found: Option<Conflict> = None;
        for tr in &tracks {
            let mut seen = Seen::new();
            let (a, b) = ((times[i], tr.samples[i]), (times[i + 1], tr.samples[i + 1]));
            let bound = lower_bound(&tr.distance, tr.w, a, b, r_safe, &mut seen);
            if bound < r_safe && found.is_none_or(|c| bound < c.distance) {
                found = Some(Conflict { with: tr.party, t: seen.t, distance: bound });
            }
        }
        if found.is_some() {
            return found;
        }
    }
    None
}

/// How close a plan comes to the neighbours and to the obstacles over a window: certified lower
/// bounds, exact to about a centimetre where they are below the threshold they were refined to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// The smallest distance to a neighbour (∞ without neighbours), and to whom.
    pub neighbour: f64,
    /// The one it comes closest to: a neighbour by id, or a sensed body.
    pub closest: Option<Party>,
    /// The smallest distance to an obstacle point, a solid or the ground (∞ without any).
    pub obstacle: f64,
}

impl Clearance {
    pub fn min(&self) -> f64 {
        self.neighbour.min(self.obstacle)
    }
}

/// The certified clearance of `plan` over `window`, refined wherever it is below `r`. Below `r`
/// it is a certified lower bound; `r` or more says only "at least `r`": the neighbours that cannot
/// come within `r` are left out (`relevant`), so `closest` is one that can, if any.
pub fn clearance(
    plan: &Plan,
    own_speed: f64,
    neighbours: &[Neighbour],
    obstacles: &[DVec3],
    solids: &[Solid],
    window: Window,
    r: f64,
) -> Clearance {
    let times: Vec<f64> = window.times().collect();
    let field = Obstacles::new(obstacles, solids);
    let mut out = Clearance { neighbour: f64::INFINITY, closest: None, obstacle: f64::INFINITY };
    // Not refined: a neighbour whose coarse bound is below r reports its clearance (at least r).
    let keep = relevant_at(own_speed, neighbours, &times, |i| plan.state(times[i]).p, r, Refine::No);
    if keep.is_empty() && field.is_empty() {
        return out;
    }
    let here: Vec<DVec3> = times.iter().map(|&t| plan.state(t).p).collect();
    let kept = keep.iter().map(|&n| &neighbours[n]);
    for tr in tracks(plan, own_speed, kept, &field, &times, &here, r, window.dt) {
        let mut seen = Seen::new();
        let mut min = tr.samples.first().copied().unwrap_or(f64::INFINITY);
        for i in 0..times.len().saturating_sub(1) {
            let (a, b) = ((times[i], tr.samples[i]), (times[i + 1], tr.samples[i + 1]));
            min = min.min(lower_bound(&tr.distance, tr.w, a, b, r, &mut seen));
        }
        match tr.party {
            // Neighbours and bodies alike: each is kept apart like a neighbour's plan.
            Party::Neighbour(_) | Party::Body if min < out.neighbour => {
                out.neighbour = min;
                out.closest = Some(tr.party);
            }
            Party::Neighbour(_) | Party::Body => {}
            Party::Obstacle => out.obstacle = min,
        }
    }
    out
}
