//! A run's results on disk: `metrics.json` (with the agents' pids), the 10 Hz `track.csv` and the figures in `plots/`.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
use scenario::Mission;
use serde_json::{Value, json};
use world::RunResult;

/// One UAV's process, for `metrics.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AgentEntry {
    pub uav: u32,
    pub pid: u32,
}

/// The columns of `track.csv`.
pub const TRACK_HEADER: &str = "t,uav,x,y,z,vx,vy,vz,x_ref,y_ref,z_ref,vx_ref,vy_ref,vz_ref";

/// The metrics as JSON, with the `agents` list added.
pub fn metrics_json(result: &RunResult, agents: &[AgentEntry]) -> Value {
    let mut v = serde_json::to_value(&result.metrics).unwrap_or(Value::Null);
    if let Value::Object(map) = &mut v {
        let list: Vec<Value> = agents.iter().map(|a| json!({ "uav": a.uav, "pid": a.pid })).collect();
        map.insert("agents".to_string(), Value::Array(list));
    }
    v
}

/// How figures and reports name a planner of `metrics.json`.
pub fn planner_label(planner: &str) -> String {
    match planner {
        "taug-drho" => "tau-G DRHO".to_string(),
        "dmpc" => "DMPC".to_string(),
        other => other.to_string(),
    }
}

/// Writes `metrics.json`, `track.csv` and `plots/` into `dir` (created if needed). The numbers are
/// written before the figures, so a drawing failure loses no result.
pub fn write(dir: &Path, mission: &Mission, result: &RunResult, agents: &[AgentEntry]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating the results folder {}", dir.display()))?;
    let metrics = dir.join("metrics.json");
    let text = serde_json::to_string_pretty(&metrics_json(result, agents))?;
    std::fs::write(&metrics, format!("{text}\n")).with_context(|| format!("writing {}", metrics.display()))?;
    let track = dir.join("track.csv");
    let file = std::fs::File::create(&track).with_context(|| format!("writing {}", track.display()))?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "{TRACK_HEADER}")?;
    let ids: Vec<u32> = result.metrics.per_uav.iter().map(|u| u.uav).collect();
    for s in &result.recorder.samples {
        for (id, u) in ids.iter().zip(&s.uavs) {
            let mut row = format!("{},{id}", s.t);
            for x in u.p.iter().chain(&u.v).chain(&u.p_ref).chain(&u.v_ref) {
                row.push(',');
                row.push_str(&x.to_string());
            }
            writeln!(out, "{row}")?;
        }
    }
    out.flush().with_context(|| format!("writing {}", track.display()))?;
    let m = &result.metrics;
    let run = plots::Run {
        label: planner_label(&m.planner),
        ids,
        samples: result.recorder.samples.clone(),
        legs: m.cost.tracking_legs.clone(),
        closest_pair: (m.min_separation_at.1, m.min_separation_at.2),
        cost_total: m.cost.total,
    };
    let figures = plots::single(mission, &run).context("drawing the figures")?;
    write_figures(&dir.join("plots"), &figures)
}

/// Writes each figure as `<name>.svg` and `<name>.png` into `dir`.
pub fn write_figures(dir: &Path, figures: &[plots::Figure]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for f in figures {
        for (ext, bytes) in [("svg", f.svg.as_bytes()), ("png", f.png.as_slice())] {
            let path = dir.join(format!("{}.{ext}", f.name));
            std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    Ok(())
}
