//! A results folder reads back into exactly what was written; damaged or foreign files are errors
//! that name the file (and line), never panics.

use std::path::PathBuf;

use app::store::{self, StoreError};
use brain::NoClock;
use planner::PlannerKind;
use results::SCHEMA_VERSION;
use scenario::Mission;
use world::{RunOptions, RunResult};

fn crossing(planner: PlannerKind) -> (Mission, RunResult) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/crossing.toml");
    let m = Mission::from_toml(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    let r = world::run(m.clone(), RunOptions::new(planner, 3), &NoClock, &mut |_| {}).unwrap();
    (m, r)
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("app-store-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_written_run_reads_back_exactly() {
    for planner in [PlannerKind::TauG, PlannerKind::Dmpc] {
        let (m, r) = crossing(planner);
        let dir = scratch(planner.as_str());
        store::write_run(&dir, &m, &r.metrics, &r.recorder.samples).unwrap();
        let back = store::read_run(&dir).unwrap();
        assert_eq!(back.metrics, r.metrics, "every field, every float to the bit");
        assert_eq!(back.samples, r.recorder.samples);
        assert_eq!(back.metrics.schema_version, SCHEMA_VERSION);
        for fig in ["tracks", "separation", "uav1", "buildings", "speeds", "tracking_cost"] {
            assert!(dir.join("plots").join(format!("{fig}.png")).exists(), "{fig}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn a_track_written_as_the_run_goes_is_the_track_written_at_once() {
    let (_, r) = crossing(PlannerKind::TauG);
    let samples = &r.recorder.samples;
    let ids = r.metrics.ids();
    let dir = scratch("appended");
    std::fs::create_dir_all(&dir).unwrap();
    let (whole, grown) = (dir.join("whole.csv"), dir.join("grown.csv"));
    store::write_track(&whole, &ids, samples).unwrap();
    let mut track = store::TrackWriter::create(&grown, &ids).unwrap();
    // Saves at uneven points, one with nothing new, as a run's partial results come.
    for cut in [0, 1, samples.len() / 3, samples.len() / 3, samples.len() - 1, samples.len()] {
        track.append(&samples[..cut]).unwrap();
        let on_disk = std::fs::read_to_string(&grown).unwrap();
        assert_eq!(on_disk.lines().count(), 1 + cut * ids.len(), "every sample so far, once");
    }
    drop(track);
    assert_eq!(std::fs::read(&grown).unwrap(), std::fs::read(&whole).unwrap());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_damaged_track_is_an_error_naming_the_file_and_line() {
    let (m, r) = crossing(PlannerKind::TauG);
    let dir = scratch("damaged");
    store::write_run(&dir, &m, &r.metrics, &r.recorder.samples).unwrap();
    let track = dir.join("track.csv");
    let good = std::fs::read_to_string(&track).unwrap();
    let lines: Vec<String> = good.lines().map(String::from).collect();
    type Damage = Box<dyn Fn(&mut Vec<String>)>;
    let cases: Vec<(Damage, &str)> = vec![
        (Box::new(|l| l[0] = "t,uav,x".to_string()), "track.csv:1: header"),
        (Box::new(|l| l[2] = l[2].replacen(',', ",x", 2)), "track.csv:3: `x"),
        (Box::new(|l| l[1] = l[1].replacen(",1,", ",9,", 1)), "track.csv:2: unknown UAV 9"),
        (Box::new(|l| l[2] = l[2].rsplit_once(',').unwrap().0.to_string()), "track.csv:3: 13 fields"),
        (Box::new(|l| l.swap(1, 2)), "track.csv:2: UAV 2 out of order"),
        (Box::new(|l| l.truncate(l.len() - 1)), "a sample lacks some of the UAVs"),
        (Box::new(|l| l.clear()), "track.csv: empty"),
    ];
    for (damage, expect) in cases {
        let mut l = lines.clone();
        damage(&mut l);
        let text = if l.is_empty() { String::new() } else { l.join("\n") + "\n" };
        std::fs::write(&track, text).unwrap();
        let e = store::read_run(&dir).unwrap_err().to_string();
        assert!(e.contains(expect), "{expect}: {e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn foreign_metrics_are_errors_naming_the_file() {
    let (m, r) = crossing(PlannerKind::TauG);
    let dir = scratch("metrics");
    store::write_run(&dir, &m, &r.metrics, &r.recorder.samples).unwrap();
    let path = dir.join("metrics.json");
    let good = std::fs::read_to_string(&path).unwrap();
    let v = SCHEMA_VERSION;
    let older = format!("schema version 1, this build reads {v} (written by an older");
    let newer = format!("schema version 99, this build reads {v} (written by a newer");
    let cases: [(String, &str); 5] = [
        ("{ not json".to_string(), "metrics.json: not valid JSON"),
        (good.replace(&format!("  \"schema_version\": {v},\n"), ""), &older),
        (good.replace(&format!("\"schema_version\": {v}"), "\"schema_version\": 99"), &newer),
        (
            good.replace("\"planner\": \"taug-drho\"", "\"planner\": \"astar\""),
            "metrics.json: not valid JSON: unknown variant `astar`",
        ),
        (good.replace("\"seed\": 1,", "\"seed\": 1, \"bogus\": 3,"), "unknown field `bogus`"),
    ];
    for (text, expect) in cases {
        std::fs::write(&path, text).unwrap();
        let e = store::read_metrics(&path).unwrap_err();
        assert!(e.to_string().contains(expect), "{expect}: {e}");
    }
    std::fs::remove_file(&path).unwrap();
    assert!(matches!(store::read_run(&dir), Err(StoreError::Io { .. })));
    assert!(store::read_run(&dir).unwrap_err().to_string().contains("metrics.json"));
    std::fs::remove_dir_all(&dir).ok();
}
