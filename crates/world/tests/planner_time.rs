//! Every tick of either planner is timed, not only its solves: a clock that moves one
//! millisecond per reading shows which readings were taken.

use std::sync::atomic::{AtomicU64, Ordering};

use brain::Clock;
use planner::PlannerKind;
use scenario::Mission;
use world::{RunOptions, run};

/// One millisecond more at every CPU reading; the wall clock stands still.
#[derive(Default)]
struct Ticking(AtomicU64);

impl Clock for Ticking {
    fn now(&self) -> f64 {
        0.0
    }
    fn cpu(&self) -> f64 {
        (self.0.fetch_add(1, Ordering::SeqCst) + 1) as f64 * 1e-3
    }
}

#[test]
fn every_tick_of_both_planners_is_counted() {
    let path = format!("{}/../../configs/crossing.toml", env!("CARGO_MANIFEST_DIR"));
    let m = Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    for planner in [PlannerKind::TauG, PlannerKind::Dmpc] {
        let x = run(m.clone(), RunOptions::new(planner, 3), &Ticking::default(), &mut |_| {}).unwrap().metrics;
        let cpu = &x.planner_cpu;
        let ticks_per_uav = (x.sim_time_s * m.config.physics.sense_rate).round() as u64 + 1;
        assert_eq!(cpu.per_uav.len(), 3);
        for u in &cpu.per_uav {
            assert_eq!(u.ticks, ticks_per_uav, "{planner:?}: UAV {} ticked every instant", u.uav);
            assert!(u.tick_median_ms >= 1.0, "{planner:?}: a tick that solves nothing still costs");
            assert!((u.ms_per_sim_s - u.total_ms / x.sim_time_s).abs() < 1e-9);
        }
        assert_eq!(cpu.tick_ms.count, 3 * ticks_per_uav);
        let in_solves = x.local_solve_ms.total();
        assert!(cpu.total_ms > in_solves, "{planner:?}: ticks {} ms include the solves' {in_solves} ms", cpu.total_ms);
        assert!((cpu.total_ms - cpu.per_uav.iter().map(|u| u.total_ms).sum::<f64>()).abs() < 1e-6);
    }
}
