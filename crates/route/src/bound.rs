//! Lower bounds on the time a point mass within speed and acceleration limits needs between two
//! states: what no plan can beat, so `check` refuses a deadline below them and the planner skips
//! a solve that cannot be feasible.

use glam::DVec3;

/// What a flight may ask of a point mass: |v| ≤ `v_max`, |a| ≤ `a_max`, and an upward (NED -z)
/// acceleration counted a_max / a_climb times its size (the planner's own limit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    pub v_max: f64,
    pub a_max: f64,
    pub a_climb: f64,
}

impl PointMass {
    /// The largest acceleration along the unit vector `e` within the limits (the support of the
    /// allowed set): a_max, or for an upward `e` a_max |(ex, ey, ez a_climb / a_max)|, the
    /// support of the ellipsoid |(ax, ay, az a_max / a_climb)| ≤ a_max.
    pub fn accel_along(&self, e: DVec3) -> f64 {
        if e.z < 0.0 && self.a_climb < self.a_max && self.a_climb > 0.0 {
            self.a_max * DVec3::new(e.x, e.y, e.z * (self.a_climb / self.a_max)).length()
        } else {
            self.a_max
        }
    }
}

/// A lower bound on the time a point mass within `lim` needs from (`p0`, `v0`) to (`p1`, `v1`).
///
/// Any such flight, projected on the line from p0 to p1, is a 1D flight over the distance with
/// the projected start and end speeds, |v| ≤ v_max and the accelerations the limits allow along
/// the line either way, so the 1D minimum time bounds it; and the velocity must change by
/// v1 - v0 at no more than the limits allow along it. The larger of the two is returned.
pub fn least_time(p0: DVec3, v0: DVec3, p1: DVec3, v1: DVec3, lim: &PointMass) -> f64 {
    let v_max = lim.v_max;
    let d = p1 - p0;
    let dist = d.length();
    let dv = (v1 - v0).length();
    let turn = if dv > 0.0 { dv / lim.accel_along((v1 - v0) / dv) } else { 0.0 };
    if dist <= 1e-12 {
        return turn;
    }
    let e = d / dist;
    let (s0, s1) = (v0.dot(e).clamp(-v_max, v_max), v1.dot(e).clamp(-v_max, v_max));
    turn.max(least_time_1d(dist, s0, s1, v_max, lim.accel_along(e), lim.accel_along(-e)))
}

/// A lower bound on the time a point mass within `lim` needs along a route of `length` m from
/// `p0` at `v0` (the route's first leg heading `first`, a unit vector) to `p1` at `v1` (its last
/// leg heading `last`): the straight line's bound, and a 1D flight over the route's length with
/// the end speeds along its first and last legs (turns only add to it).
pub fn least_time_along(
    length: f64,
    (p0, v0, first): (DVec3, DVec3, DVec3),
    (p1, v1, last): (DVec3, DVec3, DVec3),
    lim: &PointMass,
) -> f64 {
    let straight = least_time(p0, v0, p1, v1, lim);
    let v = lim.v_max;
    let (s0, s1) = (v0.dot(first).clamp(-v, v), v1.dot(last).clamp(-v, v));
    // Level legs: a_max either way.
    straight.max(least_time_1d(length, s0, s1, v, lim.a_max, lim.a_max))
}

/// The minimum time of a 1D flight over `d` ≥ 0 from speed `s0` to `s1` with |v| ≤ `v` and the
/// acceleration within [-`down`, `up`].
fn least_time_1d(d: f64, s0: f64, s1: f64, v: f64, up: f64, down: f64) -> f64 {
    let t_min = if s1 >= s0 { (s1 - s0) / up } else { (s0 - s1) / down };
    // The farthest a flight of duration T can go: speed min(s0 + up t, v, s1 + down (T - t)), and
    // the nearest: max(s0 - down t, -v, s1 - up (T - t)). The first grows with T and the second
    // shrinks, so the least T is where d enters their range, found by bisection.
    let farthest = |t: f64| {
        let kinks = [(v - s0) / up, t - (v - s1) / down, (s1 - s0 + down * t) / (up + down)];
        integrate(|x| (s0 + up * x).min(v).min(s1 + down * (t - x)), t, kinks)
    };
    let nearest = |t: f64| {
        let kinks = [(s0 + v) / down, t - (s1 + v) / up, (s0 - s1 + up * t) / (up + down)];
        integrate(|x| (s0 - down * x).max(-v).max(s1 - up * (t - x)), t, kinks)
    };
    let reaches = |t: f64| farthest(t) >= d && nearest(t) <= d;
    if reaches(t_min) {
        return t_min;
    }
    let (mut lo, mut hi) = (t_min, t_min.max(1.0));
    while !reaches(hi) {
        lo = hi;
        hi *= 2.0;
        if hi > 1e7 {
            return f64::INFINITY;
        }
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if reaches(mid) { hi = mid } else { lo = mid }
    }
    hi
}

/// ∫₀ᵀ f, exact for f the smallest (or largest) of three lines: between the points where two of
/// them cross (`kinks`) f is one line, so the trapezoids there are exact.
fn integrate(f: impl Fn(f64) -> f64, t: f64, kinks: [f64; 3]) -> f64 {
    let mut at = [0.0, t, 0.0, 0.0, 0.0];
    for (slot, k) in at[2..].iter_mut().zip(kinks) {
        *slot = if k > 0.0 && k < t { k } else { 0.0 };
    }
    at.sort_by(f64::total_cmp);
    at.windows(2).map(|w| 0.5 * (f(w[0]) + f(w[1])) * (w[1] - w[0])).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: PointMass = PointMass { v_max: 6.0, a_max: 3.0, a_climb: 3.0 };

    #[test]
    fn rest_to_rest_is_accelerate_cruise_brake() {
        // 60 m at 6 m/s and 3 m/s²: 2 s up, 8 s cruising, 2 s down.
        let t = least_time(DVec3::ZERO, DVec3::ZERO, DVec3::new(60.0, 0.0, 0.0), DVec3::ZERO, &LIM);
        assert!((t - 12.0).abs() < 1e-3, "{t}");
        // Too short to cruise: 6 m up and down at 3 m/s² is 2 sqrt(6 / 3) s.
        let t = least_time(DVec3::ZERO, DVec3::ZERO, DVec3::new(6.0, 0.0, 0.0), DVec3::ZERO, &LIM);
        assert!((t - 2.0 * 2f64.sqrt()).abs() < 1e-3, "{t}");
    }

    #[test]
    fn moving_ends_and_turns_count() {
        // Already at speed: 60 m at 6 m/s is 10 s.
        let v = DVec3::new(6.0, 0.0, 0.0);
        let t = least_time(DVec3::ZERO, v, DVec3::new(60.0, 0.0, 0.0), v, &LIM);
        assert!((t - 10.0).abs() < 1e-3, "{t}");
        // Reversing 6 m/s takes 4 s at 3 m/s² wherever the goal is.
        let t = least_time(DVec3::ZERO, v, DVec3::ZERO, -v, &LIM);
        assert!(t >= 4.0 - 1e-9, "{t}");
        // Heading the wrong way first: it must stop (2 s, 6 m back) before it can come.
        let t = least_time(DVec3::ZERO, -v, DVec3::new(10.0, 0.0, 0.0), DVec3::ZERO, &LIM);
        assert!(t > 2.0 + 10.0 / 6.0, "{t}");
        // Too fast to stop in time: 6 m/s needs 6 m to brake, the goal is 3 m away at rest.
        let t = least_time(DVec3::ZERO, v, DVec3::new(3.0, 0.0, 0.0), DVec3::ZERO, &LIM);
        assert!(t > 2.0, "{t}");
    }

    #[test]
    fn climbs_and_the_brake_of_descents_get_the_climb_limit() {
        let lim = PointMass { a_climb: 2.0, ..LIM };
        // 12 m up at rest both ends: up at 2 m/s² to the peak v, braked at 3: v²/4 + v²/6 = 12,
        // in v / 2 + v / 3 s.
        let peak = (12.0f64 / (1.0 / 4.0 + 1.0 / 6.0)).sqrt();
        let up = DVec3::new(0.0, 0.0, -12.0);
        let t = least_time(DVec3::ZERO, DVec3::ZERO, up, DVec3::ZERO, &lim);
        assert!((t - peak * 5.0 / 6.0).abs() < 1e-6, "{t}");
        // Down: the same two phases the other way round.
        let t = least_time(up, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, &lim);
        assert!((t - peak * 5.0 / 6.0).abs() < 1e-6, "{t}");
        // Level legs and a_climb = a_max are as before; a climb is never quicker than that.
        let level = DVec3::new(12.0, 0.0, 0.0);
        assert_eq!(
            least_time(DVec3::ZERO, DVec3::ZERO, level, DVec3::ZERO, &lim),
            least_time(DVec3::ZERO, DVec3::ZERO, level, DVec3::ZERO, &LIM)
        );
        assert!(least_time(DVec3::ZERO, DVec3::ZERO, up, DVec3::ZERO, &LIM) < t);
        // Turning to a climb at 4 m/s: 2 s at 2 m/s².
        let t = least_time(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, DVec3::new(0.0, 0.0, -4.0), &lim);
        assert!((t - 2.0).abs() < 1e-9, "{t}");
    }
}
