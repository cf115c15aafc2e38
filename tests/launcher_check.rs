//! `launcher check` end to end: both reference configs are valid; broken ones exit 2 with the place and reason.

use std::process::Command;

fn check(path: &str) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["check", path])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("launcher runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A reference config's text (`configs/NAME`).
fn reference(name: &str) -> String {
    std::fs::read_to_string(format!("{}/configs/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// A folder of this test's own for the configs it writes.
fn scratch(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tauswarm-check-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `launcher check` on `text` written as `dir/name`.
fn check_text(dir: &std::path::Path, name: &str, text: &str) -> (Option<i32>, String, String) {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    check(path.to_str().unwrap())
}

#[test]
fn the_reference_configs_are_valid_and_summarized() {
    let (code, out, err) = check("configs/urban.toml");
    assert_eq!(code, Some(0), "{err}");
    for needle in [
        "configs/urban.toml: valid",
        "buildings (6)",
        "UAVs (5)",
        "233.83",
        "arc around (270, 130)",
        "linear (121 -> 141 s)",
        "climbs at most 2.1 m/s²: the vehicle's thrust-to-weight ratio is 1.35",
    ] {
        assert!(out.contains(needle), "{needle:?} missing from:\n{out}");
    }
    let (code, out, err) = check("configs/middle10.toml");
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("UAVs (10)") && out.contains("at 80 s"), "{out}");
}

/// Without the hand-over a UAV coming into range hears a neighbour's plan up to a sampling period
/// (and the radio's delay) later: `check` warns when the range cannot hold the distance closed
/// meanwhile and both stopping distances; the reference missions' 40 m can.
#[test]
fn a_radio_range_too_short_for_plans_heard_a_period_late_is_warned_about() {
    let (_, out, _) = check("configs/urban.toml");
    assert!(!out.contains("before each hears"), "{out}");
    let dir = scratch("range");
    let short = reference("urban.toml").replacen("r_comm = 40.0", "r_comm = 20.0", 1);
    let (code, out, err) = check_text(&dir, "short.toml", &short);
    assert_eq!(code, Some(0), "{err}");
    assert!(!out.contains("before each hears"), "19.5 m fit in 20: {out}");
    let shorter = reference("urban.toml").replacen("r_comm = 40.0", "r_comm = 15.0", 1);
    let (code, out, err) = check_text(&dir, "shorter.toml", &shorter);
    assert_eq!(code, Some(0), "a warning, not an error: {err}");
    assert!(
        out.contains("warning: two UAVs closing at 2 v_max cover 6 m before each hears the other's plan (sent every ts = 0.5 s, up to 0 s on the way) and need 13.5 m more to stop apart: 19.5 m in all, more than the radio's range 15 m"),
        "{out}"
    );
    let with = format!("{shorter}\n[comm]\nhand_over = true\n");
    let (_, out, _) = check_text(&dir, "handed.toml", &with);
    assert!(!out.contains("before each hears"), "the hand-over gives the plan at once: {out}");
}

#[test]
fn a_broken_config_exits_2_with_file_line_field_and_reason() {
    let dir = scratch("bad");
    let text = reference("urban.toml").replacen("start = [120.0, 190.0, -20.0]", "start = [270.0, 130.0, -20.0]", 1);
    let (code, out, err) = check_text(&dir, "bad.toml", &text);
    assert_eq!(code, Some(2));
    assert!(out.is_empty());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("bad.toml:") && err.contains("uav[4].start") && err.contains("inside building B5"), "{err}");
    let (code, _, err) = check(dir.join("missing.toml").to_str().unwrap());
    assert_eq!(code, Some(2));
    assert!(err.contains("missing.toml") && err.contains("cannot read"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn wind_and_intruders_are_summarized() {
    let dir = scratch("wind");
    let text = reference("intruders.toml")
        + "\n[disturbance]\nwind_mean = [3.0, 1.0, 0.0]\ngust_std = 1.5\nmass_error = 0.1\n";
    let (code, out, err) = check_text(&dir, "windy.toml", &text);
    assert_eq!(code, Some(0), "{err}");
    for needle in
        ["disturbance: wind (3, 1, 0) m/s with 1.5 m/s gusts", "off by 0.1", "intruder courier", "intruder express"]
    {
        assert!(out.contains(needle), "{needle:?} missing from:\n{out}");
    }
    let (_, calm, _) = check("configs/urban.toml");
    assert!(!calm.contains("disturbance"), "the ideal world says nothing: {calm}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sensing_only_faster_than_the_sensor_sees_to_stop_is_warned() {
    let dir = scratch("stop");
    let fast = reference("urban.toml").replacen("v_max = 6.0 ", "v_max = 12.0 ", 1);
    let blind = if fast.contains("\n[planner]\n") {
        fast.replacen("\n[planner]\n", "\n[planner]\nuse_map = false\n", 1)
    } else {
        format!("{fast}\n[planner]\nuse_map = false\n")
    };
    let warned = "warning: sensing only, and at v_max the UAV needs";
    for (name, text, warns) in [("map.toml", fast.clone(), false), ("blind.toml", blind, true)] {
        let (code, out, err) = check_text(&dir, name, &text);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(out.contains(warned), warns, "{name}:\n{out}");
        // Urban's three legs round a building are named as a risk only to a UAV without the map.
        let late = "warning: sensing only: 3 leg(s) above go round buildings the UAVs do not know";
        assert_eq!(out.contains(late), warns, "{name}:\n{out}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_narrow_sensor_is_summarized_and_warned_about_with_intruders() {
    let dir = scratch("fov");
    let text = format!("{}\n[sensor]\nfov_deg = 90.0\nmiss = 0.1\n", reference("intruders.toml"));
    let (code, out, err) = check_text(&dir, "narrow.toml", &text);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("sensor: 36 rays, field of view 90°"), "{out}");
    assert!(out.contains("10 % of returns missed"), "{out}");
    assert!(out.contains("warning: the sensor's field of view is 90°: an intruder"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}
