//! `launcher trajectory` end to end: the real binary, its output against an independent reference, its errors.

use std::process::{Command, Output};

fn launcher(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_launcher")).args(args).output().expect("launcher runs")
}

/// MATH.md section 2 written out directly (three powf, no shortcuts), for one axis at local time t.
fn reference(x0: f64, v0: f64, xt: f64, vt: f64, big_t: f64, k: f64, t: f64) -> (f64, f64, f64) {
    let chi0 = xt - x0 - vt * big_t;
    let dv0 = vt - v0;
    if chi0 == 0.0 && dv0 == 0.0 {
        return (x0 + v0 * t, v0, 0.0);
    }
    if t >= big_t {
        return (xt, vt, 0.0);
    }
    let rho = k * dv0 * big_t / chi0;
    let s = t / big_t;
    let u = 1.0 + rho * s - (1.0 + rho) * s * s;
    let up = (rho - 2.0 * (1.0 + rho) * s) / big_t;
    let upp = -2.0 * (1.0 + rho) / (big_t * big_t);
    let chi = chi0 * u.powf(1.0 / k);
    let chid = chi0 / k * u.powf(1.0 / k - 1.0) * up;
    let chidd = chi0 / k * u.powf(1.0 / k - 2.0) * ((1.0 / k - 1.0) * up * up + u * upp);
    (xt - vt * (big_t - t) - chi, vt - chid, -chidd)
}

fn parse_csv(text: &str) -> Vec<Vec<f64>> {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,x,y,z,vx,vy,vz,ax,ay,az"));
    lines.filter(|l| !l.starts_with('#')).map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-10 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn csv_matches_the_reference_sample_by_sample() {
    // Deterministic pseudo-random cases (a small LCG: no dependency needed).
    let mut seed: u64 = 0x7a05_5a4d;
    let mut next = move |lo: f64, hi: f64| {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut checked = 0;
    while checked < 25 {
        let p0 = [next(-50.0, 50.0), next(-50.0, 50.0), next(-30.0, -10.0)];
        let v0 = [next(-3.0, 3.0), next(-3.0, 3.0), next(-1.0, 1.0)];
        let pt = [next(-50.0, 50.0), next(-50.0, 50.0), next(-30.0, -10.0)];
        let vt = [next(-3.0, 3.0), next(-3.0, 3.0), next(-1.0, 1.0)];
        let big_t = next(2.0, 30.0);
        let k = [next(0.05, 0.45), next(0.05, 0.45), next(0.05, 0.45)];
        let valid = (0..3).all(|i| {
            let chi0 = pt[i] - p0[i] - vt[i] * big_t;
            k[i] * (vt[i] - v0[i]) * big_t / chi0 >= -2.0
        });
        if !valid {
            continue;
        }
        let v3 = |a: [f64; 3]| format!("{},{},{}", a[0], a[1], a[2]);
        let (sp0, sv0, spt, svt, sk, st) = (v3(p0), v3(v0), v3(pt), v3(vt), v3(k), big_t.to_string());
        let out = launcher(&[
            "trajectory",
            "--p0",
            &sp0,
            "--v0",
            &sv0,
            "--pT",
            &spt,
            "--vT",
            &svt,
            "--T",
            &st,
            "--k",
            &sk,
            "--dt",
            "0.25",
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let rows = parse_csv(&String::from_utf8(out.stdout).unwrap());
        let expected_len = (big_t / 0.25).floor() as usize + 1 + usize::from((big_t / 0.25).fract() > 1e-9);
        assert_eq!(rows.len(), expected_len);
        assert_eq!(rows.last().unwrap()[0], big_t, "the last sample is at T");
        for row in &rows {
            let t = row[0];
            for i in 0..3 {
                let (x, v, a) = reference(p0[i], v0[i], pt[i], vt[i], big_t, k[i], t);
                assert!(
                    close(row[1 + i], x) && close(row[4 + i], v) && close(row[7 + i], a),
                    "t={t} axis {i}: {row:?} vs {x} {v} {a}"
                );
            }
        }
        checked += 1;
    }
}

#[test]
fn json_has_the_same_keys_and_values() {
    let args = [
        "trajectory",
        "--p0",
        "0,0,-20",
        "--v0",
        "-0.4,0,0",
        "--pT",
        "5,0,-20",
        "--vT",
        "0.1,0,0",
        "--T",
        "10",
        "--k",
        "0.2,0.3,0.3",
    ];
    let csv = parse_csv(&String::from_utf8(launcher(&args).stdout).unwrap());
    let mut json_args = args.to_vec();
    json_args.extend(["--format", "json"]);
    let out = launcher(&json_args);
    assert!(out.status.success());
    // `--json` is spelled as every other command spells it, and means the same.
    let mut short = args.to_vec();
    short.push("--json");
    assert_eq!(launcher(&short).stdout, out.stdout);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let arr = doc.as_array().unwrap();
    assert_eq!(arr.len(), 101);
    let keys = ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"];
    for (obj, row) in arr.iter().zip(&csv) {
        let obj = obj.as_object().unwrap();
        assert_eq!(obj.keys().map(String::as_str).collect::<Vec<_>>(), keys);
        for (key, value) in keys.iter().zip(row) {
            assert_eq!(obj[*key].as_f64().unwrap(), *value, "{key}");
        }
    }
    // The paper's example at t = 5 with k = 0.2 (MATH.md 2.2).
    assert!((arr[50]["x"].as_f64().unwrap() - 3.0836).abs() < 1e-4);
    assert!((arr[50]["vx"].as_f64().unwrap() - 0.9716).abs() < 1e-4);
}

#[test]
fn summary_reports_extrema_and_max_speed() {
    let args = [
        "trajectory",
        "--p0",
        "0,0,-20",
        "--v0",
        "-5,0,0",
        "--pT",
        "5,0,-20",
        "--vT",
        "0,0,0",
        "--T",
        "10",
        "--k",
        "0.3,0.3,0.3",
        "--format",
        "json",
        "--summary",
    ];
    let out = launcher(&args);
    assert!(out.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ext = doc["summary"]["axes"]["x"]["velocity_extrema"].as_array().unwrap();
    assert_eq!(ext.len(), 2);
    assert!((ext[0]["t"].as_f64().unwrap() - 1.12).abs() < 5e-3);
    assert!((ext[1]["v"].as_f64().unwrap() - 6.30).abs() < 5e-3);
    assert!((doc["summary"]["max_speed"]["speed"].as_f64().unwrap() - 6.30).abs() < 5e-3);
    assert_eq!(doc["samples"].as_array().unwrap().len(), 101);
    let csv = launcher(&args[..args.len() - 3].iter().chain(&["--summary"]).copied().collect::<Vec<_>>());
    let text = String::from_utf8(csv.stdout).unwrap();
    assert!(text.lines().any(|l| l.starts_with("# max_speed=")), "{text}");
}

#[test]
fn bad_input_exits_2_with_one_line_naming_the_argument() {
    let base = ["trajectory", "--p0", "0,0,-20", "--v0", "10,0,0", "--pT", "10,0,-20", "--vT", "0,0,0"];
    let cases: &[(&[&str], &[&str])] = &[
        (&["--T", "0", "--k", "0.2,0.2,0.2"], &["--T", "positive"]),
        (&["--T", "-3", "--k", "0.2,0.2,0.2"], &["--T"]),
        (&["--T", "10", "--k", "0.2,1.5,0.2"], &["--k", "ky", "(0, 1)"]),
        (&["--T", "10", "--k", "0,0.2,0.2"], &["--k", "kx"]),
        (&["--T", "10", "--k", "0.3,0.2,0.2"], &["--k", "axis x", "rho", "-3", "-2"]),
        (&["--T", "10", "--k", "0.2,0.2"], &["--k", "three"]),
        (&["--T", "ten", "--k", "0.2,0.2,0.2"], &["--T", "'ten'"]),
        (&["--T", "10", "--k", "0.2,0.2,0.2", "--dt", "-1"], &["--dt"]),
        (&["--T", "10", "--k", "0.2,0.2,0.2", "--dt", "inf"], &["--dt", "finite"]),
        (&["--k", "0.2,0.2,0.2"], &["--T"]),
    ];
    for (extra, needles) in cases {
        let args: Vec<&str> = base.iter().chain(extra.iter()).copied().collect();
        let out = launcher(&args);
        assert_eq!(out.status.code(), Some(2), "{extra:?}");
        assert!(out.stdout.is_empty(), "{extra:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{extra:?}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{extra:?}: {err:?} lacks {n:?}");
        }
    }
    // A degenerate axis (chi0 = 0, dv0 != 0).
    let out = launcher(&[
        "trajectory",
        "--p0",
        "0,0,0",
        "--v0",
        "1,0,0",
        "--pT",
        "20,0,0",
        "--vT",
        "2,0,0",
        "--T",
        "10",
        "--k",
        "0.3,0.3,0.3",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("degenerate"));
}
