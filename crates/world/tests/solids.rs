//! The planner's closed-form building distances agree with parry3d-f64's, outside and inside.

use brain::setup;
use glam::DVec3;
use scenario::Mission;

#[test]
fn closed_form_distances_match_parry() {
    let path = format!("{}/../../configs/urban.toml", env!("CARGO_MANIFEST_DIR"));
    let m = Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut seed: u64 = 42;
    let mut next = move |lo: f64, hi: f64| {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut inside = 0;
    for b in &m.buildings {
        let solid = setup::solid(b.spec());
        let [cx, cy] = b.spec().center();
        for _ in 0..2000 {
            let p = DVec3::new(cx + next(-30.0, 30.0), cy + next(-30.0, 30.0), next(-60.0, -0.5));
            let sd = solid.signed_distance(p);
            let n = b.nearest(p);
            if n.inside {
                inside += 1;
                assert!(sd <= 1e-9, "{} at {p:?}: parry says inside, closed form {sd}", b.id());
            } else {
                assert!((sd - n.distance).abs() < 1e-6, "{} at {p:?}: {sd} vs parry {}", b.id(), n.distance);
            }
        }
    }
    assert!(inside > 100, "the sample reaches inside the buildings too");
}
