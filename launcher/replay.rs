//! `launcher replay RUN_DIR`: a recorded run (`run.mcap`) in the live view's page, with play,
//! pause, seek and speed.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use app::recording::{self, Recorded};
use app::view::View;
use clap::Args;
use results::scene::{ReplayState, Scene, ViewCommand};

use crate::Failure;

/// Replay a run: `launcher replay runs/urban-... [--view ADDR]`.
#[derive(Debug, Clone, Args)]
pub struct ReplayArgs {
    /// A run's results folder (with run.mcap), or the .mcap file itself.
    pub run: PathBuf,
    /// Serve the page at ADDR (host:port; port 0 picks a free one).
    #[arg(long, value_name = "ADDR", default_value = app::choices::DEFAULT_VIEW)]
    pub view: String,
    /// Simulated seconds per wall second to start with (the page changes it).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f32,
    /// Start at this simulated time, s (default: the recording's start).
    #[arg(long, value_name = "T")]
    pub at: Option<f64>,
    /// Start paused.
    #[arg(long)]
    pub paused: bool,
}

/// How often the replay advances and takes the page's commands.
const TICK: Duration = Duration::from_millis(20);
const SPEEDS: std::ops::RangeInclusive<f32> = 0.01..=1000.0;

pub fn run(a: &ReplayArgs) -> Result<ExitCode, Failure> {
    if !SPEEDS.contains(&a.speed) {
        return Err(Failure::Usage(format!("--speed {}: must be between 0.01 and 1000", a.speed)));
    }
    let path = if a.run.is_dir() { a.run.join(recording::FILE) } else { a.run.clone() };
    if !path.exists() {
        return Err(Failure::Usage(format!(
            "{}: no recording (runs write run.mcap unless --no-record)",
            path.display()
        )));
    }
    let Recorded { map, frames } = recording::read(&path).map_err(|e| Failure::Usage(e.to_string()))?;
    let (Some(first), Some(last)) = (frames.first(), frames.last()) else {
        return Err(Failure::Usage(format!("{}: the recording holds no frame", path.display())));
    };
    let (start, end) = (first.t, last.t);
    if let Some(t) = a.at
        && !(t.is_finite() && (start..=end).contains(&t))
    {
        return Err(Failure::Usage(format!("--at {t}: the recording runs from {start} to {end} s")));
    }
    let mut view = View::serve(&a.view).map_err(|e| Failure::Usage(e.to_string()))?;
    view.publish_map(&map);
    tracing::info!(
        "replaying {} ({} frames, {start:.1} to {end:.1} s) at {}; Ctrl-C ends",
        path.display(),
        frames.len(),
        view.url()
    );
    let mut state = ReplayState { playing: !a.paused, speed: a.speed, start, end };
    let mut scene = Scene::new();
    let mut next = 0;
    let mut cursor = a.at.unwrap_or(start);
    let mut wall = Instant::now();
    loop {
        for cmd in view.commands() {
            match cmd {
                ViewCommand::Play => {
                    if cursor >= end {
                        (scene, next, cursor) = (Scene::new(), 0, start);
                    }
                    state.playing = true;
                }
                ViewCommand::Pause => state.playing = false,
                ViewCommand::Speed { speed } if SPEEDS.contains(&speed) => state.speed = speed,
                ViewCommand::Speed { .. } => {}
                ViewCommand::Seek { t } if t.is_finite() => {
                    // From the start again: trails, plans in force and open conflicts as they were at t.
                    (scene, next, cursor) = (Scene::new(), 0, t.clamp(start, end));
                }
                ViewCommand::Seek { .. } => {}
            }
        }
        let now = Instant::now();
        if state.playing {
            cursor = (cursor + now.duration_since(wall).as_secs_f64() * f64::from(state.speed)).min(end);
        }
        wall = now;
        while next < frames.len() && (frames[next].t <= cursor || next == 0) {
            scene.push(frames[next].clone());
            next += 1;
        }
        if cursor >= end {
            state.playing = false;
        }
        if view.wants() {
            let rtf = state.playing.then_some(state.speed);
            if let Some(s) = scene.snapshot(rtf, Some(state)) {
                view.publish(s);
            }
        }
        std::thread::sleep(TICK);
    }
}
