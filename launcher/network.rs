//! `launcher network CONFIG`: the mission flown in process over a grid of radio losses and delays,
//! for each planner: collisions, separation and arrival errors as a markdown table (and JSON).

use std::path::PathBuf;

use app::choices::PlannerArg;
use app::clock::WallClock;
use clap::Args;
use results::{Metrics, RadioCounts};
use serde::{Deserialize, Serialize};
use world::{RunOptions, run};

use crate::Failure;

#[derive(Debug, Args)]
pub struct NetworkArgs {
    /// The mission config, e.g. configs/urban.toml.
    pub config: PathBuf,
    /// The losses to fly, comma-separated probabilities in [0, 1).
    #[arg(long, value_delimiter = ',', default_value = "0,0.1,0.3,0.5")]
    pub loss: Vec<f64>,
    /// The fixed delays to fly, comma-separated seconds.
    #[arg(long, value_delimiter = ',', default_value = "0,0.1,0.2,0.3")]
    pub delay: Vec<f64>,
    /// Jitter on every cell, s.
    #[arg(long, default_value_t = 0.0)]
    pub jitter: f64,
    /// Mean run of losses on every cell, broadcasts (default: independent losses).
    #[arg(long)]
    pub burst: Option<f64>,
    /// Which planners (repeat the flag; default tau-G and DMPC).
    #[arg(long = "planner", value_enum)]
    pub planners: Vec<PlannerArg>,
    /// Seed (default: the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print every cell as one JSON array instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One flight of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    pub planner: planner::PlannerKind,
    pub loss: f64,
    pub delay_s: f64,
    pub collisions: u32,
    pub min_separation_m: Option<f64>,
    pub worst_arrival_position_m: Option<f64>,
    pub worst_arrival_velocity_mps: Option<f64>,
    pub missed_arrivals: usize,
    pub unresolved_conflicts: u64,
    pub radio: RadioCounts,
}

impl Cell {
    fn of(m: &Metrics, loss: f64, delay_s: f64) -> Cell {
        Cell {
            planner: m.planner,
            loss,
            delay_s,
            collisions: m.collisions.total(),
            min_separation_m: m.min_separation_m,
            worst_arrival_position_m: m.worst_arrival_position_m(),
            worst_arrival_velocity_mps: m.worst_arrival_velocity_mps(),
            missed_arrivals: m.missed_arrivals.len(),
            unresolved_conflicts: m.unresolved_conflicts,
            radio: m.radio,
        }
    }
}

pub fn run_cmd(a: &NetworkArgs) -> Result<(), Failure> {
    let base = app::cli::load_mission(&a.config)?;
    let planners = if a.planners.is_empty() { vec![PlannerArg::Taug, PlannerArg::Dmpc] } else { a.planners.clone() };
    let mut cells = Vec::new();
    for &planner in &planners {
        for &loss in &a.loss {
            for &delay in &a.delay {
                let mut m = base.clone();
                m.config.comm.loss = loss;
                m.config.comm.delay = delay;
                m.config.comm.jitter = a.jitter;
                m.config.comm.burst = a.burst;
                m.config.comm.check().map_err(|e| Failure::Usage(format!("--{} {}", e.field, e.why)))?;
                let opts = RunOptions { seed: a.seed, ..RunOptions::new(planner.kind(), m.uavs.len()) };
                tracing::info!("{} at {:.0} % loss, {:.0} ms delay", planner.kind().label(), loss * 100.0, delay * 1e3);
                let r = run(m, opts, &WallClock::new(), &mut |_| {}).map_err(|e| Failure::Usage(e.to_string()))?;
                cells.push(Cell::of(&r.metrics, loss, delay));
            }
        }
    }
    if a.json {
        let text = serde_json::to_string_pretty(&cells).map_err(|e| Failure::Other(e.into()))?;
        return crate::emit(&(text + "\n"));
    }
    crate::emit(&table(&cells))
}

fn mm(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{:.1}", v * 1e3))
}

/// The grid as one markdown table, a row per planner, loss and delay.
pub fn table(cells: &[Cell]) -> String {
    let mut out = String::from(
        "| planner | loss | delay | collisions | min separation | worst arrival | missed | unresolved | delivered / lost / late |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for c in cells {
        out.push_str(&format!(
            "| {} | {:.0} % | {:.0} ms | {} | {} | {} mm, {} mm/s | {} | {} | {} / {} / {} |\n",
            c.planner.label(),
            c.loss * 100.0,
            c.delay_s * 1e3,
            c.collisions,
            c.min_separation_m.map_or("-".into(), |d| format!("{d:.2} m")),
            mm(c.worst_arrival_position_m),
            mm(c.worst_arrival_velocity_mps),
            c.missed_arrivals,
            c.unresolved_conflicts,
            c.radio.delivered,
            c.radio.lost,
            c.radio.late,
        ));
    }
    out
}
