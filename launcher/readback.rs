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

#[cfg(test)]
mod tests {
    use super::*;

    fn crossing() -> (scenario::Mission, world::RunResult) {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/crossing.toml");
        let m = scenario::Mission::from_toml(path, &std::fs::read_to_string(path).unwrap()).unwrap();
        let opts = world::RunOptions { uavs: 3, solver: None, seed: None, until: None };
        let r = world::run(m.clone(), opts, &world::NoClock, &mut |_| {}).unwrap();
        (m, r)
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("tauswarm-readback-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_written_run_reads_back_exactly() {
        let (m, r) = crossing();
        let dir = scratch("roundtrip");
        crate::results::write(&dir, &m, &r, &[]).unwrap();
        let (metrics, run) = read_run(&dir).unwrap();
        assert_eq!(metrics["planner"], "taug-drho");
        assert_eq!(run.label, "tau-G DRHO");
        assert_eq!(run.ids, vec![1, 2, 3]);
        assert_eq!(run.samples, r.recorder.samples, "every float reads back to the same bits");
        assert_eq!(run.closest_pair, (r.metrics.min_separation_at.1, r.metrics.min_separation_at.2));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_damaged_track_is_an_error_naming_the_file_and_line() {
        let (m, r) = crossing();
        let dir = scratch("damaged");
        crate::results::write(&dir, &m, &r, &[]).unwrap();
        let track = dir.join("track.csv");
        let good = std::fs::read_to_string(&track).unwrap();
        let lines: Vec<String> = good.lines().map(String::from).collect();
        type Damage = Box<dyn Fn(&mut Vec<String>)>;
        let cases: Vec<(Damage, &str)> = vec![
            (Box::new(|l| l[0] = "t,uav,x".to_string()), "track.csv:1: header"),
            (Box::new(|l| l[2] = l[2].replacen(',', ",x", 2)), "track.csv:3: `x"),
            (Box::new(|l| l[1] = l[1].replacen(",1,", ",9,", 1)), "track.csv:2: unknown UAV 9"),
            (Box::new(|l| l[2] = l[2].rsplit_once(',').unwrap().0.to_string()), "track.csv:3: 13 fields"),
            (Box::new(|l| l.truncate(l.len() - 1)), "a sample lacks some of the UAVs"),
        ];
        for (damage, expect) in cases {
            let mut l = lines.clone();
            damage(&mut l);
            std::fs::write(&track, l.join("\n") + "\n").unwrap();
            let e = format!("{:#}", read_run(&dir).unwrap_err());
            assert!(e.contains(expect), "{expect}: {e}");
        }
        std::fs::write(dir.join("metrics.json"), "{ not json").unwrap();
        let e = format!("{:#}", read_run(&dir).unwrap_err());
        assert!(e.contains("metrics.json: not valid JSON"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
