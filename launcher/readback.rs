//! Reading a results folder back (`metrics.json`, `track.csv`) as `launcher compare` and the figures need it.

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use serde_json::Value;
use world::{LegCost, Sample, TrackPoint};

use crate::results::{TRACK_HEADER, planner_label};

/// Reads a results folder back (its `metrics.json` and `track.csv`) as the figures need it.
pub fn read_run(dir: &Path) -> Result<(Value, plots::Run)> {
    let mpath = dir.join("metrics.json");
    let text = std::fs::read_to_string(&mpath).with_context(|| format!("reading {}", mpath.display()))?;
    let m: Value = serde_json::from_str(&text).with_context(|| format!("{}: not valid JSON", mpath.display()))?;
    let ids: Vec<u32> = m["per_uav"]
        .as_array()
        .ok_or_else(|| anyhow!("{}: field `per_uav` missing", mpath.display()))?
        .iter()
        .map(|u| {
            u["uav"].as_u64().map(|x| x as u32).ok_or_else(|| anyhow!("{}: per_uav[].uav missing", mpath.display()))
        })
        .collect::<Result<_>>()?;
    let legs: Vec<LegCost> = serde_json::from_value(m["cost"]["tracking_legs"].clone())
        .with_context(|| format!("{}: field `cost.tracking_legs`", mpath.display()))?;
    let pair = &m["min_separation_at"];
    let id = |v: &Value| v.as_u64().map_or(0, |x| x as u32);
    let run = plots::Run {
        label: planner_label(m["planner"].as_str().unwrap_or("?")),
        samples: read_track(&dir.join("track.csv"), &ids)?,
        ids,
        legs,
        closest_pair: (id(&pair[1]), id(&pair[2])),
        cost_total: m["cost"]["total"].as_f64().unwrap_or(f64::NAN),
        cost_tracking: m["cost"]["tracking"].as_f64().unwrap_or(f64::NAN),
    };
    Ok((m, run))
}

/// Parses `track.csv`: one row per UAV per sample, the UAVs of a sample in `ids` order.
fn read_track(path: &Path, ids: &[u32]) -> Result<Vec<Sample>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h == TRACK_HEADER => {}
        Some((_, h)) => bail!("{}:1: header `{h}`, expected `{TRACK_HEADER}`", path.display()),
        None => bail!("{}: empty", path.display()),
    }
    let mut samples: Vec<Sample> = Vec::new();
    for (n, line) in lines {
        let at = || format!("{}:{}", path.display(), n + 1);
        let f: Vec<f64> = line
            .split(',')
            .map(|x| x.parse::<f64>().map_err(|_| anyhow!("{}: `{x}` is not a number", at())))
            .collect::<Result<_>>()?;
        if f.len() != 14 {
            bail!("{}: {} fields, expected 14", at(), f.len());
        }
        let k = ids
            .iter()
            .position(|&id| f64::from(id) == f[1])
            .ok_or_else(|| anyhow!("{}: unknown UAV {}", at(), f[1]))?;
        let v3 = |i: usize| [f[i], f[i + 1], f[i + 2]];
        let point = TrackPoint { p: v3(2), v: v3(5), p_ref: v3(8), v_ref: v3(11) };
        match samples.last_mut() {
            Some(s) if s.t == f[0] && s.uavs.len() == k => s.uavs.push(point),
            _ if k == 0 => samples.push(Sample { t: f[0], uavs: vec![point] }),
            _ => bail!("{}: UAV {} out of order at t = {}", at(), f[1], f[0]),
        }
    }
    if samples.iter().any(|s| s.uavs.len() != ids.len()) {
        bail!("{}: a sample lacks some of the UAVs {ids:?}", path.display());
    }
    Ok(samples)
}
