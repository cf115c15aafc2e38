//! Every program explains itself: `--help` works (which also runs clap's consistency checks).

use std::process::{Command, Output};

/// The launcher run from the repository's root with `args`, to its end.
fn launcher(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_launcher")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

/// Its exit code and standard error.
fn launcher_stderr(args: &[&str]) -> (Option<i32>, String) {
    let out = launcher(args);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn every_program_has_help() {
    for (bin, needle) in [
        (env!("CARGO_BIN_EXE_launcher"), "--uavs"),
        (env!("CARGO_BIN_EXE_world-sim"), "--mission-id"),
        (env!("CARGO_BIN_EXE_agent"), "--id"),
    ] {
        let out = Command::new(bin).arg("--help").output().unwrap();
        assert!(out.status.success(), "{bin}: {}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        for flag in [needle, "--connect", "--listen"] {
            if bin.ends_with("launcher") && flag != needle {
                continue;
            }
            assert!(text.contains(flag), "{bin} --help lacks {flag}:\n{text}");
        }
    }
}

#[test]
fn an_unknown_uav_id_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_agent"))
        .args(["--id", "42", "configs/urban.toml"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--id 42") && err.contains("[1, 2, 3, 4, 5]"), "{err}");
}

#[test]
fn the_dmpc_baseline_runs_and_says_so() {
    let dir = std::env::temp_dir().join(format!("tauswarm-dmpc-{}", std::process::id()));
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args(["--uavs", "3", "configs/crossing.toml", "--planner", "dmpc", "--out", dir.to_str().unwrap()])
            .args(extra)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let out = run(&["--in-process"]);
    assert!(out.status.code().is_some_and(|c| c == 0 || c == 1), "completed, safely or not");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["planner"], "dmpc");
    assert!(String::from_utf8_lossy(&out.stdout).contains("(dmpc, in-process"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compare_writes_both_runs_the_comparison_the_report_and_the_plots() {
    // As processes over Zenoh (the default) and in process.
    for (mode, extra) in [("multi-process", None), ("in-process", Some("--in-process"))] {
        let dir = std::env::temp_dir().join(format!("tauswarm-compare-{mode}-{}", std::process::id()));
        let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args(["compare", "configs/crossing.toml", "--no-weather", "--out", dir.to_str().unwrap()])
            .args(extra)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{mode}: {}", String::from_utf8_lossy(&out.stderr));
        let mut files: Vec<String> = [
            "comparison.json",
            "report.md",
            "taug/metrics.json",
            "dmpc/metrics.json",
            "taug/track.csv",
            "dmpc/track.csv",
        ]
        .map(String::from)
        .to_vec();
        for fig in ["tracks", "separation", "uav1", "buildings", "speeds"] {
            for folder in ["plots", "taug/plots", "dmpc/plots"] {
                files.extend(["png", "svg"].map(|ext| format!("{folder}/{fig}.{ext}")));
            }
        }
        files.extend(
            ["plots/cost_ratio.png", "taug/plots/tracking_cost.png", "dmpc/plots/tracking_cost.svg"].map(String::from),
        );
        for f in &files {
            let bytes = std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{mode}: {f}: {e}"));
            if f.ends_with(".png") {
                assert!(
                    bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() > 5000,
                    "{mode}: {f} is not a drawn PNG"
                );
            }
        }
        let c: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("comparison.json")).unwrap()).unwrap();
        assert_eq!(c["mode"], mode);
        assert_eq!(c["taug"]["planner"], "taug-drho");
        assert_eq!(c["dmpc"]["planner"], "dmpc");
        assert_eq!(c["dmpc_timed"]["planner"], "dmpc-timed");
        assert!(dir.join("dmpc-timed/metrics.json").exists(), "{mode}: the timed DMPC's run");
        assert!(c["ratios"]["cost_total"].is_number() && c["ratios_timed"]["cost_total"].is_number());
        let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
        for part in
            ["Table 6", "Table 7", "Table 8", "Cost ratio", "Which planner", "](plots/tracks.png)", "timed DMPC beside"]
        {
            assert!(report.contains(part), "{mode}: {part}");
        }
        // The report's numbers are the runs' numbers.
        let sep = c["taug"]["min_separation_m"].as_f64().unwrap();
        assert!(report.contains(&format!("{sep:.3} m")), "{report}");
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn compare_over_seeds_reports_the_spread_of_every_metric() {
    let dir = std::env::temp_dir().join(format!("tauswarm-compare-seeds-{}", std::process::id()));
    let cfg = dir.join("windy.toml");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(format!("{}/configs/crossing.toml", env!("CARGO_MANIFEST_DIR"))).unwrap()
        + "\n[disturbance]\nwind_mean = [2.0, 0.0, 0.0]\ngust_std = 1.0\nposition_noise_std = 0.05\n";
    std::fs::write(&cfg, text).unwrap();
    let compare = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args(["compare", cfg.to_str().unwrap(), "--in-process", "--seed", "5", "--no-weather"])
            .args(["--out", dir.to_str().unwrap()])
            .args(extra)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let out = compare(&["--seeds", "3"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for seed in [6, 7] {
        for planner in ["taug", "dmpc", "dmpc-timed"] {
            assert!(dir.join(format!("seeds/{seed}/{planner}/metrics.json")).exists(), "seed {seed} {planner}");
        }
    }
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("comparison.json")).unwrap()).unwrap();
    assert_eq!(c["across_seeds"]["seeds"], serde_json::json!([5, 6, 7]));
    let rows = c["across_seeds"]["rows"].as_array().unwrap();
    let worst = rows.iter().find(|r| r["metric"] == "worst_arrival_position").unwrap();
    let taug = &worst["sides"][0];
    assert_eq!(taug["runs"], 3);
    assert_eq!(worst["sides"].as_array().map(Vec::len), Some(3), "tau-G, DMPC and timed DMPC");
    assert!(taug["min"].as_f64() <= taug["mean"].as_f64() && taug["mean"].as_f64() <= taug["max"].as_f64());
    assert!(taug["std"].as_f64().unwrap() > 0.0, "the seeds' gusts differ: {worst}");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("## Across 3 seeds") && report.contains("seeds 5, 6, 7"), "{report}");
    assert!(report.contains("planner, every tick, per UAV-second"), "{report}");
    let bad = compare(&["--seeds", "0"]);
    assert_eq!(bad.status.code(), Some(2), "{}", String::from_utf8_lossy(&bad.stderr));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--seeds"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compare_adds_the_weather_table_by_default() {
    let dir = std::env::temp_dir().join(format!("tauswarm-compare-weather-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["compare", "configs/crossing.toml", "--in-process", "--out", dir.to_str().unwrap()])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("comparison.json")).unwrap()).unwrap();
    let rows = c["weather"].as_array().unwrap();
    assert_eq!(rows.len(), 9, "three conditions, three planners");
    for (conditions, planner, folder) in [("light", "dmpc-timed", "dmpc-timed"), ("strong", "taug-drho", "taug")] {
        assert!(
            rows.iter().any(|r| r["conditions"] == conditions && r["planner"] == planner),
            "{conditions} {planner}"
        );
        let seed = c["seed"].as_u64().unwrap();
        assert!(dir.join(format!("weather/{conditions}/{seed}/{folder}/metrics.json")).exists());
    }
    let calm = rows.iter().find(|r| r["conditions"] == "as_configured" && r["planner"] == "taug-drho").unwrap();
    assert_eq!(calm["worst_arrival_position_m"]["max"], c["taug"]["arrivals"][0]["max_position_error_m"]);
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("## Under wind and sensor noise") && report.contains("strong (5 m/s wind"), "{report}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn generate_writes_a_config_check_accepts_and_refuses_what_it_cannot_make() {
    let dir = std::env::temp_dir().join(format!("tauswarm-generate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let launcher = env!("CARGO_BIN_EXE_launcher");
    for kind in ["swap", "grid", "forest", "corridor", "city", "maze"] {
        let file = dir.join(format!("{kind}.toml"));
        let out = Command::new(launcher)
            .args(["generate", kind, "--uavs", "7", "--seed", "3", "--out", file.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(out.status.success(), "{kind}: {}", String::from_utf8_lossy(&out.stderr));
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.starts_with(&format!("# Generated by `launcher generate {kind} --uavs 7 --seed 3`")), "{text}");
        let check = Command::new(launcher).args(["check", file.to_str().unwrap()]).output().unwrap();
        assert!(check.status.success(), "{kind}: {}", String::from_utf8_lossy(&check.stderr));
    }
    for (args, needle) in [
        (vec!["generate", "swap", "--uavs", "1"], "--uavs 1"),
        (vec!["generate", "grid", "--uavs", "0"], "--uavs 0"),
        (vec!["generate", "grid", "--uavs", "5", "--shell"], "--shell"),
        (vec!["generate", "tree", "--uavs", "5"], "tree"),
    ] {
        let out = Command::new(launcher).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_and_view_refuse_what_they_cannot_serve_with_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("tauswarm-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let launcher = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let d = dir.to_str().unwrap();
    let (code, err) = launcher(&["replay", d]);
    assert_eq!(code, Some(2));
    assert!(err.contains("run.mcap") && err.contains("no recording"), "{err}");
    std::fs::write(dir.join("run.mcap"), b"garbage").unwrap();
    let (code, err) = launcher(&["replay", d]);
    assert_eq!(code, Some(2));
    assert!(err.contains("run.mcap") && err.contains("not an MCAP recording"), "{err}");
    // A real recording, then an instant it does not hold and an address that is none.
    let run = dir.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["--uavs", "3", "configs/crossing.toml", "--in-process", "--out", run.to_str().unwrap()])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (code, err) = launcher(&["replay", run.to_str().unwrap(), "--at", "99"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--at 99") && err.contains("from 0 to 22"), "{err}");
    let (code, err) = launcher(&["replay", run.to_str().unwrap(), "--view", "nowhere"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--view nowhere"), "{err}");
    let (code, err) = launcher(&["--uavs", "3", "configs/crossing.toml", "--in-process", "--view", "256.1.1.1:80"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--view 256.1.1.1:80"), "{err}");
    // --no-record leaves no recording.
    let bare = dir.join("bare");
    let o = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["--uavs", "3", "configs/crossing.toml", "--in-process", "--no-record", "--out", bare.to_str().unwrap()])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(bare.join("metrics.json").exists() && !bare.join("run.mcap").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn scale_flies_generated_missions_and_writes_its_points_and_figure() {
    let dir = std::env::temp_dir().join(format!("tauswarm-scale-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["scale", "--in-process", "4", "--processes", "3", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(dir.join("scale.json")).unwrap();
    let points: Vec<results::scale::ScalePoint> = serde_json::from_str(&text).unwrap();
    assert_eq!(points.len(), 2);
    let p = &points[0];
    assert_eq!((p.uavs, p.mode, p.collisions), (4, results::RunMode::InProcess, 0));
    assert!(p.real_time_factor > 0.0 && p.max_arrival_error_m < 0.01, "{p:?}");
    // Memory from /proc (this is Linux); startup only where there are agents to wait for.
    assert!(p.world_peak_rss_mb.is_some_and(|mb| mb > 1.0) && p.startup_s.is_none(), "{p:?}");
    assert!(p.agent_peak_rss_mb.is_none(), "no agents in process: {p:?}");
    let q = &points[1];
    assert_eq!((q.uavs, q.mode, q.collisions), (3, results::RunMode::MultiProcess, 0));
    assert!(q.startup_s.is_some_and(|s| s > 0.0) && q.world_peak_rss_mb.is_some_and(|mb| mb > 1.0), "{q:?}");
    // Each agent's peak, from the kernel as the launcher reaped it, is in the run's metrics too.
    assert!(q.agent_peak_rss_mb.is_some_and(|mb| mb > 1.0), "{q:?}");
    let m = app::store::read_metrics(&dir.join("grid3-processes/metrics.json")).unwrap();
    assert_eq!(m.agents.len(), 3);
    assert!(m.agents.iter().all(|a| a.peak_rss_mb.is_some_and(|mb| mb > 1.0)), "{:?}", m.agents);
    assert!(std::fs::read(dir.join("scale.png")).unwrap().starts_with(b"\x89PNG"));
    assert!(dir.join("grid4.toml").exists());
    // Drawn again from scale.json alone; a folder without one is an error naming the file.
    std::fs::remove_file(dir.join("scale.png")).unwrap();
    let again = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["scale", "--replot", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    assert!(String::from_utf8_lossy(&again.stdout).contains("| 3 | multi-process |"));
    assert!(std::fs::read(dir.join("scale.png")).unwrap().starts_with(b"\x89PNG"));
    let none = dir.join("grid4-none");
    let missing = Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["scale", "--replot", "--out", none.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(2), "{err}");
    assert!(err.contains("holds no scale.json") && err.lines().count() == 1, "one line, said once: {err}");
    // Only what is asked for flies: one list alone leaves the other empty, not at its default.
    let only = dir.join("only");
    let o = launcher(&["scale", "--in-process", "0", "--processes", "2", "--out", only.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let points = app::store::read_scale(&only.join("scale.json")).unwrap();
    assert_eq!(points.iter().map(|p| (p.uavs, p.mode)).collect::<Vec<_>>(), vec![(2, results::RunMode::MultiProcess)]);
    let (code, err) = launcher_stderr(&["scale", "--in-process", "0", "--out", only.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("nothing to fly"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_zenoh_runtime_setting_zenoh_cannot_read_is_refused_by_name() {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/crossing.toml");
    let dir = std::env::temp_dir().join(format!("tauswarm-zrt-{}", std::process::id()));
    let cases: [(&str, Vec<&str>); 3] = [
        (env!("CARGO_BIN_EXE_launcher"), vec![config, "--out", dir.to_str().unwrap(), "-q"]),
        (env!("CARGO_BIN_EXE_world-sim"), vec![config, "--uavs", "3", "--out", dir.to_str().unwrap()]),
        (env!("CARGO_BIN_EXE_agent"), vec!["--id", "1", config]),
    ];
    for (bin, args) in cases {
        let out = Command::new(bin).args(&args).env("ZENOH_RUNTIME", "(app: (workers: 2))").output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bin}: {err}");
        assert!(err.contains("ZENOH_RUNTIME") && err.contains("workers") && !err.contains("panicked"), "{bin}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn typos_and_negative_values_get_errors_that_name_them() {
    let (code, err) = launcher_stderr(&["chek", "configs/crossing.toml"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("'chek' is neither a subcommand nor a config file: did you mean `launcher check`?"), "{err}");
    let (code, err) = launcher_stderr(&["configs/crossing.toml", "--in-process", "--delay", "-0.1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--delay") && err.contains("-0.1"), "{err}");
    let (code, err) = launcher_stderr(&["generate", "swap", "--uavs", "1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--uavs 1: a swap mission takes 2 to"), "{err}");
    // A flag the chosen planner would ignore is refused by every program, before anything flies.
    let (code, err) = launcher_stderr(&["configs/crossing.toml", "--planner", "dmpc", "--solver", "pso"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--solver pso") && err.contains("--planner dmpc") && err.contains("ignore"), "{err}");
    for (bin, who) in [(env!("CARGO_BIN_EXE_world-sim"), "--uavs"), (env!("CARGO_BIN_EXE_agent"), "--id")] {
        let out = Command::new(bin)
            .args(["configs/crossing.toml", who, "1", "--planner", "dmpc-timed", "--solver", "sqp"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bin}: {err}");
        assert!(err.contains("--solver sqp") && err.contains("--planner dmpc-timed"), "{bin}: {err}");
    }
}

#[test]
fn every_program_names_the_contracts_it_speaks_and_the_launcher_completes_itself() {
    let contracts = format!("(protocol {}, results schema {})", proto::PROTOCOL_VERSION, results::SCHEMA_VERSION);
    for bin in [env!("CARGO_BIN_EXE_launcher"), env!("CARGO_BIN_EXE_world-sim"), env!("CARGO_BIN_EXE_agent")] {
        let out = Command::new(bin).arg("--version").output().unwrap();
        assert_eq!(out.status.code(), Some(0));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(env!("CARGO_PKG_VERSION")) && text.contains(&contracts), "{bin}: {text}");
    }
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let out = launcher(&["completions", shell]);
        assert_eq!(out.status.code(), Some(0), "{shell}");
        let script = String::from_utf8_lossy(&out.stdout);
        assert!(script.contains("launcher") && script.contains("summary") && script.contains("in-process"), "{shell}");
    }
    let (code, err) = launcher_stderr(&["completions", "tcsh"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("tcsh") && err.contains("bash"), "{err}");
}

#[test]
fn a_run_summary_is_printed_again_from_its_folder() {
    let dir = std::env::temp_dir().join(format!("tauswarm-summary-{}", std::process::id()));
    let out = launcher(&["--uavs", "3", "configs/crossing.toml", "--in-process", "--out", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let again = launcher(&["summary", dir.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(0), "{}", String::from_utf8_lossy(&again.stderr));
    assert_eq!(String::from_utf8_lossy(&again.stdout), String::from_utf8_lossy(&out.stdout));
    let (code, err) = launcher_stderr(&["summary", "configs"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("configs: holds no metrics.json"), "{err}");
    let (code, err) = launcher_stderr(&["summary", "no/such/run"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("no/such/run: is not a folder"), "{err}");
    std::fs::write(dir.join("metrics.json"), "{\"schema_version\": 1}").unwrap();
    let (code, err) = launcher_stderr(&["summary", dir.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("metrics.json") && err.contains("schema"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn certs_refuses_to_replace_a_ca_without_force() {
    let dir = std::env::temp_dir().join(format!("tauswarm-certs-again-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    assert_eq!(launcher(&["certs", d, "--uavs", "2"]).status.code(), Some(0));
    let ca = std::fs::read(dir.join("ca.pem")).unwrap();
    let (code, err) = launcher_stderr(&["certs", d, "--uavs", "2"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("holds a CA already") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(dir.join("ca.pem")).unwrap(), ca, "the CA is untouched");
    assert_eq!(launcher(&["certs", d, "--uavs", "2", "--force"]).status.code(), Some(0));
    assert_ne!(std::fs::read(dir.join("ca.pem")).unwrap(), ca, "replaced when asked");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn speed_paces_an_in_process_run_says_when_it_cannot_keep_up_and_changes_no_result() {
    let base = std::env::temp_dir().join(format!("tauswarm-speed-{}", std::process::id()));
    let (fast, paced, hopeless) = (base.join("fast"), base.join("paced"), base.join("hopeless"));
    let fly = |dir: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["--uavs", "3", "configs/crossing.toml", "--in-process", "--out", dir.to_str().unwrap()];
        args.extend(extra);
        let out = launcher(&args);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
        (m, String::from_utf8_lossy(&out.stderr).into_owned())
    };
    fly(&fast, &[]);
    let (m, err) = fly(&paced, &["--speed", "20"]);
    // Paced: no instant is flown before its time (22 s of mission at 20x take at least 1.1 s).
    let (sim, wall) = (m["sim_time_s"].as_f64().unwrap(), m["wall_time_s"].as_f64().unwrap());
    assert!(wall >= sim / 20.0, "{wall} s for {sim} s at 20x");
    assert_eq!(m["setup"]["clock"]["real_time"]["speed"], 20.0, "{m}");
    assert!(!err.contains("kept up with"), "{err}");
    let (_, err) = fly(&hopeless, &["--speed", "1e9"]);
    assert!(err.contains("--speed 1000000000: this machine kept up with"), "{err}");
    let track = |d: &std::path::Path| std::fs::read(d.join("track.csv")).unwrap();
    assert_eq!(track(&fast), track(&paced), "the pace changes no result");
    assert_eq!(track(&fast), track(&hopeless));
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn network_prints_its_grid_as_json_when_asked_as_every_command_does() {
    let out = launcher(&[
        "network",
        "configs/crossing.toml",
        "--loss",
        "0,0.2",
        "--delay",
        "0",
        "--planner",
        "taug",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let cells: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = cells.as_array().unwrap();
    assert_eq!(cells.len(), 2);
    assert_eq!((cells[0]["loss"].as_f64(), cells[1]["loss"].as_f64()), (Some(0.0), Some(0.2)));
    assert!(cells.iter().all(|c| c["collisions"] == 0), "{cells:?}");
}

#[test]
fn verbosity_acts_in_process_too() {
    let dir = std::env::temp_dir().join(format!("tauswarm-verbosity-{}", std::process::id()));
    let fly = |flag: &str| {
        let out =
            launcher(&["--uavs", "3", "configs/crossing.toml", "--in-process", "--out", dir.to_str().unwrap(), flag]);
        assert_eq!(out.status.code(), Some(0), "{flag}: {}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let loud = fly("-v");
    assert!(loud.contains("launcher: debug: progress (t=1.000"), "{loud}");
    let louder = fly("-vv");
    assert!(louder.contains("launcher: trace: instant (t=0.100"), "{louder}");
    let quiet = fly("-q");
    assert_eq!(quiet, "", "-q: warnings and errors only, no progress lines");
    std::fs::remove_dir_all(&dir).ok();
}
