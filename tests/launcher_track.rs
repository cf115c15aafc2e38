//! `launcher track` end to end: the vehicle flies the reference segments within centimetres.

use std::process::Command;

fn track(args: &[&str]) -> (Option<i32>, serde_json::Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_launcher")).arg("track").args(args).output().expect("launcher runs");
    let json = serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
    (out.status.code(), json, String::from_utf8_lossy(&out.stderr).into_owned())
}

fn assert_flyable(report: &serde_json::Value) {
    let f = |k: &str| report[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {report}"));
    assert!(f("rms_position_error_m") < 0.10, "{report}");
    assert!(f("arrival_position_error_m") < 0.05, "{report}");
    assert!(f("arrival_velocity_error_mps") < 0.05, "{report}");
    assert_eq!(f("rotor_saturated_fraction"), 0.0, "{report}");
    assert!(f("max_rotor_speed_rad_s") <= 1000.0);
    assert!(f("max_position_error_m") >= f("rms_position_error_m"));
}

#[test]
fn the_paper_example_in_3d_is_flyable() {
    for k in ["0.1,0.1,0.1", "0.4,0.4,0.4"] {
        let (code, report, err) = track(&[
            "--p0",
            "0,0,-20",
            "--v0",
            "-0.4,-0.4,0.4",
            "--pT",
            "5,5,-25",
            "--vT",
            "0.1,0.1,-0.1",
            "--T",
            "10",
            "--k",
            k,
            "--json",
        ]);
        assert_eq!(code, Some(0), "{err}");
        assert_flyable(&report);
    }
}

#[test]
fn fifty_metres_in_twenty_seconds_ending_at_two_metres_per_second_is_flyable() {
    let (code, report, err) = track(&[
        "--p0",
        "0,0,-20",
        "--v0",
        "0,0,0",
        "--pT",
        "50,0,-20",
        "--vT",
        "2,0,0",
        "--T",
        "20",
        "--k",
        "0.3,0.3,0.3",
        "--json",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert_flyable(&report);
}

#[test]
fn unflyable_or_invalid_input_exits_2() {
    let base = ["--p0", "0,0,-20", "--v0", "0,0,0", "--pT", "50,0,-20", "--vT", "2,0,0", "--T", "20"];
    for (extra, needle) in [
        (&["--k", "0.6,0.3,0.3"][..], "kx = 0.6 is not flyable"),
        (&["--k", "0.3,0.3,0.3", "--physics-step", "0"][..], "--physics-step"),
        (&["--k", "0.3,0.3"][..], "--k"),
    ] {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let (code, _, err) = track(&args);
        assert_eq!(code, Some(2), "{extra:?}");
        assert!(err.contains(needle), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}
