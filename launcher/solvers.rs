//! `launcher solvers CONFIG`: the paper's Table 4, the mission flown in process once with SQP and once with PSO.

use std::path::PathBuf;

use app::clock::WallClock;
use brain::Clock;
use clap::Args;
use planner::{PlannerKind, SolverKind};
use results::Metrics;
use serde::Serialize;
use world::{RunOptions, run};

use crate::Failure;

#[derive(Debug, Args)]
pub struct SolversArgs {
    /// The mission config, e.g. configs/middle10.toml.
    pub config: PathBuf,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Seed (default: the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Fly each solver with this many seeds (the seed and the ones after it); the table is the
    /// first seed's, followed by every metric's mean, standard deviation, minimum and maximum.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub seeds: u64,
}

/// One solver's line of the table (and of `--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
struct Row {
    solves: u64,
    mean_ms: f64,
    median_ms: f64,
    p99_ms: f64,
    mean_cost: f64,
    unresolved_conflicts: u64,
    collisions: u32,
    min_separation_m: Option<f64>,
    mean_evaluations: f64,
    /// The planner's CPU over every tick (not only solves), per UAV and simulated second, ms/s.
    planner_ms_per_sim_s: f64,
    wall_time_s: f64,
}

impl Row {
    fn of(m: &Metrics) -> Row {
        Row {
            solves: m.local_solve_ms.count,
            mean_ms: m.local_solve_ms.mean,
            median_ms: m.local_solve_ms.median,
            p99_ms: m.local_solve_ms.p99,
            mean_cost: m.cost.mean_local,
            unresolved_conflicts: m.unresolved_conflicts,
            collisions: m.collisions.total(),
            min_separation_m: m.min_separation_m,
            mean_evaluations: m.local_solve_evaluations_mean,
            planner_ms_per_sim_s: m.planner_cpu.ms_per_sim_s,
            wall_time_s: m.wall_time_s,
        }
    }
}

/// The `--json` object: one row per solver.
#[derive(Debug, Serialize)]
struct Table {
    sqp: Row,
    pso: Row,
    /// With `--seeds` above 1: the seeds, and each metric across them (SQP, then PSO).
    #[serde(skip_serializing_if = "Option::is_none")]
    across_seeds: Option<crate::seeds::Across>,
    /// Every local problem of the SQP run, solved again by both solvers.
    identical: Identical,
}

/// Both solvers on the same problems: every local problem the SQP closed loop posed (its
/// state, goal, neighbours, obstacles, warm start and seed), solved once by each.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct Identical {
    problems: usize,
    sqp: SolverOnSet,
    pso: SolverOnSet,
    /// PSO's cost minus SQP's, over the problems both solved feasibly.
    cost_difference_median: f64,
    cost_difference_p99: f64,
    /// Problems where each ends with the lower cost (a feasible answer beats an infeasible
    /// one), or the same to 1e-9.
    sqp_better: usize,
    pso_better: usize,
    ties: usize,
}

/// One solver over the problem set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
struct SolverOnSet {
    median_ms: f64,
    p99_ms: f64,
    total_ms: f64,
    /// No solution, or one that breaks a constraint.
    infeasible: usize,
}

/// The p-quantile of sorted values (nearest rank).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

impl Identical {
    fn of(problems: &[planner::RecordedProblem], clock: &WallClock) -> Identical {
        // (cost if feasible, time ms) per problem and solver.
        let mut answers: [Vec<(Option<f64>, f64)>; 2] = [Vec::new(), Vec::new()];
        for p in problems {
            for (side, kind) in answers.iter_mut().zip([SolverKind::Sqp, SolverKind::Pso]) {
                let t0 = clock.cpu();
                let sol = p.solve_with(kind);
                let ms = (clock.cpu() - t0) * 1e3;
                let settings = planner::Settings { solver: kind, ..p.settings };
                side.push((sol.filter(|s| s.evaluation.feasible(&settings)).map(|s| s.evaluation.cost), ms));
            }
        }
        let on_set = |side: &[(Option<f64>, f64)]| {
            let mut ms: Vec<f64> = side.iter().map(|a| a.1).collect();
            ms.sort_by(f64::total_cmp);
            SolverOnSet {
                median_ms: quantile(&ms, 0.5),
                p99_ms: quantile(&ms, 0.99),
                total_ms: ms.iter().sum(),
                infeasible: side.iter().filter(|a| a.0.is_none()).count(),
            }
        };
        let (mut diffs, mut sqp_better, mut pso_better, mut ties) = (Vec::new(), 0, 0, 0);
        for (s, p) in answers[0].iter().zip(&answers[1]) {
            match (s.0, p.0) {
                (Some(a), Some(b)) => {
                    diffs.push(b - a);
                    if (b - a).abs() <= 1e-9 * a.abs().max(1.0) {
                        ties += 1;
                    } else if a < b {
                        sqp_better += 1;
                    } else {
                        pso_better += 1;
                    }
                }
                (Some(_), None) => sqp_better += 1,
                (None, Some(_)) => pso_better += 1,
                (None, None) => ties += 1,
            }
        }
        diffs.sort_by(f64::total_cmp);
        Identical {
            problems: problems.len(),
            sqp: on_set(&answers[0]),
            pso: on_set(&answers[1]),
            cost_difference_median: quantile(&diffs, 0.5),
            cost_difference_p99: quantile(&diffs, 0.99),
            sqp_better,
            pso_better,
            ties,
        }
    }
}

pub fn run_cmd(args: &SolversArgs) -> Result<(), Failure> {
    let mission = app::cli::load_mission(&args.config)?;
    let uavs = mission.uavs.len();
    let fly = |kind: SolverKind, seed: Option<u64>| -> Result<Metrics, Failure> {
        let opts = RunOptions { solver: Some(kind), seed, ..RunOptions::new(PlannerKind::TauG, uavs) };
        let result =
            run(mission.clone(), opts, &WallClock::new(), &mut |_| {}).map_err(|e| Failure::Usage(e.to_string()))?;
        Ok(result.metrics)
    };
    // The identical problems: every one the first seed's SQP loop poses.
    let recorded = {
        let opts = RunOptions {
            solver: Some(SolverKind::Sqp),
            seed: args.seed,
            record_problems: true,
            ..RunOptions::new(PlannerKind::TauG, uavs)
        };
        run(mission.clone(), opts, &WallClock::new(), &mut |_| {}).map_err(|e| Failure::Usage(e.to_string()))?.problems
    };
    let identical = Identical::of(&recorded, &WallClock::new());
    let base = args.seed.unwrap_or(mission.config.mission.seed);
    let seeds: Vec<u64> = (0..args.seeds).map(|k| base.wrapping_add(k)).collect();
    let mut runs: [Vec<Metrics>; 2] = [Vec::new(), Vec::new()];
    for (k, &seed) in seeds.iter().enumerate() {
        let seed = if k == 0 && args.seeds == 1 { args.seed } else { Some(seed) };
        for (side, kind) in runs.iter_mut().zip([SolverKind::Sqp, SolverKind::Pso]) {
            side.push(fly(kind, seed)?);
        }
    }
    let across = (seeds.len() > 1).then(|| {
        let refs: Vec<Vec<&Metrics>> = runs.iter().map(|s| s.iter().collect()).collect();
        crate::seeds::Across { seeds: seeds.clone(), rows: crate::seeds::spreads(&refs) }
    });
    let table = Table { sqp: Row::of(&runs[0][0]), pso: Row::of(&runs[1][0]), across_seeds: across, identical };
    if args.json {
        let text = serde_json::to_string_pretty(&table).map_err(anyhow::Error::from)?;
        return crate::emit(&format!("{text}\n"));
    }
    let mut o = String::new();
    say!(o, "{}: {} UAVs, each solver flies the mission once in process", args.config.display(), uavs);
    say!(
        o,
        "{:<6} {:>7} {:>9} {:>10} {:>8} {:>11} {:>10} {:>11} {:>10} {:>9}",
        "solver",
        "solves",
        "mean ms",
        "median ms",
        "p99 ms",
        "ticks ms/s",
        "mean cost",
        "unresolved",
        "collisions",
        "min sep m"
    );
    for (name, r) in [("sqp", &table.sqp), ("pso", &table.pso)] {
        say!(
            o,
            "{:<6} {:>7} {:>9.3} {:>10.3} {:>8.3} {:>11.3} {:>10.4} {:>11} {:>10} {:>9.3}",
            name,
            r.solves,
            r.mean_ms,
            r.median_ms,
            r.p99_ms,
            r.planner_ms_per_sim_s,
            r.mean_cost,
            r.unresolved_conflicts,
            r.collisions,
            r.min_separation_m.unwrap_or(f64::NAN)
        );
    }
    let id = &table.identical;
    say!(
        o,
        "\nIdentical problems: the {} local problems the SQP closed loop posed, each solved again by both \
         (same state, goal, neighbours, obstacles, warm start and seed; CPU time):",
        id.problems
    );
    say!(o, "{:<6} {:>10} {:>8} {:>10} {:>11}", "solver", "median ms", "p99 ms", "total ms", "infeasible");
    for (name, s) in [("sqp", &id.sqp), ("pso", &id.pso)] {
        say!(o, "{:<6} {:>10.3} {:>8.3} {:>10.1} {:>11}", name, s.median_ms, s.p99_ms, s.total_ms, s.infeasible);
    }
    say!(
        o,
        "cost PSO - SQP: median {:.3e}, p99 {:.3e}; lower cost: SQP {}, PSO {}, the same {}",
        id.cost_difference_median,
        id.cost_difference_p99,
        id.sqp_better,
        id.pso_better,
        id.ties
    );
    if let Some(x) = &table.across_seeds {
        let list: Vec<String> = x.seeds.iter().map(u64::to_string).collect();
        say!(o, "\nAcross seeds {} (the table above is seed {}'s):\n", list.join(", "), x.seeds[0]);
        say!(o, "{}", crate::seeds::table(&["SQP", "PSO"], &x.rows));
    }
    crate::emit(&o)
}
