//! `run.mcap`: a run recorded for Foxglove (scene, transforms, per-UAV series, events) with the
//! project's own frames beside them, which `launcher replay` reads back into the same types.
//!
//! Channels (times are simulated time, ns from the mission's start; the `world` frame is east,
//! north, up):
//! - `/scene` (`foxglove.SceneUpdate`): buildings once; every instant each UAV as a sphere of
//!   R_safe coloured by its state, open conflicts; the radio links every second; each plan as it starts;
//! - `/tf` (`foxglove.FrameTransform`): `world` to `uav<id>` for every UAV, every instant;
//! - `/uav/<id>/stats` (JSON): speed, closest neighbour, tracking error, for the Plot panel;
//! - `/events` (`foxglove.Log`): replans with their reason, arrivals, unresolved conflicts,
//!   lost agents, collisions;
//! - `/tauswarm/map` and `/tauswarm/frame` (JSON): `results::scene::SceneMap` once and a
//!   `results::scene::Frame` per instant.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, LinePrimitive, Log, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector3, line_primitive, log,
};
use foxglove::{Channel, Context, McapWriteOptions, McapWriterHandle, RawChannel, Schema};
use results::scene::{ConflictMark, Frame, P3, SceneMap, UavState};
use scenario::BuildingSpec;
use serde::Serialize;

/// The file's name in a run folder.
pub const FILE: &str = "run.mcap";
pub const FRAME_TOPIC: &str = "/tauswarm/frame";
pub const MAP_TOPIC: &str = "/tauswarm/map";

#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{path}: {source}")]
    Write { path: PathBuf, source: foxglove::FoxgloveError },
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not an MCAP recording: {source}")]
    Mcap { path: PathBuf, source: mcap::McapError },
    #[error("{path}: {topic} at {t_ns} ns: {source}")]
    Decode { path: PathBuf, topic: String, t_ns: u64, source: serde_json::Error },
    #[error("{path}: no {MAP_TOPIC} message: not a tauswarm recording")]
    NoMap { path: PathBuf },
}

/// A recording being written.
pub struct Recording {
    path: PathBuf,
    _ctx: Arc<Context>,
    writer: Option<McapWriterHandle<BufWriter<File>>>,
    scene: Channel<SceneUpdate>,
    tf: Channel<FrameTransform>,
    events: Channel<Log>,
    map: Arc<RawChannel>,
    frames: Arc<RawChannel>,
    stats: BTreeMap<u32, Arc<RawChannel>>,
    r_safe: f64,
    /// Open conflicts, as a view shows them.
    open: Vec<ConflictMark>,
}

/// The per-UAV numbers of `/uav/<id>/stats`.
#[derive(Debug, Serialize)]
struct Stats {
    speed: f32,
    closest: Option<f32>,
    tracking_error: f32,
}

const STATS_SCHEMA: &str = r#"{"type":"object","properties":{"speed":{"type":"number"},"closest":{"type":["number","null"]},"tracking_error":{"type":"number"}}}"#;

fn json_channel(
    ctx: &Arc<Context>,
    topic: &str,
    name: &str,
    schema: &'static str,
) -> Result<Arc<RawChannel>, foxglove::FoxgloveError> {
    ctx.channel_builder(topic)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", schema.as_bytes()))
        .build_raw()
}

impl Recording {
    /// Creates (or replaces) `path`, to be started with [`Recording::start`].
    pub fn open(path: &Path) -> Result<File, RecordingError> {
        File::create(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })
    }

    /// Starts the recording in `file` (from [`Recording::open`] on `path`) with the run's map.
    pub fn start(file: File, path: &Path, map: &SceneMap) -> Result<Recording, RecordingError> {
        let err = |source| RecordingError::Write { path: path.to_path_buf(), source };
        let ctx = Context::new();
        // Uncompressed: the compression features build C libraries (see ARCHITECTURE.md).
        let options = McapWriteOptions::new().compression(None);
        let writer = ctx.mcap_writer_with_options(options).create(BufWriter::new(file)).map_err(err)?;
        let scene = ctx.channel_builder("/scene").build::<SceneUpdate>();
        let tf = ctx.channel_builder("/tf").build::<FrameTransform>();
        let events = ctx.channel_builder("/events").build::<Log>();
        let map_ch = json_channel(&ctx, MAP_TOPIC, "tauswarm.SceneMap", r#"{"type":"object"}"#).map_err(err)?;
        let frames = json_channel(&ctx, FRAME_TOPIC, "tauswarm.Frame", r#"{"type":"object"}"#).map_err(err)?;
        let mut stats = BTreeMap::new();
        for u in &map.uavs {
            let topic = format!("/uav/{}/stats", u.id);
            stats.insert(u.id, json_channel(&ctx, &topic, "tauswarm.UavStats", STATS_SCHEMA).map_err(err)?);
        }
        let rec = Recording {
            path: path.to_path_buf(),
            _ctx: ctx,
            writer: Some(writer),
            scene,
            tf,
            events,
            map: map_ch,
            frames,
            stats,
            r_safe: f64::from(map.r_safe),
            open: Vec::new(),
        };
        rec.map.log_with_meta(&json(map), at(0.0));
        rec.scene.log_with_time(&SceneUpdate { deletions: vec![], entities: buildings(map) }, 0u64);
        Ok(rec)
    }

    /// One instant.
    pub fn frame(&mut self, frame: &Frame) {
        let ns = nanos(frame.t);
        self.frames.log_with_meta(&json(frame), at(frame.t));
        let mut entities: Vec<SceneEntity> = frame
            .uavs
            .iter()
            .map(|u| SceneEntity {
                frame_id: "world".into(),
                id: format!("uav/{}", u.id),
                spheres: vec![SpherePrimitive {
                    pose: Some(pose(u.p)),
                    size: Some(scalar(2.0 * self.r_safe)),
                    color: Some(state_color(u.state)),
                }],
                texts: vec![TextPrimitive {
                    pose: Some(pose([u.p[0], u.p[1], u.p[2] - self.r_safe as f32 - 0.5])),
                    billboard: true,
                    font_size: 14.0,
                    scale_invariant: true,
                    color: Some(rgba(1.0, 1.0, 1.0, 1.0)),
                    text: u.id.to_string(),
                }],
                ..Default::default()
            })
            .collect();
        for plan in &frame.plans {
            entities.push(SceneEntity {
                frame_id: "world".into(),
                id: format!("plan/{}", plan.uav),
                lines: vec![line(&plan.points, rgba(0.3, 0.7, 1.0, 0.9), 0.15)],
                ..Default::default()
            });
        }
        if let Some(pairs) = &frame.links {
            let by_id: BTreeMap<u32, P3> = frame.uavs.iter().map(|u| (u.id, u.p)).collect();
            // Replaced when the frame takes them again (every second).
            let link_points: Vec<P3> =
                pairs.iter().filter_map(|[a, b]| Some([*by_id.get(a)?, *by_id.get(b)?])).flatten().collect();
            let mut links = line(&link_points, rgba(0.6, 0.6, 0.6, 0.35), 0.05);
            links.r#type = line_primitive::Type::LineList as i32;
            entities.push(SceneEntity {
                frame_id: "world".into(),
                id: "links".into(),
                lines: vec![links],
                ..Default::default()
            });
        }
        self.open.retain(|c| c.open_at(frame.t));
        self.open.extend(frame.conflicts.iter().copied());
        let open = &self.open;
        entities.push(SceneEntity {
            frame_id: "world".into(),
            id: "conflicts".into(),
            spheres: open
                .iter()
                .map(|c| SpherePrimitive {
                    pose: Some(pose(c.at)),
                    size: Some(scalar(2.0 * self.r_safe)),
                    color: Some(rgba(1.0, 0.1, 0.1, 0.5)),
                })
                .collect(),
            ..Default::default()
        });
        entities.push(SceneEntity {
            frame_id: "world".into(),
            id: "bodies".into(),
            spheres: frame
                .bodies
                .iter()
                .map(|b| SpherePrimitive {
                    pose: Some(pose(b.p)),
                    size: Some(scalar(f64::from(2.0 * b.radius.max(0.3)))),
                    color: Some(rgba(1.0, 0.6, 0.0, 0.8)),
                })
                .collect(),
            ..Default::default()
        });
        self.scene.log_with_time(&SceneUpdate { deletions: vec![], entities }, ns);
        for u in &frame.uavs {
            let [x, y, z] = enu(u.p);
            self.tf.log_with_time(
                &FrameTransform {
                    timestamp: Some(stamp(frame.t)),
                    parent_frame_id: "world".into(),
                    child_frame_id: format!("uav{}", u.id),
                    translation: Some(Vector3 { x, y, z }),
                    rotation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
                },
                ns,
            );
            if let Some(ch) = self.stats.get(&u.id) {
                let s = Stats { speed: u.speed(), closest: u.closest, tracking_error: u.tracking_error };
                ch.log_with_meta(&json(&s), at(frame.t));
            }
        }
        for e in &frame.events {
            let level = if e.is_warning() { log::Level::Warning } else { log::Level::Info };
            self.events.log_with_time(
                &Log {
                    timestamp: Some(stamp(frame.t)),
                    level: level as i32,
                    message: e.text(),
                    name: format!("uav{}", e.uav()),
                    file: String::new(),
                    line: 0,
                },
                ns,
            );
        }
    }

    /// Writes the file's end; the recording is complete only after this.
    pub fn finish(mut self) -> Result<PathBuf, RecordingError> {
        if let Some(w) = self.writer.take() {
            w.close().map_err(|source| RecordingError::Write { path: self.path.clone(), source })?;
        }
        Ok(self.path.clone())
    }
}

/// A recording read back: the map and every frame, in time order.
#[derive(Debug, Clone)]
pub struct Recorded {
    pub map: SceneMap,
    pub frames: Vec<Frame>,
}

/// Reads the project's own channels of `path` back.
pub fn read(path: &Path) -> Result<Recorded, RecordingError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
    let mut map = None;
    let mut frames = Vec::new();
    let stream =
        mcap::MessageStream::new(&bytes).map_err(|source| RecordingError::Mcap { path: path.to_path_buf(), source })?;
    for msg in stream {
        let msg = msg.map_err(|source| RecordingError::Mcap { path: path.to_path_buf(), source })?;
        let topic = msg.channel.topic.as_str();
        let decode = |source| RecordingError::Decode {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            t_ns: msg.log_time,
            source,
        };
        if topic == MAP_TOPIC {
            map = Some(serde_json::from_slice::<SceneMap>(&msg.data).map_err(decode)?);
        } else if topic == FRAME_TOPIC {
            frames.push(serde_json::from_slice::<Frame>(&msg.data).map_err(decode)?);
        }
    }
    let map = map.ok_or_else(|| RecordingError::NoMap { path: path.to_path_buf() })?;
    frames.sort_by(|a, b| a.t.total_cmp(&b.t));
    Ok(Recorded { map, frames })
}

fn json<T: Serialize>(value: &T) -> Vec<u8> {
    // The project's own types serialize without fail (no maps with non-string keys).
    serde_json::to_vec(value).unwrap_or_default()
}

fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

fn at(t: f64) -> foxglove::PartialMetadata {
    foxglove::PartialMetadata { log_time: Some(nanos(t)) }
}

fn stamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// North, east, down to east, north, up.
fn enu(p: P3) -> [f64; 3] {
    [f64::from(p[1]), f64::from(p[0]), -f64::from(p[2])]
}

fn point(p: P3) -> Point3 {
    let [x, y, z] = enu(p);
    Point3 { x, y, z }
}

fn pose(p: P3) -> Pose {
    let [x, y, z] = enu(p);
    Pose { position: Some(Vector3 { x, y, z }), orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }) }
}

fn scalar(d: f64) -> Vector3 {
    Vector3 { x: d, y: d, z: d }
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

fn line(points: &[P3], color: Color, thickness: f64) -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineStrip as i32,
        pose: Some(pose([0.0; 3])),
        thickness,
        scale_invariant: false,
        points: points.iter().map(|&p| point(p)).collect(),
        color: Some(color),
        colors: vec![],
        indices: vec![],
    }
}

/// The colours the live page uses too.
fn state_color(s: UavState) -> Color {
    match s {
        UavState::Waiting => rgba(0.6, 0.6, 0.6, 0.6),
        UavState::Flying => rgba(0.2, 0.8, 0.3, 0.6),
        UavState::Replanning => rgba(0.2, 0.5, 1.0, 0.7),
        UavState::Conflict => rgba(1.0, 0.2, 0.2, 0.8),
        UavState::Holding => rgba(1.0, 0.7, 0.0, 0.8),
        UavState::Arrived => rgba(0.7, 0.7, 0.9, 0.6),
    }
}

/// The buildings, standing on the ground (yaw about the vertical; a cone is a cylinder with no top).
fn buildings(map: &SceneMap) -> Vec<SceneEntity> {
    let color = rgba(0.55, 0.55, 0.6, 0.9);
    map.buildings
        .iter()
        .map(|b| {
            let [cx, cy] = b.center();
            let h = b.height();
            let centre = Vector3 { x: cy, y: cx, z: h / 2.0 };
            let mut e =
                SceneEntity { frame_id: "world".into(), id: format!("building/{}", b.id()), ..Default::default() };
            match *b {
                BuildingSpec::Cuboid { size, yaw_deg, .. } => {
                    // Yaw is about z down from north; in east-north-up it turns the other way.
                    let half = -yaw_deg.to_radians() / 2.0;
                    e.cubes.push(CubePrimitive {
                        pose: Some(Pose {
                            position: Some(centre),
                            orientation: Some(Quaternion { x: 0.0, y: 0.0, z: half.sin(), w: half.cos() }),
                        }),
                        size: Some(Vector3 { x: size[1], y: size[0], z: h }),
                        color: Some(color),
                    });
                }
                BuildingSpec::Cone { radius, .. } | BuildingSpec::Cylinder { radius, .. } => {
                    let top = if matches!(b, BuildingSpec::Cone { .. }) { 0.0 } else { 1.0 };
                    e.cylinders.push(CylinderPrimitive {
                        pose: Some(Pose {
                            position: Some(centre),
                            orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
                        }),
                        size: Some(Vector3 { x: 2.0 * radius, y: 2.0 * radius, z: h }),
                        bottom_scale: 1.0,
                        top_scale: top,
                        color: Some(color),
                    });
                }
            }
            e
        })
        .collect()
}
