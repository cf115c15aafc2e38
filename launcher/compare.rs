//! `launcher compare CONFIG`: tau-G DRHO against the DMPC baseline on the same mission, seed and world.
//!
//! Both planners fly as processes over Zenoh (or `--in-process`); the report, `comparison.json` and the
//! side-by-side figures are then built from the two results folders alone, so every number in them
//! is read from what the runs wrote.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use serde_json::{Value, json};
use world::RunOptions;

use crate::mission::{MissionArgs, PlannerArg, fly_processes};
use crate::solvers::WallClock;
use crate::{Failure, results};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The mission config, e.g. configs/urban.toml.
    pub config: PathBuf,
    /// Where to write both runs, comparison.json, report.md and plots/ (default: runs/compare-<mission>-<UTC time>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override the config's seed (both planners get the same).
    #[arg(long)]
    pub seed: Option<u64>,
    /// How many UAVs fly: the first N of the config (default: all).
    #[arg(long)]
    pub uavs: Option<usize>,
    /// Fly both in this process (the in-process runner) instead of as world-sim and agent processes.
    #[arg(long)]
    pub in_process: bool,
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn ratio(a: f64, b: f64) -> Value {
    if b.abs() > 0.0 && a.is_finite() && b.is_finite() { json!(a / b) } else { Value::Null }
}

pub fn run_cmd(a: &CompareArgs) -> Result<ExitCode, Failure> {
    let mission = crate::check::load(&a.config)?;
    let name = mission.name().to_string();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("compare-{name}-{}", crate::mission::timestamp())));
    let defined = mission.uavs.len();
    let uavs = a.uavs.unwrap_or(defined);
    if uavs == 0 || uavs > defined {
        return Err(Failure::Usage(format!(
            "--uavs {uavs}: {} defines {defined} UAV(s); choose 1 to {defined}",
            a.config.display()
        )));
    }
    let mut ok = true;
    for (planner, dir) in [(PlannerArg::Taug, "taug"), (PlannerArg::Dmpc, "dmpc")] {
        let dir = out.join(dir);
        eprintln!(
            "launcher: flying {} into {}",
            if planner == PlannerArg::Taug { "tau-G DRHO" } else { "DMPC" },
            dir.display()
        );
        if a.in_process {
            let opts = RunOptions { uavs, solver: None, seed: a.seed, until: None };
            let clock = WallClock::new();
            let result = world::run_planner(planner.kind(), mission.clone(), opts, &clock, &mut |_| {})
                .map_err(|e| Failure::Usage(e.to_string()))?;
            crate::mission::write_results(&dir, &mission, &result)?;
        } else {
            let args = MissionArgs {
                config: Some(a.config.clone()),
                uavs: Some(uavs),
                out: Some(dir.clone()),
                solver: None,
                seed: a.seed,
                speed: None,
                in_process: false,
                planner,
            };
            let flown = fly_processes(&a.config, uavs, &dir, &args)?;
            if flown.interrupted {
                eprintln!("launcher: interrupted; the results so far are in {}", out.display());
                return Ok(ExitCode::FAILURE);
            }
            // A collision is a result to report, not a failure of the comparison; a lost agent is.
            ok &= flown.agents_ok;
        }
    }
    let (t, taug) = crate::readback::read_run(&out.join("taug"))?;
    let (d, dmpc) = crate::readback::read_run(&out.join("dmpc"))?;
    let comparison = json!({
        "config": name,
        "mode": t["mode"],
        "seed": t["seed"],
        "taug": t,
        "dmpc": d,
        "ratios": {
            "cost_total": ratio(f(&t["cost"]["total"]), f(&d["cost"]["total"])),
            "cost_tracking": ratio(f(&t["cost"]["tracking"]), f(&d["cost"]["tracking"])),
            "cost_tracking_legs": leg_ratios(&t, &d),
            "replans_per_uav": ratio(f(&t["replans_per_uav_mean"]), f(&d["replans_per_uav_mean"])),
            "solve_ms_median": ratio(f(&t["local_solve_ms"]["median"]), f(&d["local_solve_ms"]["median"])),
            "solve_ms_p99": ratio(f(&t["local_solve_ms"]["p99"]), f(&d["local_solve_ms"]["p99"])),
            "formation_error": ratio(f(&t["formation"]["mean_position_error_m"]), f(&d["formation"]["mean_position_error_m"])),
        },
    });
    let write = |path: &Path, text: &str| -> Result<(), Failure> {
        std::fs::write(path, text).map_err(|e| Failure::Other(anyhow::anyhow!("writing {}: {e}", path.display())))
    };
    let text = serde_json::to_string_pretty(&comparison).map_err(anyhow::Error::from)?;
    write(&out.join("comparison.json"), &format!("{text}\n"))?;
    let figures = plots::compare(&mission, &taug, &dmpc).map_err(|e| anyhow::anyhow!("drawing the figures: {e}"))?;
    results::write_figures(&out.join("plots"), &figures)?;
    let report = report(&comparison, &figures);
    write(&out.join("report.md"), &report)?;
    crate::emit(&format!("{report}\nwritten: {}/{{comparison.json,report.md,plots/,taug/,dmpc/}}\n", out.display()))?;
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// tau-G / DMPC per tracking leg present in both runs.
fn leg_ratios(t: &Value, d: &Value) -> Value {
    let empty = Vec::new();
    let dl = d["cost"]["tracking_legs"].as_array().unwrap_or(&empty);
    let list: Vec<Value> = t["cost"]["tracking_legs"]
        .as_array()
        .unwrap_or(&empty)
        .iter()
        .filter_map(|l| {
            let o = dl.iter().find(|o| o["task"] == l["task"] && o["leg"] == l["leg"])?;
            Some(json!({
                "task": l["task"], "leg": l["leg"], "kind": l["kind"], "t0_s": l["t0_s"], "t1_s": l["t1_s"],
                "taug": l["cost"], "dmpc": o["cost"], "ratio": ratio(f(&l["cost"]), f(&o["cost"])),
            }))
        })
        .collect();
    Value::Array(list)
}

/// A distance in metres, or `none` when the run had nothing to measure it against (JSON null).
fn metres(v: &Value, none: &str) -> String {
    v.as_f64().map_or(none.to_string(), |d| format!("{d:.3} m"))
}

/// Which planner a metric favours: `lower` says whether smaller is better.
fn winner(a: f64, b: f64, lower: bool) -> &'static str {
    winner_within(a, b, lower, 1e-9)
}

/// The same, calling values within `rel` of each other (relative) a tie: wall-clock times vary by
/// a few percent from run to run.
fn winner_within(a: f64, b: f64, lower: bool, rel: f64) -> &'static str {
    if !(a.is_finite() && b.is_finite()) {
        return "n/a";
    }
    let tol = rel * a.abs().max(b.abs()).max(if rel < 1e-6 { 1.0 } else { 0.0 });
    if (a - b).abs() <= tol {
        "tie"
    } else if (a < b) == lower {
        "tau-G DRHO"
    } else {
        "DMPC"
    }
}

/// The paper's tables from the two runs: every number is read from them.
fn report(c: &Value, figures: &[plots::Figure]) -> String {
    let (t, d) = (&c["taug"], &c["dmpc"]);
    let mut o = String::new();
    say!(o, "# tau-G DRHO against DMPC on `{}`\n", c["config"].as_str().unwrap_or("?"));
    say!(
        o,
        "Both planners flew the same mission, seed ({}) and world, {}. Every number below is read from the two \
         results folders (`taug/`, `dmpc/`).\n",
        c["seed"],
        match c["mode"].as_str() {
            Some("multi-process") => "each as world-sim and one agent process per UAV over Zenoh",
            _ => "in one process",
        }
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
        "\nReceding optimizations per UAV (tau-G: DRHO replans; DMPC: one QP per period): tau-G {:.1}, DMPC {:.1}.\n",
        f(&t["replans_per_uav_mean"]),
        f(&d["replans_per_uav_mean"])
    );
    let has_tracking = t["cost"]["tracking_legs"].as_array().is_some_and(|l| !l.is_empty());
    let has_formation = f(&t["formation"]["samples"]) > 0.0;
    say!(o, "## Formation keeping (paper Table 7)\n");
    if has_formation {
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
    } else {
        say!(o, "This mission keeps no formation.");
    }
    say!(o, "\n## The whole run (paper Table 8)\n");
    say!(
        o,
        "| planner | local problem median / p99 | total computation | cost (eq. 19) | tracking cost | min separation | min distance to buildings | collisions UAV-UAV / UAV-building |"
    );
    say!(o, "|---|---|---|---|---|---|---|---|");
    for (name, x) in [("tau-G", t), ("DMPC", d)] {
        let ls = &x["local_solve_ms"];
        say!(
            o,
            "| {name} | {:.3} / {:.3} ms | {:.1} ms | {:.4} | {} | {} | {} | {} / {} |",
            f(&ls["median"]),
            f(&ls["p99"]),
            f(&ls["mean"]) * f(&ls["count"]),
            f(&x["cost"]["total"]),
            if has_tracking { format!("{:.4}", f(&x["cost"]["tracking"])) } else { "none".to_string() },
            metres(&x["min_separation_m"], "none"),
            metres(&x["min_obstacle_distance_m"], "no buildings"),
            x["collisions"]["uav_uav"],
            x["collisions"]["uav_obstacle"]
        );
    }
    let r = &c["ratios"];
    say!(o, "\n## Cost per tracking leg (paper Fig. 12)\n");
    let legs = r["cost_tracking_legs"].as_array().cloned().unwrap_or_default();
    if legs.is_empty() {
        say!(o, "This mission has no tracking tasks.");
    } else {
        say!(o, "| task, leg | time | tau-G | DMPC | tau-G / DMPC |");
        say!(o, "|---|---|---|---|---|");
        for l in &legs {
            say!(
                o,
                "| task {}, leg {} ({}) | {:.0}–{:.0} s | {:.4} | {:.4} | {:.3} |",
                l["task"],
                l["leg"],
                l["kind"].as_str().unwrap_or("?"),
                f(&l["t0_s"]),
                f(&l["t1_s"]),
                f(&l["taug"]),
                f(&l["dmpc"]),
                f(&l["ratio"])
            );
        }
    }
    say!(o, "\n## Cost ratio tau-G / DMPC\n");
    let pct = |v: &Value| {
        v.as_f64().map_or("n/a".to_string(), |x| {
            format!("{:.1} % {}", (1.0 - x).abs() * 100.0, if x < 1.0 { "lower for tau-G" } else { "higher for tau-G" })
        })
    };
    say!(o, "- tracking tasks: {} (paper: 16.8 % lower)", pct(&r["cost_tracking"]));
    say!(o, "- whole mission: {} (paper: 18.1 % lower)", pct(&r["cost_total"]));
    say!(o, "\n## Which planner each metric favours\n");
    let last = |x: &Value, k: &str| {
        x["arrivals"].as_array().and_then(|a| a.iter().map(|y| f(&y[k])).reduce(f64::max)).unwrap_or(f64::NAN)
    };
    let collisions = |x: &Value| f(&x["collisions"]["uav_uav"]) + f(&x["collisions"]["uav_obstacle"]);
    let rows: [(&str, f64, f64, bool); 9] = [
        ("collisions", collisions(t), collisions(d), true),
        ("minimum separation", f(&t["min_separation_m"]), f(&d["min_separation_m"]), false),
        ("minimum distance to buildings", f(&t["min_obstacle_distance_m"]), f(&d["min_obstacle_distance_m"]), false),
        ("worst arrival position error", last(t, "max_position_error_m"), last(d, "max_position_error_m"), true),
        ("worst arrival velocity error", last(t, "max_velocity_error_mps"), last(d, "max_velocity_error_mps"), true),
        (
            "formation error",
            f(&t["formation"]["mean_position_error_m"]),
            f(&d["formation"]["mean_position_error_m"]),
            true,
        ),
        ("receding optimizations per UAV", f(&t["replans_per_uav_mean"]), f(&d["replans_per_uav_mean"]), true),
        ("tracking cost (eq. 19)", f(&t["cost"]["tracking"]), f(&d["cost"]["tracking"]), true),
        ("whole-run cost (eq. 19)", f(&t["cost"]["total"]), f(&d["cost"]["total"]), true),
    ];
    say!(o, "| metric | tau-G | DMPC | better |");
    say!(o, "|---|---|---|---|");
    for (name, a, b, lower) in rows {
        // What the mission does not have is left out rather than called a tie.
        let absent = (name == "formation error" && !has_formation)
            || (name == "tracking cost (eq. 19)" && !has_tracking)
            || !(a.is_finite() && b.is_finite());
        if !absent {
            say!(o, "| {name} | {a:.4} | {b:.4} | {} |", winner(a, b, lower));
        }
    }
    let total = |x: &Value| f(&x["local_solve_ms"]["mean"]) * f(&x["local_solve_ms"]["count"]);
    for (name, a, b) in [
        (
            "computation per local problem, median (ms)",
            f(&t["local_solve_ms"]["median"]),
            f(&d["local_solve_ms"]["median"]),
        ),
        ("computation per local problem, p99 (ms)", f(&t["local_solve_ms"]["p99"]), f(&d["local_solve_ms"]["p99"])),
        ("computation over the run (ms)", total(t), total(d)),
    ] {
        say!(o, "| {name} | {a:.4} | {b:.4} | {} |", winner_within(a, b, true, 0.05));
    }
    say!(o, "\nComputation times within 5 % of each other count as a tie: wall clock varies from run to run.");
    say!(o, "\n## Figures\n");
    for fig in figures {
        say!(o, "![{}](plots/{}.png)\n", fig.caption, fig.name);
    }
    o
}
