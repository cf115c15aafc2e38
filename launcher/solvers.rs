//! `launcher solvers CONFIG`: the paper's Table 4, the mission flown in process once with SQP and once with PSO.

use std::path::PathBuf;

use app::clock::WallClock;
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
}

pub fn run_cmd(args: &SolversArgs) -> Result<(), Failure> {
    let mission = app::cli::load_mission(&args.config)?;
    let uavs = mission.uavs.len();
    let fly = |kind: SolverKind| -> Result<Row, Failure> {
        let opts = RunOptions { solver: Some(kind), seed: args.seed, ..RunOptions::new(PlannerKind::TauG, uavs) };
        let result =
            run(mission.clone(), opts, &WallClock::new(), &mut |_| {}).map_err(|e| Failure::Usage(e.to_string()))?;
        Ok(Row::of(&result.metrics))
    };
    let table = Table { sqp: fly(SolverKind::Sqp)?, pso: fly(SolverKind::Pso)? };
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
    crate::emit(&o)
}
