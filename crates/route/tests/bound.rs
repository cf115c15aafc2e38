//! The point-mass bound is a bound: no tau-G segment within the limits goes between two states faster than `bound::least_time` says.

use glam::DVec3;
use proptest::prelude::*;
use route::bound::{PointMass, least_time};
use taug::{Trajectory, TrajectoryParams};

const LIM: PointMass = PointMass { v_max: 6.0, a_max: 3.0, a_climb: 2.1 };

/// |a| with its upward part counted a_max / a_climb times (the planner's demand).
fn demand(a: DVec3) -> f64 {
    let up = if a.z < 0.0 { LIM.a_max / LIM.a_climb } else { 1.0 };
    DVec3::new(a.x, a.y, a.z * up).length()
}

fn vec3(r: f64) -> impl Strategy<Value = DVec3> {
    (-r..r, -r..r, -0.5 * r..0.5 * r).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, max_global_rejects: 200_000, ..ProptestConfig::default() })]

    /// The planner skips a later goal that a point mass with 10 % more on its limits cannot reach
    /// in time: sound only if every plan within the limits takes at least that long.
    #[test]
    fn no_segment_within_the_limits_beats_the_bound(
        d in vec3(40.0), v0 in vec3(4.0), v1 in vec3(4.0), pace in 1.0f64..6.0, k in 0.05f64..0.45,
    ) {
        // Paced near the limits, where the bound is tight enough to matter.
        let duration = (d.length() / pace).max(0.2);
        let Ok(seg) = Trajectory::new(TrajectoryParams {
            t_start: 0.0,
            duration,
            p0: [0.0, 0.0, -20.0],
            v0: v0.to_array(),
            p_goal: (DVec3::new(0.0, 0.0, -20.0) + d).to_array(),
            v_goal: v1.to_array(),
            k: [k; 3],
        }) else {
            return Ok(());
        };
        let (speed, accel) = (seg.max_speed().speed, seg.max_acceleration_by(demand).value);
        prop_assume!(speed <= LIM.v_max && accel <= LIM.a_max);
        let least = least_time(DVec3::new(0.0, 0.0, -20.0), v0, DVec3::new(0.0, 0.0, -20.0) + d, v1, &LIM);
        prop_assert!(least <= duration + 1e-6, "{least} s > {duration} s: {speed} m/s, {accel} m/s²");
    }
}
