//! `launcher compare CONFIG`: tau-G DRHO against the DMPC baseline on the same mission, seed and world.
//!
//! Both fly in process for now (DMPC is not yet an agent process); plots are still to come.

use std::path::PathBuf;

use clap::Args;
use serde_json::{Value, json};
use world::{RunOptions, run, run_dmpc};

use crate::Failure;
use crate::solvers::WallClock;

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The mission config, e.g. configs/urban.toml.
    pub config: PathBuf,
    /// Where to write both runs, comparison.json and report.md (default: runs/compare-<config>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn ratio(a: f64, b: f64) -> Value {
    if b.abs() > 0.0 && a.is_finite() && b.is_finite() { json!(a / b) } else { Value::Null }
}

pub fn run_cmd(a: &CompareArgs) -> Result<(), Failure> {
    let mission = crate::check::load(&a.config)?;
    let name = mission.name().to_string();
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(format!("compare-{name}")));
    let uavs = mission.uavs.len();
    let opts = RunOptions { uavs, solver: None, seed: a.seed, until: None };
    let clock = WallClock::new();
    let taug = run(mission.clone(), opts, &clock, &mut |_| {}).map_err(|e| Failure::Usage(e.to_string()))?;
    let clock = WallClock::new();
    let dmpc = run_dmpc(mission, opts, &clock, &mut |_| {}).map_err(|e| Failure::Usage(e.to_string()))?;
    crate::mission::write_results(&out.join("taug"), &taug)?;
    crate::mission::write_results(&out.join("dmpc"), &dmpc)?;
    let t = serde_json::to_value(&taug.metrics).map_err(anyhow::Error::from)?;
    let d = serde_json::to_value(&dmpc.metrics).map_err(anyhow::Error::from)?;
    let comparison = json!({
        "config": name,
        "taug": t,
        "dmpc": d,
        "ratios": {
            "cost_total": ratio(f(&t["cost"]["total"]), f(&d["cost"]["total"])),
            "cost_tracking": ratio(f(&t["cost"]["tracking"]), f(&d["cost"]["tracking"])),
            "replans_per_uav": ratio(f(&t["replans_per_uav_mean"]), f(&d["replans_per_uav_mean"])),
            "solve_ms_median": ratio(f(&t["local_solve_ms"]["median"]), f(&d["local_solve_ms"]["median"])),
            "formation_error": ratio(f(&t["formation"]["mean_position_error_m"]), f(&d["formation"]["mean_position_error_m"])),
        },
    });
    std::fs::create_dir_all(&out).map_err(anyhow::Error::from)?;
    let text = serde_json::to_string_pretty(&comparison).map_err(anyhow::Error::from)?;
    std::fs::write(out.join("comparison.json"), format!("{text}\n")).map_err(anyhow::Error::from)?;
    let report = report(&comparison);
    std::fs::write(out.join("report.md"), &report).map_err(anyhow::Error::from)?;
    crate::emit(&format!("{report}\nwritten: {}/{{comparison.json,report.md,taug/,dmpc/}}\n", out.display()))
}

/// The paper's tables from the two runs: every number is read from them.
fn report(c: &Value) -> String {
    let (t, d) = (&c["taug"], &c["dmpc"]);
    let mut o = String::new();
    say!(o, "# tau-G DRHO against DMPC on `{}`\n", c["config"].as_str().unwrap_or("?"));
    say!(
        o,
        "Both planners flew the same mission, seed and world in process. Every figure below is read from the runs.\n"
    );
    say!(o, "## Receding optimizations and arrivals (paper Table 6)\n");
    say!(o, "| arrival | tau-G position error | tau-G velocity error | DMPC position error | DMPC velocity error |");
    say!(o, "|---|---|---|---|---|");
    let (ta, da) =
        (t["arrivals"].as_array().cloned().unwrap_or_default(), d["arrivals"].as_array().cloned().unwrap_or_default());
    for (x, y) in ta.iter().zip(&da) {
        say!(
            o,
            "| t = {} s, task {} ({}) | {:.4} m | {:.4} m/s | {:.4} m | {:.4} m/s |",
            x["time_s"],
            x["task"],
            x["kind"].as_str().unwrap_or("?"),
            f(&x["mean_position_error_m"]),
            f(&x["mean_velocity_error_mps"]),
            f(&y["mean_position_error_m"]),
            f(&y["mean_velocity_error_mps"])
        );
    }
    say!(
        o,
        "\nReceding optimizations per UAV: tau-G {:.1}, DMPC {:.1}.\n",
        f(&t["replans_per_uav_mean"]),
        f(&d["replans_per_uav_mean"])
    );
    say!(o, "## Formation keeping (paper Table 7)\n");
    say!(o, "| planner | mean error | normalized by the slot spacing |");
    say!(o, "|---|---|---|");
    for (name, x) in [("tau-G", t), ("DMPC", d)] {
        say!(
            o,
            "| {name} | {:.3} m | {:.3} |",
            f(&x["formation"]["mean_position_error_m"]),
            f(&x["formation"]["mean_normalized_error"])
        );
    }
    say!(o, "\n## The whole run (paper Table 8)\n");
    say!(
        o,
        "| planner | computation (median per local problem) | total computation | cost (eq. 19) | tracking cost | min separation | min distance to buildings | collisions UAV-UAV / UAV-building |"
    );
    say!(o, "|---|---|---|---|---|---|---|---|");
    for (name, x) in [("tau-G", t), ("DMPC", d)] {
        let ls = &x["local_solve_ms"];
        say!(
            o,
            "| {name} | {:.3} ms | {:.1} ms | {:.4} | {:.4} | {:.3} m | {:.3} m | {} / {} |",
            f(&ls["median"]),
            f(&ls["mean"]) * f(&ls["count"]),
            f(&x["cost"]["total"]),
            f(&x["cost"]["tracking"]),
            f(&x["min_separation_m"]),
            f(&x["min_obstacle_distance_m"]),
            x["collisions"]["uav_uav"],
            x["collisions"]["uav_obstacle"]
        );
    }
    let r = &c["ratios"];
    say!(o, "\n## Cost ratio tau-G / DMPC\n");
    let pct = |v: &Value| {
        v.as_f64().map_or("n/a".to_string(), |x| {
            format!("{:.1} % {}", (1.0 - x).abs() * 100.0, if x < 1.0 { "lower for tau-G" } else { "higher for tau-G" })
        })
    };
    say!(o, "- tracking tasks: {} (paper: 16.8 % lower)", pct(&r["cost_tracking"]));
    say!(o, "- whole mission: {} (paper: 18.1 % lower)", pct(&r["cost_total"]));
    o
}
