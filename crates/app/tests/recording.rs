//! `run.mcap` as an independent reader (the `mcap` crate) sees it: Foxglove's schemas on the
//! documented channels, a message per instant (and per UAV), simulated time from 0 to the end;
//! the project's frames read back into the same values; watching changes nothing that flies.

use std::collections::BTreeMap;
use std::path::PathBuf;

use app::recording;
use app::show::Show;
use brain::NoClock;
use foxglove::Decode;
use foxglove::messages::{FrameTransform, Log, SceneUpdate};
use planner::PlannerKind;
use results::scene::{Frame, SceneMap};
use scenario::Mission;
use world::{RunOptions, Watch};

fn mission(name: &str) -> Mission {
    let path = format!("{}/../../configs/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("app-rec-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Records through `Show` and keeps every frame it was handed.
struct Both {
    show: Show,
    map: Option<SceneMap>,
    frames: Vec<Frame>,
}

impl Watch for Both {
    fn wants_frames(&self) -> bool {
        true
    }
    fn map(&mut self, map: SceneMap) {
        self.show.map(&map).unwrap();
        self.map = Some(map);
    }
    fn frame(&mut self, frame: Frame) {
        self.frames.push(frame.clone());
        self.show.frame(frame);
    }
}

#[derive(Debug, Default)]
struct Topic {
    schema: String,
    encoding: String,
    messages: usize,
    first: u64,
    last: u64,
}

#[test]
fn a_recording_has_foxglove_channels_every_instant_and_reads_back_into_the_same_frames() {
    let m = mission("crossing");
    let dir = scratch("crossing");
    let mut watch = Both { show: Show::new(&dir, true, None).unwrap(), map: None, frames: vec![] };
    let opts = RunOptions::new(PlannerKind::TauG, 3);
    let watched = world::run_watched(m.clone(), opts, &NoClock, &mut watch).unwrap();
    let path = watch.show.finish().unwrap().unwrap();
    assert_eq!(path, dir.join("run.mcap"));

    // Watching changes nothing that flies.
    let plain = world::run(m.clone(), opts, &NoClock, &mut |_| {}).unwrap();
    assert_eq!(plain.recorder.samples, watched.recorder.samples);
    assert_eq!(plain.metrics.min_separation_m, watched.metrics.min_separation_m);

    let bytes = std::fs::read(&path).unwrap();
    let mut topics: BTreeMap<String, Topic> = BTreeMap::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let t = topics.entry(msg.channel.topic.clone()).or_default();
        if t.messages == 0 {
            t.first = msg.log_time;
            t.schema = msg.channel.schema.as_ref().map(|s| format!("{} ({})", s.name, s.encoding)).unwrap_or_default();
            t.encoding = msg.channel.message_encoding.clone();
        }
        t.messages += 1;
        t.last = t.last.max(msg.log_time);
        // Foxglove decodes what the SDK wrote: every protobuf message decodes as its schema.
        match msg.channel.topic.as_str() {
            "/scene" => {
                let u = SceneUpdate::decode(&msg.data[..]).unwrap();
                let uavs: Vec<_> = u.entities.iter().filter(|e| e.id.starts_with("uav/")).collect();
                if msg.log_time > 0 || !uavs.is_empty() {
                    assert_eq!(uavs.len(), 3, "a sphere per UAV at {} ns", msg.log_time);
                    let size = uavs[0].spheres[0].size.unwrap();
                    assert_eq!(size.x, 2.0 * m.config.params.r_safe, "the PAZ's diameter");
                    assert!(uavs.iter().all(|e| e.frame_id == "world"));
                }
            }
            "/tf" => {
                let tf = FrameTransform::decode(&msg.data[..]).unwrap();
                assert!(tf.parent_frame_id == "world" && tf.child_frame_id.starts_with("uav"), "{tf:?}");
            }
            "/events" => {
                let log = Log::decode(&msg.data[..]).unwrap();
                assert!(!log.message.is_empty() && log.name.starts_with("uav"));
            }
            _ => {}
        }
    }
    let instants = watch.frames.len();
    let end = watch.frames.last().unwrap().t;
    assert!(instants > 100, "{instants} instants");
    let expect = [
        ("/scene", "foxglove.SceneUpdate (protobuf)", "protobuf", instants + 1),
        ("/tf", "foxglove.FrameTransform (protobuf)", "protobuf", instants * 3),
        ("/uav/1/stats", "tauswarm.UavStats (jsonschema)", "json", instants),
        ("/uav/3/stats", "tauswarm.UavStats (jsonschema)", "json", instants),
        ("/tauswarm/map", "tauswarm.SceneMap (jsonschema)", "json", 1),
        ("/tauswarm/frame", "tauswarm.Frame (jsonschema)", "json", instants),
    ];
    for (topic, schema, encoding, count) in expect {
        let t = topics.get(topic).unwrap_or_else(|| panic!("no {topic} in {:?}", topics.keys()));
        assert_eq!((t.schema.as_str(), t.encoding.as_str(), t.messages), (schema, encoding, count), "{topic}");
        assert_eq!(t.first, 0, "{topic} starts at the mission's start");
    }
    assert_eq!(topics["/tauswarm/frame"].last, (end * 1e9).round() as u64, "and ends at its end");
    let events = &topics["/events"];
    assert_eq!(events.schema, "foxglove.Log (protobuf)");
    let logged: usize = watch.frames.iter().map(|f| f.events.len()).sum();
    assert_eq!(events.messages, logged);
    assert!(watch.frames.iter().flat_map(|f| &f.events).any(|e| matches!(e, results::scene::Event::Arrived { .. })));

    let back = recording::read(&path).unwrap();
    assert_eq!(Some(back.map), watch.map);
    assert_eq!(back.frames, watch.frames, "every frame, as written");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_damaged_or_foreign_file_is_an_error_naming_it() {
    let dir = scratch("bad");
    let path = dir.join("run.mcap");
    std::fs::write(&path, b"not an mcap file at all").unwrap();
    let e = recording::read(&path).unwrap_err().to_string();
    assert!(e.contains("run.mcap") && e.contains("not an MCAP recording"), "{e}");
    let e = recording::read(&dir.join("missing.mcap")).unwrap_err().to_string();
    assert!(e.contains("missing.mcap"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
