//! The figures of real runs: every file decodes, is the promised size, is not blank, shows each UAV's
//! colour, and the same run gives the same bytes.

use brain::NoClock;
use glam::DVec3;
use planner::PlannerKind;
use plots::{Figure, PlotError, Run, horizontal_distance};
use scenario::{BuildingSpec, Mission};
use world::{RunOptions, RunResult, run};

fn mission(name: &str) -> Mission {
    let path = format!("{}/../../configs/{name}", env!("CARGO_MANIFEST_DIR"));
    Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn as_run(r: &RunResult) -> Run<'_> {
    Run::new(&r.metrics, &r.recorder.samples)
}

/// Urban through the aggregation at 91 s and into the first tracking leg.
fn urban(planner: PlannerKind) -> (Mission, RunResult) {
    let m = mission("urban.toml");
    let opts = RunOptions { until: Some(100.0), ..RunOptions::new(planner, 5) };
    let r = run(m.clone(), opts, &NoClock, &mut |_| {}).unwrap();
    (m, r)
}

/// Decodes the PNG: (width, height, RGB bytes).
fn decode(f: &Figure) -> (u32, u32, Vec<u8>) {
    let mut reader = png::Decoder::new(std::io::Cursor::new(&f.png)).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", f.name);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn pixels_of(rgb: &[u8], c: [u8; 3]) -> usize {
    rgb.chunks_exact(3).filter(|p| *p == c).count()
}

const UAV_COLOURS: [[u8; 3]; 5] = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189]];

fn assert_drawn(f: &Figure, min_ink: f64) {
    let (w, h, rgb) = decode(f);
    assert!(w >= 800 && h >= 500, "{}: {w}x{h}", f.name);
    let ink = rgb.chunks_exact(3).filter(|p| *p != [255, 255, 255]).count() as f64 / (w * h) as f64;
    assert!(ink > min_ink, "{}: only {:.4} of the pixels are drawn", f.name, ink);
    assert!(f.svg.starts_with("<svg") && f.svg.trim_end().ends_with("</svg>"), "{}: not an SVG document", f.name);
    assert!(f.svg.contains("<text"), "{}: the SVG has no text", f.name);
}

#[test]
fn a_single_run_gives_every_figure_with_each_uav_drawn() {
    let (m, r) = urban(PlannerKind::TauG);
    let figs = plots::single(&m, &as_run(&r)).unwrap();
    let names: Vec<&str> = figs.iter().map(|f| f.name).collect();
    assert_eq!(names, ["tracks", "separation", "uav1", "buildings", "speeds", "tracking_cost"]);
    for f in &figs {
        assert_drawn(f, 0.01);
        assert!(!f.caption.is_empty());
    }
    // Each UAV's line appears in its colour where the figure has one line per UAV.
    for name in ["tracks", "buildings", "speeds"] {
        let (_, _, rgb) = decode(figs.iter().find(|f| f.name == name).unwrap());
        for (k, c) in UAV_COLOURS.iter().enumerate() {
            assert!(pixels_of(&rgb, *c) > 200, "{name}: UAV {} not drawn", k + 1);
        }
    }
    // The separation figure draws the four other UAVs, not the focus one.
    let (_, _, rgb) = decode(&figs[1]);
    let ids = r.metrics.ids();
    let focus = ids.iter().position(|&id| id == r.metrics.min_separation_at.unwrap().uavs[0]).unwrap();
    let drawn = UAV_COLOURS.iter().filter(|c| pixels_of(&rgb, **c) > 200).count();
    assert_eq!(drawn, 4, "focus UAV {} plus four others", focus + 1);
    // Buildings are on the map: footprints light grey, cross-sections at the flight altitude darker.
    let (_, _, rgb) = decode(&figs[0]);
    assert!(pixels_of(&rgb, [228, 228, 228]) > 500, "building footprints");
    assert!(pixels_of(&rgb, [190, 190, 190]) > 2000, "building cross-sections");
    // The first tracking leg began at 91 s: one bar.
    let legs = &r.metrics.cost.tracking_legs;
    assert_eq!(legs.len(), 1, "{legs:?}");
    assert!(figs[5].svg.contains("91–121 s straight") || figs[5].svg.contains("91&#8211;121"), "leg label");
}

#[test]
fn compare_puts_the_runs_side_by_side_and_adds_the_ratio() {
    let (m, a) = urban(PlannerKind::TauG);
    let (_, b) = urban(PlannerKind::Dmpc);
    let (a, b) = (as_run(&a), as_run(&b));
    let figs = plots::compare(&m, &a, &b).unwrap();
    let names: Vec<&str> = figs.iter().map(|f| f.name).collect();
    assert_eq!(names, ["tracks", "separation", "uav1", "buildings", "speeds", "cost_ratio"]);
    let single = plots::single(&m, &a).unwrap();
    for (two, one) in figs.iter().zip(&single).take(5) {
        assert_drawn(two, 0.01);
        let ((w2, h2, _), (w1, h1, _)) = (decode(two), decode(one));
        assert_eq!((w2, h2), (2 * w1, h1), "{}: two panels of the single size", two.name);
        assert!(two.svg.contains("tau-G DRHO") && two.svg.contains("DMPC"), "{}: both panels titled", two.name);
    }
    let ratio = &figs[5];
    assert_drawn(ratio, 0.01);
    assert!(ratio.svg.contains("whole mission") && ratio.svg.contains("all tracking"));
}

#[test]
fn the_same_run_draws_the_same_bytes() {
    let (m, r) = urban(PlannerKind::TauG);
    let a = plots::single(&m, &as_run(&r)).unwrap();
    let b = plots::single(&m, &as_run(&r)).unwrap();
    assert_eq!(a, b);
}

#[test]
fn a_mission_without_buildings_or_tracking_says_so() {
    let m = mission("crossing.toml");
    let r = run(m.clone(), RunOptions::new(PlannerKind::TauG, 3), &NoClock, &mut |_| {}).unwrap();
    let figs = plots::single(&m, &as_run(&r)).unwrap();
    let text = |name: &str| figs.iter().find(|f| f.name == name).unwrap().svg.clone();
    assert!(text("buildings").contains("no buildings in this mission"));
    assert!(text("tracking_cost").contains("no tracking tasks in this mission"));
    for f in &figs {
        assert_drawn(f, 0.002);
    }
}

#[test]
fn an_empty_run_is_an_error_not_a_panic() {
    let m = mission("crossing.toml");
    let r =
        run(m.clone(), RunOptions { until: Some(1.0), ..RunOptions::new(PlannerKind::TauG, 3) }, &NoClock, &mut |_| {})
            .unwrap();
    let empty = Run::new(&r.metrics, &[]);
    assert_eq!(plots::single(&m, &empty).unwrap_err(), PlotError::Empty { label: "tau-G DRHO" });
}

#[test]
fn horizontal_distance_follows_the_cross_section_at_altitude() {
    let cuboid =
        BuildingSpec::Cuboid { id: "A".into(), center: [0.0, 0.0], size: [10.0, 4.0], height: 30.0, yaw_deg: 90.0 };
    // Rotated 90°: 4 m along x, 10 m along y.
    assert!((horizontal_distance(&cuboid, DVec3::new(5.0, 0.0, -10.0)).unwrap() - 3.0).abs() < 1e-9);
    assert!((horizontal_distance(&cuboid, DVec3::new(0.0, 8.0, -10.0)).unwrap() - 3.0).abs() < 1e-9);
    assert_eq!(horizontal_distance(&cuboid, DVec3::new(0.0, 0.0, -10.0)), Some(0.0));
    assert_eq!(horizontal_distance(&cuboid, DVec3::new(0.0, 0.0, -31.0)), None, "above the roof");
    let cone = BuildingSpec::Cone { id: "C".into(), center: [0.0, 0.0], radius: 12.0, height: 35.0 };
    // At 20 m up the cone's radius is 12 (1 - 20/35) = 5.14 m.
    let d = horizontal_distance(&cone, DVec3::new(10.0, 0.0, -20.0)).unwrap();
    assert!((d - (10.0 - 12.0 * 15.0 / 35.0)).abs() < 1e-9, "{d}");
    let cyl = BuildingSpec::Cylinder { id: "Y".into(), center: [1.0, 1.0], radius: 2.0, height: 5.0 };
    assert!((horizontal_distance(&cyl, DVec3::new(1.0, 6.0, -1.0)).unwrap() - 3.0).abs() < 1e-9);
}

#[test]
fn a_mission_with_intruders_adds_their_figure_and_draws_their_tracks() {
    let m = mission("stress/intruder_corridor.toml");
    let n = m.uavs.len();
    let r = run(m.clone(), RunOptions::new(PlannerKind::TauG, n), &NoClock, &mut |_| {}).unwrap();
    let figs = plots::single(&m, &as_run(&r)).unwrap();
    let names: Vec<&str> = figs.iter().map(|f| f.name).collect();
    assert_eq!(names, ["tracks", "separation", "uav1", "buildings", "intruders", "speeds", "tracking_cost"]);
    let svg = |name: &str| figs.iter().find(|f| f.name == name).unwrap().svg.clone();
    assert!(svg("intruders").contains("intruder"), "titled");
    assert!(svg("tracks").contains("does not talk"), "the intruders' tracks are in the legend");
    for id in m.intruders.iter().map(|x| x.id.as_str()) {
        assert!(svg("tracks").contains(id), "intruder {id} labelled on the tracks");
    }
    for f in &figs {
        assert_drawn(f, 0.002);
    }
    let (_, _, rgb) = decode(figs.iter().find(|f| f.name == "tracks").unwrap());
    assert!(pixels_of(&rgb, [60, 60, 60]) > 50, "the intruder's dashed track is drawn");
}
