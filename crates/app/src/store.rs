//! A run's results folder on disk: `metrics.json`, the 10 Hz `track.csv` and the figures in
//! `plots/`, written and read back into the same types.
//!
//! Floats are written in the shortest form that reads back to the same `f64`, so a folder read
//! back gives exactly the values that were written.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use results::{Metrics, SCHEMA_VERSION, Sample, TrackPoint};
use scenario::Mission;
use serde::Deserialize;

/// The columns of `track.csv`.
pub const TRACK_HEADER: &str = "t,uav,x,y,z,vx,vy,vz,x_ref,y_ref,z_ref,vx_ref,vy_ref,vz_ref";

/// A results folder that cannot be written or read back; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: not valid JSON: {message}", path.display())]
    Json { path: PathBuf, message: String },
    #[error("{}: schema version {found}, this build reads {SCHEMA_VERSION}{hint}", path.display(), hint = if *found < SCHEMA_VERSION { " (written by an older tauswarm: fly the run again)" } else { " (written by a newer tauswarm)" })]
    Schema { path: PathBuf, found: u32 },
    #[error("{}:{line}: {message}", path.display())]
    Track { path: PathBuf, line: usize, message: String },
    #[error("{}: {message}", path.display())]
    Content { path: PathBuf, message: String },
    #[error("drawing the figures: {0}")]
    Plot(#[from] plots::PlotError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io { path: path.to_path_buf(), source }
}

/// A results folder as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRun {
    pub metrics: Metrics,
    pub samples: Vec<Sample>,
}

impl StoredRun {
    /// What the figures need of it.
    pub fn figures_input(&self) -> plots::Run<'_> {
        plots::Run::new(&self.metrics, &self.samples)
    }
}

/// Writes `metrics.json`, `track.csv` and `plots/` into `dir` (created if needed). The numbers are
/// written before the figures, so a drawing failure loses no result.
pub fn write_run(dir: &Path, mission: &Mission, metrics: &Metrics, samples: &[Sample]) -> Result<(), StoreError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    write_metrics(&dir.join("metrics.json"), metrics)?;
    write_track(&dir.join("track.csv"), &metrics.ids(), samples)?;
    let figures = plots::single(mission, &plots::Run::new(metrics, samples))?;
    write_figures(&dir.join("plots"), &figures)
}

/// Writes `value` as pretty JSON with a final newline.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), StoreError> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| StoreError::Json { path: path.to_path_buf(), message: e.to_string() })?;
    std::fs::write(path, format!("{text}\n")).map_err(io(path))
}

pub fn write_metrics(path: &Path, metrics: &Metrics) -> Result<(), StoreError> {
    write_json(path, metrics)
}

/// Writes the track: one row per UAV per sample, the UAVs of a sample in `ids` order.
pub fn write_track(path: &Path, ids: &[u32], samples: &[Sample]) -> Result<(), StoreError> {
    let mut track = TrackWriter::create(path, ids)?;
    track.append(samples)
}

/// A `track.csv` written as the run goes: each `append` adds the samples not written yet, so
/// partial results cost what is new, not the whole run again.
#[derive(Debug)]
pub struct TrackWriter {
    path: PathBuf,
    ids: Vec<u32>,
    out: BufWriter<File>,
    written: usize,
    row: String,
}

impl TrackWriter {
    /// Creates (or empties) `path` and writes the header.
    pub fn create(path: &Path, ids: &[u32]) -> Result<TrackWriter, StoreError> {
        let file = File::create(path).map_err(io(path))?;
        let mut out = BufWriter::new(file);
        writeln!(out, "{TRACK_HEADER}").map_err(io(path))?;
        Ok(TrackWriter { path: path.to_path_buf(), ids: ids.to_vec(), out, written: 0, row: String::new() })
    }

    /// Writes `samples` past those already written (the run's samples so far, oldest first),
    /// then flushes: what is on disk is every sample given so far.
    pub fn append(&mut self, samples: &[Sample]) -> Result<(), StoreError> {
        use std::fmt::Write as _;
        let new = samples.get(self.written..).unwrap_or_default();
        let mut write = || -> std::io::Result<()> {
            for s in new {
                for (id, u) in self.ids.iter().zip(&s.uavs) {
                    self.row.clear();
                    // Writing into a String cannot fail.
                    let _ = write!(self.row, "{},{id}", s.t);
                    for x in u.p.iter().chain(&u.v).chain(&u.p_ref).chain(&u.v_ref) {
                        let _ = write!(self.row, ",{x}");
                    }
                    writeln!(self.out, "{}", self.row)?;
                }
            }
            self.out.flush()
        };
        write().map_err(io(&self.path))?;
        self.written += new.len();
        Ok(())
    }
}

/// Writes each figure as `<name>.svg` and `<name>.png` into `dir`.
pub fn write_figures(dir: &Path, figures: &[plots::Figure]) -> Result<(), StoreError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    for f in figures {
        for (ext, bytes) in [("svg", f.svg.as_bytes()), ("png", f.png.as_slice())] {
            let path = dir.join(format!("{}.{ext}", f.name));
            std::fs::write(&path, bytes).map_err(io(&path))?;
        }
    }
    Ok(())
}

/// Reads a results folder back: its `metrics.json` and `track.csv`.
pub fn read_run(dir: &Path) -> Result<StoredRun, StoreError> {
    let metrics = read_metrics(&dir.join("metrics.json"))?;
    let samples = read_track(&dir.join("track.csv"), &metrics.ids())?;
    Ok(StoredRun { metrics, samples })
}

/// Reads `metrics.json` into [`Metrics`]; a file of another schema version says so.
pub fn read_metrics(path: &Path) -> Result<Metrics, StoreError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let json = |e: serde_json::Error| StoreError::Json { path: path.to_path_buf(), message: e.to_string() };
    #[derive(Deserialize)]
    struct Version {
        schema_version: Option<u32>,
    }
    // Version 1 had no `schema_version`.
    let found = serde_json::from_str::<Version>(&text).map_err(json)?.schema_version.unwrap_or(1);
    if found != SCHEMA_VERSION {
        return Err(StoreError::Schema { path: path.to_path_buf(), found });
    }
    serde_json::from_str(&text).map_err(json)
}

/// Reads a `scale.json` that `launcher scale` wrote back into its points.
pub fn read_scale(path: &Path) -> Result<Vec<results::scale::ScalePoint>, StoreError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    serde_json::from_str(&text).map_err(|e| StoreError::Json { path: path.to_path_buf(), message: e.to_string() })
}

/// Reads `track.csv`: one row per UAV per sample, the UAVs of a sample in `ids` order.
pub fn read_track(path: &Path, ids: &[u32]) -> Result<Vec<Sample>, StoreError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let at = |line: usize, message: String| StoreError::Track { path: path.to_path_buf(), line, message };
    let mut lines = text.lines().enumerate().map(|(n, l)| (n + 1, l));
    match lines.next() {
        Some((_, h)) if h == TRACK_HEADER => {}
        Some((_, h)) => return Err(at(1, format!("header `{h}`, expected `{TRACK_HEADER}`"))),
        None => return Err(StoreError::Content { path: path.to_path_buf(), message: "empty".to_string() }),
    }
    let mut samples: Vec<Sample> = Vec::new();
    for (n, line) in lines {
        let f: Vec<f64> = line
            .split(',')
            .map(|x| x.parse::<f64>().map_err(|_| at(n, format!("`{x}` is not a number"))))
            .collect::<Result<_, _>>()?;
        if f.len() != 14 {
            return Err(at(n, format!("{} fields, expected 14", f.len())));
        }
        let k =
            ids.iter().position(|&id| f64::from(id) == f[1]).ok_or_else(|| at(n, format!("unknown UAV {}", f[1])))?;
        let v3 = |i: usize| [f[i], f[i + 1], f[i + 2]];
        let point = TrackPoint { p: v3(2), v: v3(5), p_ref: v3(8), v_ref: v3(11) };
        match samples.last_mut() {
            Some(s) if s.t == f[0] && s.uavs.len() == k => s.uavs.push(point),
            _ if k == 0 => samples.push(Sample { t: f[0], uavs: vec![point] }),
            _ => return Err(at(n, format!("UAV {} out of order at t = {}", f[1], f[0]))),
        }
    }
    if samples.iter().any(|s| s.uavs.len() != ids.len()) {
        return Err(StoreError::Content {
            path: path.to_path_buf(),
            message: format!("a sample lacks some of the UAVs {ids:?}"),
        });
    }
    Ok(samples)
}
