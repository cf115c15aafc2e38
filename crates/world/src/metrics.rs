//! The run's results as the paper measures them, from the world's ground truth and the planners' tallies.

use std::collections::BTreeMap;

use brain::{Messages, Outcome, SolveSample};
use planner::{PlannerKind, Unmet, UnmetReason, Violation};
use results::{
    ARRIVAL_TOLERANCE_M, ARRIVAL_TOLERANCE_MPS, ArrivalMetric, ClockMode, Collisions, Cost, FailedAgent,
    FormationMetric, Infeasible, LegCost, LocalSolve, Metrics, MissReason, MissedArrival, Optimizer, PlannerCpu,
    RunMode, RunSetup, SCHEMA_VERSION, SolveTimes, Transport, UavCpu, UavMetric, UnresolvedConflict,
};

use crate::record::{Arrival, Recorder};
use crate::run::RunOptions;
use crate::world::World;

/// What the planners reported over the run: every solve, the replans per UAV, the conflicts they
/// could not resolve, the goals they could not meet, the counters.
#[derive(Debug, Clone, Default)]
pub(crate) struct Tally {
    pub solves: Vec<SolveSample>,
    pub replans: Vec<u64>,
    pub messages: Messages,
    pub delay_check: planner::DelayCheck,
    pub unresolved: Vec<UnresolvedConflict>,
    /// By UAV index, in time order.
    pub unmet: Vec<Vec<Unmet>>,
    /// Agents that died, in the order they did.
    pub failed: Vec<FailedAgent>,
    /// Each UAV's tick times, ms, by UAV index.
    pub ticks: Vec<Vec<f64>>,
    /// Local problems as posed, when recorded.
    pub problems: Vec<planner::RecordedProblem>,
}

impl Tally {
    pub fn new(uavs: usize) -> Tally {
        Tally {
            replans: vec![0; uavs],
            unmet: vec![Vec::new(); uavs],
            ticks: vec![Vec::new(); uavs],
            ..Tally::default()
        }
    }

    /// One step of UAV `i` (id `uav`).
    pub fn add(&mut self, i: usize, uav: u32, outcome: Outcome) {
        self.replans[i] += outcome.solves.len() as u64;
        self.ticks[i].push(outcome.tick_ms);
        self.problems.extend(outcome.problems);
        self.solves.extend(outcome.solves);
        self.unresolved.extend(outcome.unresolved.iter().map(|u| UnresolvedConflict {
            t_s: u.t,
            uav,
            with: u.conflict.with,
            predicted_at_s: u.conflict.t,
            distance_m: u.conflict.distance,
        }));
        self.unmet[i].extend(outcome.unmet);
        self.messages += outcome.messages;
        self.delay_check += outcome.delay_check;
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The planners' time per tick and per UAV over `sim_s` simulated seconds.
fn planner_cpu(ticks: &[Vec<f64>], ids: &[u32], sim_s: f64) -> PlannerCpu {
    let per_sim = |ms: f64| if sim_s > 0.0 { ms / sim_s } else { 0.0 };
    let per_uav: Vec<UavCpu> = ticks
        .iter()
        .zip(ids)
        .map(|(t, &uav)| {
            let mut sorted = t.clone();
            sorted.sort_by(f64::total_cmp);
            let total_ms = t.iter().sum::<f64>();
            UavCpu {
                uav,
                ticks: t.len() as u64,
                total_ms,
                ms_per_sim_s: per_sim(total_ms),
                tick_median_ms: quantile(&sorted, 0.5),
                tick_p99_ms: quantile(&sorted, 0.99),
            }
        })
        .collect();
    let total_ms = per_uav.iter().map(|u| u.total_ms).sum::<f64>();
    let all: Vec<f64> = ticks.iter().flatten().copied().collect();
    PlannerCpu {
        total_ms,
        ms_per_sim_s: if per_uav.is_empty() { 0.0 } else { per_sim(total_ms) / per_uav.len() as f64 },
        tick_ms: times(all),
        per_uav,
    }
}

/// Count, mean, median, p99 and max of times in ms.
fn times(mut ms: Vec<f64>) -> SolveTimes {
    ms.sort_by(f64::total_cmp);
    SolveTimes {
        count: ms.len() as u64,
        mean: if ms.is_empty() { 0.0 } else { ms.iter().sum::<f64>() / ms.len() as f64 },
        median: quantile(&ms, 0.5),
        p99: quantile(&ms, 0.99),
        max: ms.last().copied().unwrap_or(0.0),
    }
}

/// Median, p99 and max of wall times in ms.
pub fn solve_times(samples: &[SolveSample]) -> SolveTimes {
    times(samples.iter().map(|s| s.wall_ms).collect())
}

/// The metrics of a run flown with `opts` and `seed` in `mode`.
pub(crate) fn build(
    world: &World,
    rec: &Recorder,
    tally: &Tally,
    opts: &RunOptions,
    seed: u64,
    mode: RunMode,
    wall_time_s: f64,
) -> Metrics {
    let m = world.mission();
    let solves = &tally.solves;
    let n = world.len();
    let ids: Vec<u32> = m.uavs[..n].iter().map(|u| u.id).collect();
    let mut groups: BTreeMap<(usize, u64), Vec<&Arrival>> = BTreeMap::new();
    for a in &rec.arrivals {
        groups.entry((a.task, (a.time * 1e6).round() as u64)).or_default().push(a);
    }
    let mut arrivals: Vec<ArrivalMetric> = groups
        .values()
        .map(|g| {
            let k = g.len() as f64;
            ArrivalMetric {
                task: g[0].task + 1,
                kind: g[0].kind,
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
    // An arrival outside the tolerance is missed: why is its agent's failure before it, else the
    // planner's last word on that task before it, else the vehicle's tracking.
    let missed_arrivals: Vec<MissedArrival> = rec
        .arrivals
        .iter()
        .filter(|a| a.position_error > ARRIVAL_TOLERANCE_M || a.velocity_error > ARRIVAL_TOLERANCE_MPS)
        .map(|a| {
            let i = m.uavs.iter().position(|u| u.id == a.uav).unwrap_or(0);
            // A UAV that was stuck on the task is reported so, whatever it said after.
            let said = tally.unmet.get(i).and_then(|u| {
                let before = || u.iter().rev().filter(|x| x.task == a.task && x.t <= a.time);
                before().find(|x| matches!(x.reason, UnmetReason::Stuck { .. })).or_else(|| before().next())
            });
            let failed = tally.failed.iter().any(|f| f.absent(a.uav, a.time));
            MissedArrival {
                uav: a.uav,
                task: a.task + 1,
                time_s: a.time,
                position_error_m: a.position_error,
                velocity_error_mps: a.velocity_error,
                reason: if failed {
                    MissReason::AgentFailed
                } else {
                    said.map_or(MissReason::Tracking, |x| x.reason.into())
                },
                said_at: said.filter(|_| !failed).map(|x| x.at),
            }
        })
        .collect();
    let mut infeasible = Infeasible::default();
    for v in solves.iter().filter_map(|s| s.solve.violation()) {
        infeasible.total += 1;
        match v {
            Violation::Neighbours => infeasible.neighbours += 1,
            Violation::Obstacles => infeasible.obstacles += 1,
            Violation::Speed => infeasible.speed += 1,
            Violation::Acceleration => infeasible.acceleration += 1,
            Violation::NoPlan => infeasible.no_plan += 1,
        }
    }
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
            // The recorder keys legs by the task's own path, so the leg is always there.
            let Some(l) = m.task_path(i, task).and_then(|p| p.legs().get(leg).copied()) else { continue };
            let entry = legs.entry((task, leg)).or_insert(LegCost {
                task: task + 1,
                leg: leg + 1,
                kind: l.kind,
                t0_s: l.t0,
                t1_s: l.t1,
                uavs: 0,
                cost: 0.0,
            });
            entry.uavs += 1;
            entry.cost += c;
        }
    }
    let tracking_legs: Vec<LegCost> = legs.into_values().collect();
    // fold, not sum: an empty f64 sum is -0.0.
    let tracking = tracking_legs.iter().map(|l| l.cost).fold(0.0, |a, b| a + b);
    let feasible_costs: Vec<f64> = solves.iter().map(|s| s.solve.cost()).filter(|c| c.is_finite()).collect();
    let solver = match opts.planner {
        PlannerKind::TauG => Optimizer::from(brain::setup::settings(m, opts.solver).solver),
        PlannerKind::Dmpc | PlannerKind::DmpcTimed => Optimizer::ClarabelQp,
    };
    let sep = rec.min_separation;
    let obstacle = rec.min_obstacle_distance;
    Metrics {
        schema_version: SCHEMA_VERSION,
        planner: opts.planner,
        solver,
        uavs: n,
        config: m.name().to_string(),
        mode,
        setup: RunSetup {
            clock: ClockMode::Lockstep,
            transport: match mode {
                RunMode::InProcess => Transport::InProcess,
                RunMode::MultiProcess => Transport::Tcp,
            },
            radio: m.config.comm,
            vehicles: results::Vehicles::Simulated,
        },
        seed,
        sim_time_s: world.time(),
        wall_time_s,
        startup_s: None,
        world_peak_rss_mb: None,
        collisions: Collisions {
            uav_uav: rec.uav_uav_collisions,
            uav_obstacle: rec.uav_obstacle_collisions,
            uav_ground: rec.uav_ground_collisions,
            uav_intruder: rec.uav_intruder_collisions,
        },
        min_separation_m: sep.is_finite().then_some(sep),
        min_separation_at: rec.min_separation_at,
        min_obstacle_distance_m: obstacle.is_finite().then_some(obstacle),
        min_obstacle_at: rec.min_obstacle_at.clone(),
        min_intruder_distance_m: rec.min_intruder_distance.is_finite().then_some(rec.min_intruder_distance),
        min_intruder_at: rec.min_intruder_at.clone(),
        min_altitude_m: rec.min_altitude,
        min_altitude_at: rec.min_altitude_at,
        arrivals,
        missed_arrivals,
        formation: FormationMetric {
            mean_position_error_m: rec.formation_error_sum / fs,
            mean_normalized_error: rec.formation_normalized_sum / fs,
            samples: rec.formation_samples,
        },
        replans_per_uav_mean: tally.replans.iter().sum::<u64>() as f64 / n as f64,
        replans_for_bodies: solves
            .iter()
            .filter(|s| matches!(s.solve, brain::Solve::Drho(r) if r.reason == planner::Reason::Body))
            .count() as u64,
        unresolved_conflicts: tally.unresolved.len() as u64,
        unresolved: tally.unresolved.clone(),
        failed_agents: tally.failed.clone(),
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
            solves.iter().map(|s| f64::from(s.solve.evaluations())).sum::<f64>() / solves.len() as f64
        },
        local_solve: LocalSolve { infeasible },
        planner_cpu: planner_cpu(&tally.ticks, &ids, world.time()),
        messages: tally.messages,
        delay_check: tally.delay_check,
        radio: results::RadioCounts::default(),
        per_uav: (0..n)
            .map(|i| UavMetric {
                uav: m.uavs[i].id,
                replans: tally.replans[i],
                flown_length_m: rec.flown_length[i],
                max_speed_mps: rec.max_speed[i],
                max_plan_deviation_m: rec.max_deviation[i],
            })
            .collect(),
        agents: Vec::new(),
        links: Vec::new(),
    }
}
