//! The run's results as the paper measures them: the `metrics.json` schema.

use std::collections::BTreeMap;

use planner::{SolveReport, SolverKind};
use serde::{Deserialize, Serialize};

use crate::record::Recorder;
use crate::runner::RunOptions;
use crate::world::World;

/// One local problem: who solved it, its report, and its wall time (from the program's clock).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolveSample {
    pub uav: u32,
    pub report: SolveReport,
    pub wall_ms: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Messages {
    pub sent: u64,
    pub received: u64,
    pub out_of_range: u64,
    pub malformed: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Collisions {
    pub uav_uav: u32,
    pub uav_obstacle: u32,
}

/// Errors at one arrival time, over the UAVs that arrive then.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArrivalMetric {
    /// 1-based task number in the UAVs' task lists, and its kind.
    pub task: usize,
    pub kind: String,
    pub time_s: f64,
    pub uavs: Vec<u32>,
    pub mean_position_error_m: f64,
    pub max_position_error_m: f64,
    pub mean_velocity_error_mps: f64,
    pub max_velocity_error_mps: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FormationMetric {
    pub mean_position_error_m: f64,
    /// Divided by the formation's smallest slot spacing.
    pub mean_normalized_error: f64,
    pub samples: u64,
}

/// Eq. 19 over one leg of a tracking task (paper Fig. 12), summed over the UAVs that tracked it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LegCost {
    /// 1-based task number and 1-based leg of the path the task follows.
    pub task: usize,
    pub leg: usize,
    /// The leg's motion: straight, arc or hold.
    pub kind: String,
    pub t0_s: f64,
    pub t1_s: f64,
    pub uavs: usize,
    pub cost: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cost {
    /// Eq. 19 on the flown tracks (weights of the config), summed over UAVs.
    pub total: f64,
    /// The same while keeping formation slots (the tracking tasks), the length normalized by the slot's own
    /// path: the sum of `tracking_legs`.
    pub tracking: f64,
    pub tracking_legs: Vec<LegCost>,
    /// Mean cost of the local problems' chosen plans.
    pub mean_local: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolveTimes {
    pub count: u64,
    pub mean: f64,
    pub median: f64,
    pub p99: f64,
    pub max: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UavMetric {
    pub uav: u32,
    pub replans: u64,
    pub flown_length_m: f64,
    pub max_speed_mps: f64,
}

/// Everything the project reports about one run (the `metrics.json` file).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    pub planner: String,
    pub solver: String,
    pub uavs: usize,
    pub config: String,
    pub mode: String,
    pub seed: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub collisions: Collisions,
    pub min_separation_m: f64,
    /// When and between which UAVs the smallest separation happened.
    pub min_separation_at: (f64, u32, u32),
    pub min_obstacle_distance_m: f64,
    pub min_obstacle_at: (f64, u32, String),
    pub arrivals: Vec<ArrivalMetric>,
    pub formation: FormationMetric,
    pub replans_per_uav_mean: f64,
    pub unresolved_conflicts: u64,
    pub cost: Cost,
    pub local_solve_ms: SolveTimes,
    pub local_solve_evaluations_mean: f64,
    pub messages: Messages,
    pub per_uav: Vec<UavMetric>,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Median, p99 and max of wall times in ms.
pub fn solve_times(samples: &[SolveSample]) -> SolveTimes {
    let mut ms: Vec<f64> = samples.iter().map(|s| s.wall_ms).collect();
    ms.sort_by(f64::total_cmp);
    SolveTimes {
        count: ms.len() as u64,
        mean: if ms.is_empty() { 0.0 } else { ms.iter().sum::<f64>() / ms.len() as f64 },
        median: quantile(&ms, 0.5),
        p99: quantile(&ms, 0.99),
        max: ms.last().copied().unwrap_or(0.0),
    }
}

impl Metrics {
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        world: &World,
        rec: &Recorder,
        solves: &[SolveSample],
        replans: &[u64],
        messages: Messages,
        unresolved: u64,
        seed: u64,
        opts: RunOptions,
        wall_time_s: f64,
    ) -> Metrics {
        let m = world.mission();
        let n = world.len();
        let mut groups: BTreeMap<(usize, u64), Vec<&crate::record::Arrival>> = BTreeMap::new();
        for a in &rec.arrivals {
            groups.entry((a.task, (a.time * 1e6).round() as u64)).or_default().push(a);
        }
        let mut arrivals: Vec<ArrivalMetric> = groups
            .values()
            .map(|g| {
                let k = g.len() as f64;
                ArrivalMetric {
                    task: g[0].task + 1,
                    kind: g[0].kind.to_string(),
                    time_s: g[0].time,
                    uavs: g.iter().map(|a| a.uav).collect(),
                    mean_position_error_m: g.iter().map(|a| a.position_error).sum::<f64>() / k,
                    max_position_error_m: g.iter().map(|a| a.position_error).fold(0.0, f64::max),
                    mean_velocity_error_mps: g.iter().map(|a| a.velocity_error).sum::<f64>() / k,
                    max_velocity_error_mps: g.iter().map(|a| a.velocity_error).fold(0.0, f64::max),
                }
            })
            .collect();
        arrivals.sort_by(|a, b| a.time_s.total_cmp(&b.time_s).then(a.task.cmp(&b.task)));
        let fs = rec.formation_samples.max(1) as f64;
        let w = &m.config.planner.weights;
        let r2 = m.config.params.r_safe.powi(2);
        let sim = world.time().max(1e-9);
        let total: f64 = (0..n)
            .map(|i| {
                let u = &m.uavs[i];
                let mut chord = 0.0;
                let mut from = u.start;
                for t in &u.tasks {
                    if let scenario::Task::Waypoint { position, .. } = t {
                        chord += from.distance(*position);
                        from = *position;
                    }
                }
                let length = rec.flown_length[i] / chord.max(1.0);
                w.length * length
                    + w.neighbours * rec.conflict_integral[i] / (r2 * sim)
                    + w.obstacles * rec.obstacle_integral[i] / (r2 * sim)
                    + w.limits * rec.speed_excess[i] / sim
            })
            .sum();
        let mut legs: BTreeMap<(usize, usize), LegCost> = BTreeMap::new();
        for (i, per_leg) in rec.tracking.iter().enumerate() {
            for (&(task, leg), tr) in per_leg.iter().filter(|(_, tr)| tr.time > 0.0) {
                let c = w.length * tr.flown_length / tr.target_length.max(1.0)
                    + w.neighbours * tr.conflict_integral / (r2 * tr.time)
                    + w.obstacles * tr.obstacle_integral / (r2 * tr.time)
                    + w.limits * tr.speed_excess / tr.time;
                let entry = legs.entry((task, leg)).or_insert_with(|| {
                    let l = m.task_path(i, task).and_then(|p| p.legs().get(leg).copied());
                    LegCost {
                        task: task + 1,
                        leg: leg + 1,
                        kind: l.map_or("?", |l| l.kind).to_string(),
                        t0_s: l.map_or(f64::NAN, |l| l.t0),
                        t1_s: l.map_or(f64::NAN, |l| l.t1),
                        uavs: 0,
                        cost: 0.0,
                    }
                });
                entry.uavs += 1;
                entry.cost += c;
            }
        }
        let tracking_legs: Vec<LegCost> = legs.into_values().collect();
        // fold, not sum: an empty f64 sum is -0.0.
        let tracking = tracking_legs.iter().map(|l| l.cost).fold(0.0, |a, b| a + b);
        let feasible_costs: Vec<f64> = solves.iter().map(|s| s.report.cost).filter(|c| c.is_finite()).collect();
        let solver = match crate::setup::settings(m, opts.solver).solver {
            SolverKind::Sqp => "sqp",
            SolverKind::Pso => "pso",
        };
        Metrics {
            planner: "taug-drho".to_string(),
            solver: solver.to_string(),
            uavs: n,
            config: m.name().to_string(),
            mode: "in-process".to_string(),
            seed,
            sim_time_s: world.time(),
            wall_time_s,
            collisions: Collisions { uav_uav: rec.uav_uav_collisions, uav_obstacle: rec.uav_obstacle_collisions },
            min_separation_m: rec.min_separation,
            min_separation_at: rec.min_separation_at,
            min_obstacle_distance_m: rec.min_obstacle_distance,
            min_obstacle_at: rec.min_obstacle_at.clone(),
            arrivals,
            formation: FormationMetric {
                mean_position_error_m: rec.formation_error_sum / fs,
                mean_normalized_error: rec.formation_normalized_sum / fs,
                samples: rec.formation_samples,
            },
            replans_per_uav_mean: replans.iter().sum::<u64>() as f64 / n as f64,
            unresolved_conflicts: unresolved,
            cost: Cost {
                total,
                tracking,
                tracking_legs,
                mean_local: if feasible_costs.is_empty() {
                    0.0
                } else {
                    feasible_costs.iter().sum::<f64>() / feasible_costs.len() as f64
                },
            },
            local_solve_ms: solve_times(solves),
            local_solve_evaluations_mean: if solves.is_empty() {
                0.0
            } else {
                solves.iter().map(|s| f64::from(s.report.evaluations)).sum::<f64>() / solves.len() as f64
            },
            messages,
            per_uav: (0..n)
                .map(|i| UavMetric {
                    uav: m.uavs[i].id,
                    replans: replans[i],
                    flown_length_m: rec.flown_length[i],
                    max_speed_mps: rec.max_speed[i],
                })
                .collect(),
        }
    }
}
