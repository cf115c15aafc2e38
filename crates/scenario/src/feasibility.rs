//! The least time a leg of a mission can take within the vehicle's limits: a lower bound that no
//! planner can beat, so a deadline below it is an error in the config, not a planning failure.

use glam::DVec3;

/// A lower bound on the time a point mass with |v| ≤ `v_max` and |a| ≤ `a_max` needs from
/// (`p0`, `v0`) to (`p1`, `v1`).
///
/// Any such flight, projected on the line from p0 to p1, is a 1D flight over the distance with
/// the projected start and end speeds and the same limits, so the 1D minimum time bounds it; and
/// the velocity must change by |v1 - v0| at no more than a_max. The larger of the two is returned.
pub fn least_time(p0: DVec3, v0: DVec3, p1: DVec3, v1: DVec3, v_max: f64, a_max: f64) -> f64 {
    let d = p1 - p0;
    let dist = d.length();
    let turn = (v1 - v0).length() / a_max;
    if dist <= 1e-12 {
        return turn;
    }
    let e = d / dist;
    let (s0, s1) = (v0.dot(e).clamp(-v_max, v_max), v1.dot(e).clamp(-v_max, v_max));
    turn.max(least_time_1d(dist, s0, s1, v_max, a_max))
}

/// The minimum time of a 1D flight over `d` ≥ 0 from speed `s0` to `s1` with |v| ≤ `v`, |a| ≤ `a`.
fn least_time_1d(d: f64, s0: f64, s1: f64, v: f64, a: f64) -> f64 {
    let t_min = (s1 - s0).abs() / a;
    // The farthest a flight of duration T can go: speed min(s0 + a t, v, s1 + a (T - t)), and the
    // nearest: max(s0 - a t, -v, s1 - a (T - t)). The first grows with T and the second shrinks,
    // so the least T is where d enters their range, found by bisection.
    let farthest = |t: f64| {
        let kinks = [(v - s0) / a, t - (v - s1) / a, (s1 - s0 + a * t) / (2.0 * a)];
        integrate(|x| (s0 + a * x).min(v).min(s1 + a * (t - x)), t, kinks)
    };
    let nearest = |t: f64| {
        let kinks = [(s0 + v) / a, t - (s1 + v) / a, (s0 - s1 + a * t) / (2.0 * a)];
        integrate(|x| (s0 - a * x).max(-v).max(s1 - a * (t - x)), t, kinks)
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

    #[test]
    fn rest_to_rest_is_accelerate_cruise_brake() {
        // 60 m at 6 m/s and 3 m/s²: 2 s up, 8 s cruising, 2 s down.
        let t = least_time(DVec3::ZERO, DVec3::ZERO, DVec3::new(60.0, 0.0, 0.0), DVec3::ZERO, 6.0, 3.0);
        assert!((t - 12.0).abs() < 1e-3, "{t}");
        // Too short to cruise: 6 m up and down at 3 m/s² is 2 sqrt(6 / 3) s.
        let t = least_time(DVec3::ZERO, DVec3::ZERO, DVec3::new(6.0, 0.0, 0.0), DVec3::ZERO, 6.0, 3.0);
        assert!((t - 2.0 * 2f64.sqrt()).abs() < 1e-3, "{t}");
    }

    #[test]
    fn moving_ends_and_turns_count() {
        // Already at speed: 60 m at 6 m/s is 10 s.
        let v = DVec3::new(6.0, 0.0, 0.0);
        let t = least_time(DVec3::ZERO, v, DVec3::new(60.0, 0.0, 0.0), v, 6.0, 3.0);
        assert!((t - 10.0).abs() < 1e-3, "{t}");
        // Reversing 6 m/s takes 4 s at 3 m/s² wherever the goal is.
        let t = least_time(DVec3::ZERO, v, DVec3::ZERO, -v, 6.0, 3.0);
        assert!(t >= 4.0 - 1e-9, "{t}");
        // Heading the wrong way first: it must stop (2 s, 6 m back) before it can come.
        let t = least_time(DVec3::ZERO, -v, DVec3::new(10.0, 0.0, 0.0), DVec3::ZERO, 6.0, 3.0);
        assert!(t > 2.0 + 10.0 / 6.0, "{t}");
        // Too fast to stop in time: 6 m/s needs 6 m to brake, the goal is 3 m away at rest.
        let t = least_time(DVec3::ZERO, v, DVec3::new(3.0, 0.0, 0.0), DVec3::ZERO, 6.0, 3.0);
        assert!(t > 2.0, "{t}");
    }
}
