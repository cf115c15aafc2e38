//! `launcher solvers CONFIG`: the paper's Table 4, the mission flown in process once with SQP and once with PSO.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use planner::SolverKind;
use serde_json::json;
use world::{Clock, Metrics, RunOptions, run};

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

/// The program's wall clock, handed to the libraries (which read none themselves).
pub struct WallClock(Instant);

impl WallClock {
    pub fn new() -> Self {
        WallClock(Instant::now())
    }
}

impl Clock for WallClock {
    fn now(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}

fn row(m: &Metrics) -> serde_json::Value {
    json!({
        "solves": m.local_solve_ms.count,
        "mean_ms": m.local_solve_ms.mean,
        "median_ms": m.local_solve_ms.median,
        "p99_ms": m.local_solve_ms.p99,
        "mean_cost": m.cost.mean_local,
        "unresolved_conflicts": m.unresolved_conflicts,
        "collisions": m.collisions.uav_uav + m.collisions.uav_obstacle,
        "min_separation_m": m.min_separation_m,
        "mean_evaluations": m.local_solve_evaluations_mean,
        "wall_time_s": m.wall_time_s,
    })
}

pub fn run_cmd(args: &SolversArgs) -> Result<(), Failure> {
    let mission = crate::check::load(&args.config)?;
    let uavs = mission.uavs.len();
    let mut out = serde_json::Map::new();
    for (name, kind) in [("sqp", SolverKind::Sqp), ("pso", SolverKind::Pso)] {
        let clock = WallClock::new();
        let opts = RunOptions { uavs, solver: Some(kind), seed: args.seed, until: None };
        let result = run(mission.clone(), opts, &clock, &mut |_| {}).map_err(|e| Failure::Usage(e.to_string()))?;
        out.insert(name.to_string(), row(&result.metrics));
    }
    if args.json {
        let text = serde_json::to_string_pretty(&serde_json::Value::Object(out)).map_err(anyhow::Error::from)?;
        return crate::emit(&format!("{text}\n"));
    }
    let mut o = String::new();
    say!(o, "{}: {} UAVs, each solver flies the mission once in process", args.config.display(), uavs);
    say!(
        o,
        "{:<6} {:>7} {:>9} {:>10} {:>8} {:>10} {:>11} {:>10} {:>9}",
        "solver",
        "solves",
        "mean ms",
        "median ms",
        "p99 ms",
        "mean cost",
        "unresolved",
        "collisions",
        "min sep m"
    );
    for (name, v) in &out {
        let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
        say!(
            o,
            "{:<6} {:>7} {:>9.3} {:>10.3} {:>8.3} {:>10.4} {:>11} {:>10} {:>9.3}",
            name,
            f("solves"),
            f("mean_ms"),
            f("median_ms"),
            f("p99_ms"),
            f("mean_cost"),
            f("unresolved_conflicts"),
            f("collisions"),
            f("min_separation_m")
        );
    }
    crate::emit(&o)
}
