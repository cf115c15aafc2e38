//! What the programs show of a run as it goes: `run.mcap` (always, unless switched off) and the
//! live view (with `--view`), both fed the lockstep's frames.

use std::path::{Path, PathBuf};
use std::time::Instant;

use results::scene::{Frame, Scene, SceneMap};

use crate::recording::{self, Recording, RecordingError};
use crate::view::{View, ViewError};

#[derive(Debug, thiserror::Error)]
pub enum ShowError {
    #[error(transparent)]
    Recording(#[from] RecordingError),
    #[error(transparent)]
    View(#[from] ViewError),
}

/// The recording and the view of one run.
pub struct Show {
    record: Option<(std::fs::File, PathBuf)>,
    recording: Option<Recording>,
    view: Option<View>,
    scene: Scene,
    wall0: Option<(Instant, f64)>,
}

impl Show {
    /// Records into `out/run.mcap` when `record`; serves the view at `view` (`host:port`).
    pub fn new(out: &Path, record: bool, view: Option<&str>) -> Result<Show, ShowError> {
        let view = view.map(View::serve).transpose()?;
        let record = if record {
            let path = out.join(recording::FILE);
            Some((Recording::open(&path)?, path))
        } else {
            None
        };
        Ok(Show { record, recording: None, view, scene: Scene::new(), wall0: None })
    }

    /// Whether it takes frames at all.
    pub fn active(&self) -> bool {
        self.record.is_some() || self.recording.is_some() || self.view.is_some()
    }

    /// The view's address, when it serves one.
    pub fn url(&self) -> Option<String> {
        self.view.as_ref().map(View::url)
    }

    pub fn map(&mut self, map: &SceneMap) -> Result<(), ShowError> {
        if let Some((file, path)) = self.record.take() {
            self.recording = Some(Recording::start(file, &path, map)?);
        }
        if let Some(v) = &mut self.view {
            v.publish_map(map);
        }
        Ok(())
    }

    pub fn frame(&mut self, frame: Frame) {
        if let Some(r) = &mut self.recording {
            r.frame(&frame);
        }
        let Some(view) = &mut self.view else { return };
        let t = frame.t;
        self.scene.push(frame);
        let (w0, t0) = *self.wall0.get_or_insert((Instant::now(), t));
        if view.wants() {
            let wall = w0.elapsed().as_secs_f64();
            let rtf = (wall > 0.5).then(|| ((t - t0) / wall) as f32);
            if let Some(s) = self.scene.snapshot(rtf, None) {
                view.publish(s);
            }
        }
    }

    /// Completes the recording; returns its path.
    pub fn finish(self) -> Result<Option<PathBuf>, ShowError> {
        Ok(self.recording.map(Recording::finish).transpose()?)
    }
}
