//! Writing a run's results: `metrics.json` (with the agents' pids) and the 10 Hz `track.csv`.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
use serde_json::{Value, json};
use world::RunResult;

/// One UAV's process, for `metrics.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AgentEntry {
    pub uav: u32,
    pub pid: u32,
}

/// The metrics as JSON, with the `agents` list added.
pub fn metrics_json(result: &RunResult, agents: &[AgentEntry]) -> Value {
    let mut v = serde_json::to_value(&result.metrics).unwrap_or(Value::Null);
    if let Value::Object(map) = &mut v {
        let list: Vec<Value> = agents.iter().map(|a| json!({ "uav": a.uav, "pid": a.pid })).collect();
        map.insert("agents".to_string(), Value::Array(list));
    }
    v
}

/// Writes `metrics.json` and `track.csv` into `dir` (created if needed).
pub fn write(dir: &Path, result: &RunResult, agents: &[AgentEntry]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating the results folder {}", dir.display()))?;
    let metrics = dir.join("metrics.json");
    let text = serde_json::to_string_pretty(&metrics_json(result, agents))?;
    std::fs::write(&metrics, format!("{text}\n")).with_context(|| format!("writing {}", metrics.display()))?;
    let track = dir.join("track.csv");
    let file = std::fs::File::create(&track).with_context(|| format!("writing {}", track.display()))?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "t,uav,x,y,z,vx,vy,vz,x_ref,y_ref,z_ref")?;
    let ids: Vec<u32> = result.metrics.per_uav.iter().map(|u| u.uav).collect();
    for s in &result.recorder.samples {
        for (id, u) in ids.iter().zip(&s.uavs) {
            writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{}",
                s.t, id, u.p[0], u.p[1], u.p[2], u.v[0], u.v[1], u.v[2], u.p_ref[0], u.p_ref[1], u.p_ref[2]
            )?;
        }
    }
    out.flush().with_context(|| format!("writing {}", track.display()))?;
    Ok(())
}
