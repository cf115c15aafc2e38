//! Route searches on generated cities (25 and 100 blocks) and the chain's timing: `cargo bench -p route`.

use divan::Bencher;
use glam::DVec3;
use route::{Arrival, Clearance, Footprint, Limits, Map, Prism, chain};

fn main() {
    divan::main();
}

/// `n` x `n` blocks 22 to 34 m on a 45 m pitch, 25 to 70 m tall (a fixed pseudo-random draw).
fn city(n: usize) -> Map {
    let mut x = 0x2545F4914F6CDD1Du64;
    let mut draw = |lo: f64, hi: f64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut prisms = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let half = [draw(11.0, 17.0), draw(11.0, 17.0)];
            let center = [(i as f64 + 0.5) * 45.0, (j as f64 + 0.5) * 45.0];
            prisms.push(Prism { footprint: Footprint::Rect { center, half, yaw: 0.0 }, top: draw(25.0, 70.0) });
        }
    }
    Map::new(&prisms, Clearance { clearance: 1.6, pad: route::PAD, ceiling: None, lane: 3.2 })
}

/// Street point pairs across the city, at 10 to 21 m.
fn pairs(n: usize) -> Vec<(DVec3, DVec3)> {
    let side = n as f64 * 45.0;
    (0..16)
        .map(|k| {
            let a = DVec3::new(45.0 * (k % (n + 1)) as f64, side * ((k * 7 % 16) as f64 / 16.0), -12.0);
            let b = DVec3::new(side * ((k * 5 % 16) as f64 / 16.0), 45.0 * ((k * 3 + 2) % (n + 1)) as f64, -18.0);
            (a, b)
        })
        .collect()
}

#[divan::bench(args = [5, 10])]
fn search(bencher: Bencher, n: usize) {
    let map = city(n);
    let pairs = pairs(n);
    let mut k = 0;
    bencher.bench_local(|| {
        k = (k + 1) % pairs.len();
        let (a, b) = pairs[k];
        divan::black_box(map.route(a, b).ok())
    });
}

#[divan::bench(args = [5, 10])]
fn timing(bencher: Bencher, n: usize) {
    let map = city(n);
    let lim = Limits { v_max: 6.0, a_max: 3.0, a_climb: 2.1, k_min: 0.05, k_max: 0.40 };
    let routes: Vec<_> =
        pairs(n).into_iter().filter_map(|(a, b)| map.route(a, b).ok()).filter(|r| !r.is_direct()).collect();
    let mut k = 0;
    bencher.bench_local(|| {
        k = (k + 1) % routes.len();
        let r = &routes[k];
        let goal = Arrival { time: 400.0, p: *r.points.last().unwrap_or(&DVec3::ZERO), v: DVec3::ZERO };
        divan::black_box(chain(&r.points, 0.0, DVec3::ZERO, goal, &lim, |_| true).ok())
    });
}
