//! Intruders: bodies that move through the mission without taking part in it (another operator's
//! drone, a UAV whose radio died). They follow a path, timed waypoints or a seeded random walk,
//! compiled here so that their state at any time is a pure function of the config.

use glam::DVec3;

use crate::path::Path;

/// Where and how fast an intruder is at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IntruderState {
    pub p: DVec3,
    pub v: DVec3,
}

/// How an intruder moves, compiled.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// Along a path like the leader's and the targets', held at its ends.
    Path(Path),
    /// Straight and at constant speed from one timed waypoint to the next; before the first and
    /// after the last it holds there.
    Waypoints(Vec<TimedPoint>),
    /// A random walk sampled every [`WALK_STEP`] s (positions), linear in between.
    Walk(Vec<DVec3>),
}

/// Where an intruder is at a given time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPoint {
    pub t: f64,
    pub p: DVec3,
}

/// The box a random walk stays in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: DVec3,
    pub max: DVec3,
}

/// The random walk's step, s.
pub const WALK_STEP: f64 = 0.1;

/// An intruder, compiled.
#[derive(Debug, Clone, PartialEq)]
pub struct Intruder {
    pub id: String,
    /// Its body's radius: a UAV must keep R_safe from its surface, m.
    pub radius: f64,
    pub motion: Motion,
}

impl Intruder {
    /// Its state at absolute time `t`.
    pub fn state(&self, t: f64) -> IntruderState {
        match &self.motion {
            // Unlike the leader's, an intruder's path is not extrapolated: it waits at its start
            // and stays at its end, as on waypoints (a speed-0 segment stops it smoothly).
            Motion::Path(p) => {
                let s = p.state(t.clamp(p.start_time(), p.end_time()));
                let moving = t > p.start_time() && t < p.end_time();
                IntruderState { p: s.p, v: if moving { s.v } else { DVec3::ZERO } }
            }
            Motion::Waypoints(w) => {
                let Some(first) = w.first() else { return IntruderState::default() };
                if t <= first.t {
                    return IntruderState { p: first.p, v: DVec3::ZERO };
                }
                for pair in w.windows(2) {
                    let (a, b) = (pair[0], pair[1]);
                    if t < b.t {
                        let v = (b.p - a.p) / (b.t - a.t);
                        return IntruderState { p: a.p + v * (t - a.t), v };
                    }
                }
                IntruderState { p: w[w.len() - 1].p, v: DVec3::ZERO }
            }
            Motion::Walk(points) => {
                let x = (t / WALK_STEP).max(0.0);
                let i = (x.floor() as usize).min(points.len().saturating_sub(2));
                let (Some(a), Some(b)) = (points.get(i), points.get(i + 1)) else {
                    return IntruderState { p: points.first().copied().unwrap_or_default(), v: DVec3::ZERO };
                };
                let f = (x - i as f64).min(1.0);
                IntruderState { p: *a + (*b - *a) * f, v: (*b - *a) / WALK_STEP }
            }
        }
    }
}

/// A seeded random walk in a box: constant speed, the heading turning by at most `turn_rate`
/// (rad/s) each step at random, bouncing off the box's sides; altitude constant. Sampled from
/// t = 0 to `until`.
pub fn random_walk(
    start: DVec3,
    heading: f64,
    Bounds { min, max }: Bounds,
    speed: f64,
    turn_rate: f64,
    seed: u64,
    until: f64,
) -> Vec<DVec3> {
    let mut rng = crate::rng::SplitMix::new(seed);
    let mut uniform = move || rng.uniform();
    let steps = (until / WALK_STEP).ceil().max(1.0) as usize + 1;
    let mut out = Vec::with_capacity(steps + 1);
    let (mut p, mut h) = (start, heading);
    out.push(p);
    for _ in 0..steps {
        h += (2.0 * uniform() - 1.0) * turn_rate * WALK_STEP;
        let mut next = p + DVec3::new(h.cos(), h.sin(), 0.0) * speed * WALK_STEP;
        if next.x < min.x || next.x > max.x {
            h = std::f64::consts::PI - h;
            next.x = p.x - (next.x - p.x);
        }
        if next.y < min.y || next.y > max.y {
            h = -h;
            next.y = p.y - (next.y - p.y);
        }
        p = next.clamp(min, max);
        out.push(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoints_are_flown_straight_and_held_at_the_ends() {
        let i = Intruder {
            id: "I".into(),
            radius: 0.5,
            motion: Motion::Waypoints(vec![
                TimedPoint { t: 2.0, p: DVec3::ZERO },
                TimedPoint { t: 4.0, p: DVec3::new(10.0, 0.0, 0.0) },
            ]),
        };
        assert_eq!(i.state(0.0), IntruderState { p: DVec3::ZERO, v: DVec3::ZERO });
        assert_eq!(i.state(3.0), IntruderState { p: DVec3::new(5.0, 0.0, 0.0), v: DVec3::new(5.0, 0.0, 0.0) });
        assert_eq!(i.state(9.0).p, DVec3::new(10.0, 0.0, 0.0));
    }

    #[test]
    fn a_random_walk_is_seeded_stays_in_its_box_and_keeps_its_speed() {
        let b = Bounds { min: DVec3::new(-10.0, -10.0, -25.0), max: DVec3::new(10.0, 10.0, -15.0) };
        let a = random_walk(DVec3::new(0.0, 0.0, -20.0), 0.3, b, 3.0, 1.0, 7, 60.0);
        assert_eq!(
            a,
            random_walk(DVec3::new(0.0, 0.0, -20.0), 0.3, b, 3.0, 1.0, 7, 60.0),
            "the same seed, the same walk"
        );
        assert_ne!(a, random_walk(DVec3::new(0.0, 0.0, -20.0), 0.3, b, 3.0, 1.0, 8, 60.0));
        for w in a.windows(2) {
            assert!(w[1].cmpge(b.min).all() && w[1].cmple(b.max).all(), "{:?}", w[1]);
            assert!(w[0].distance(w[1]) <= 3.0 * WALK_STEP + 1e-9);
        }
        let i = Intruder { id: "W".into(), radius: 0.3, motion: Motion::Walk(a) };
        assert!(i.state(12.34).v.length() <= 3.0 + 1e-9);
    }
}
