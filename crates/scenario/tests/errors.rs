//! Malformed configs fail with the file, line, column, field, value and reason.

use scenario::{ConfigError, Mission};

fn urban() -> String {
    std::fs::read_to_string(format!("{}/../../configs/urban.toml", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// Replaces exactly one occurrence (the test would be meaningless otherwise).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "{from:?} must occur once");
    text.replacen(from, to, 1)
}

fn error(text: &str) -> ConfigError {
    Mission::from_toml("urban-edited.toml", text).expect_err("the config must be rejected")
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).expect("needle in text") + 1
}

#[track_caller]
fn expect(e: &ConfigError, line: usize, field: &str, words: &[&str]) {
    let shown = e.to_string();
    assert_eq!(e.file, "urban-edited.toml");
    assert_eq!(e.line, Some(line), "{shown}");
    assert!(e.column.is_some(), "{shown}");
    assert_eq!(e.field, field, "{shown}");
    for w in words {
        assert!(shown.contains(w), "{shown:?} lacks {w:?}");
    }
    assert!(shown.starts_with(&format!("urban-edited.toml:{line}:")), "{shown}");
}

#[test]
fn a_typo_in_a_key_is_an_unknown_field() {
    let t = edit(&urban(), "radius = 12.0", "raduis = 12.0");
    let e = error(&t);
    assert_eq!(e.line, Some(line_of(&t, "raduis")), "{e}");
    assert!(e.to_string().contains("unknown field `raduis`"), "{e}");
    let t = edit(&urban(), "r_comm = 40.0", "r_com = 40.0");
    let e = error(&t);
    assert_eq!(e.line, Some(line_of(&t, "r_com =")), "{e}");
    assert!(e.to_string().contains("r_com"), "{e}");
}

#[test]
fn an_unknown_shape_is_named() {
    let t = edit(&urban(), "shape = \"cone\"\ncenter = [55.0", "shape = \"pyramid\"\ncenter = [55.0");
    let e = error(&t);
    assert!(e.to_string().contains("pyramid"), "{e}");
    assert!(e.to_string().contains("cuboid"), "lists the known shapes: {e}");
    assert!(e.line.is_some());
}

#[test]
fn a_negative_radius_is_rejected() {
    let t = edit(&urban(), "radius = 12.0", "radius = -12.0");
    expect(&error(&t), line_of(&t, "radius = -12.0"), "building[1].radius", &["-12", "positive"]);
}

#[test]
fn a_uav_starting_inside_a_building_is_rejected() {
    let t = edit(&urban(), "start = [10.0, 10.0, -20.0]", "start = [50.0, 50.0, -20.0]");
    expect(
        &error(&t),
        line_of(&t, "start = [50.0, 50.0"),
        "uav[0].start",
        &["inside building B1", "[50.0, 50.0, -20.0]"],
    );
}

#[test]
fn a_waypoint_time_in_the_past_is_rejected() {
    let t = edit(&urban(), "time = 44.0", "time = -4.0");
    expect(&error(&t), line_of(&t, "time = -4.0"), "uav[1].task[0].time", &["-4", "after the mission start"]);
    // A formation arrival before the waypoint that precedes it.
    let t = edit(
        &urban(),
        "time = 56.0\n[[uav.task]]\nkind = \"formation\"\narrive = 91.0",
        "time = 56.0\n[[uav.task]]\nkind = \"formation\"\narrive = 50.0",
    );
    expect(&error(&t), line_of(&t, "arrive = 50.0"), "uav[4].task[1].arrive", &["50", "previous task ends at 56"]);
}

#[test]
fn a_formation_without_a_slot_for_a_uav_is_rejected() {
    let t = edit(&urban(), ", 5 = [-8.0, 8.0, 0.0] }", " }");
    let e = error(&t);
    assert_eq!(e.field, "uav[4].task[1].kind", "{e}");
    assert!(e.to_string().contains("formation \"triangle\" has no slot for UAV 5"), "{e}");
    // And a slot for a UAV that does not exist.
    let t = edit(&urban(), ", 5 = [-8.0, 8.0, 0.0] }", ", 5 = [-8.0, 8.0, 0.0], 9 = [-12.0, 0.0, 0.0] }");
    let e = error(&t);
    assert_eq!(e.field, "formation[0].slots.9", "{e}");
    assert!(e.to_string().contains("UAV 9"), "{e}");
}

#[test]
fn other_bad_values_are_named() {
    let cases = [
        ("k_max = 0.40", "k_max = 0.6", "planner.k_max", "0.5"),
        ("solver = \"sqp\"", "solver = \"newton\"", "", "newton"),
        ("r_safe = 1.5        # PAZ", "r_safe = 50.0        # PAZ", "params.r_comm", "r_safe"),
        ("id = 2\n", "id = 1\n", "uav[1].id", "already defined"),
        ("to = \"linear\"", "to = \"square\"", "formation_schedule.change[0].to", "square"),
        (
            "velocity = [2.0, 0.0, 0.0]\ntime = 40.0",
            "velocity = [9.0, 0.0, 0.0]\ntime = 40.0",
            "uav[0].task[0].velocity",
            "v_max",
        ),
        ("turn_deg = 360.0", "turn_deg = -360.0", "leader.segment[2].turn_deg", "positive"),
        ("step = 0.001 ", "step = 0.5 ", "physics.step", "0.01"),
    ];
    for (from, to, field, word) in cases {
        let t = edit(&urban(), from, to);
        let e = error(&t);
        assert_eq!(e.field, field, "{from} -> {to}: {e}");
        assert!(e.to_string().contains(word), "{from} -> {to}: {e}");
        assert!(e.line.is_some(), "{e}");
        if !field.is_empty() {
            let key = field.rsplit('.').next().unwrap();
            let line = t.lines().nth(e.line.unwrap() - 1).unwrap();
            assert!(
                line.contains(key.split('[').next().unwrap()) || key.parse::<u32>().is_ok(),
                "{e} points at {line:?}"
            );
        }
    }
}

#[test]
fn syntax_errors_and_missing_sections() {
    let e = error(&edit(&urban(), "[params]", "[params"));
    assert!(e.line.is_some(), "{e}");
    let e = error(&edit(&urban(), "[mission]\nname = \"urban\"", "[missio]\nname = \"urban\""));
    assert!(e.to_string().contains("missio"), "{e}");
    let e = Mission::from_toml("empty.toml", "").unwrap_err();
    assert!(e.to_string().contains("mission"), "{e}");
}

fn intruders() -> String {
    std::fs::read_to_string(format!("{}/../../configs/intruders.toml", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn bad_intruders_are_named() {
    let walk = "[[intruder]]\nid = \"w\"\nradius = 0.5\n[intruder.random_walk]\nstart = [20.0, 20.0, -20.0]\n\
                min = [0.0, 0.0, -20.0]\nmax = [40.0, 40.0, -20.0]\nspeed = 2.0\nturn_rate_deg = 30.0\n\n[[uav]]";
    let with_walk = edit(&intruders(), "\n[[uav]]\nid = 1\n", &format!("\n{walk}\nid = 1\n"));
    Mission::from_toml("walk.toml", &with_walk).unwrap_or_else(|e| panic!("a flat box is a valid walk: {e}"));
    let cases = [
        (intruders(), "id = \"express\"", "id = \"courier\"", "intruder[1].id", "already defined"),
        (
            intruders(),
            "radius = 0.5\n[[intruder.waypoint]]",
            "radius = -1.0\n[[intruder.waypoint]]",
            "intruder[1].radius",
            "(0, 20]",
        ),
        (intruders(), "time = 148.0", "time = 120.0", "intruder[1].waypoint[1].time", "increase"),
        (intruders(), "duration = 35.0", "duration = -35.0", "intruder[0].path.segment[0].duration", "-35"),
        (
            with_walk.clone(),
            "max = [40.0, 40.0, -20.0]",
            "max = [-40.0, 40.0, -20.0]",
            "intruder[2].random_walk.max",
            "in x and y",
        ),
        (
            with_walk.clone(),
            "start = [20.0, 20.0, -20.0]",
            "start = [60.0, 20.0, -20.0]",
            "intruder[2].random_walk.start",
            "inside",
        ),
        (with_walk.clone(), "speed = 2.0\nturn", "speed = 0.0\nturn", "intruder[2].random_walk.speed", "positive"),
        (with_walk, "turn_rate_deg = 30.0", "turn_rate_deg = -30.0", "intruder[2].random_walk.turn_rate_deg", "-30"),
    ];
    for (base, from, to, field, word) in cases {
        let t = edit(&base, from, to);
        let e = error(&t);
        assert_eq!(e.field, field, "{from} -> {to}: {e}");
        assert!(e.to_string().contains(word), "{from} -> {to}: {e}");
        assert!(e.line.is_some(), "{e}");
    }
    // Two motions at once, or none.
    let both = edit(
        &intruders(),
        "[[intruder.waypoint]]\nposition = [300.0",
        "speed = 9.0\n[[intruder.waypoint]]\nposition = [300.0",
    );
    let e = error(&both);
    assert!(e.to_string().contains("speed"), "an unknown key in an intruder: {e}");
    let none = edit(&intruders(), "[intruder.path]\nstart_time = 90.0", "[intruder.pat]\nstart_time = 90.0");
    assert!(error(&none).to_string().contains("pat"), "{}", error(&none));
    let two = edit(
        &intruders(),
        "id = \"express\"\nradius = 0.5\n",
        "id = \"express\"\nradius = 0.5\n[intruder.path]\nstart_time = 0.0\nposition = [0.0, 0.0, -20.0]\n\
         heading_deg = 0.0\nspeed = 1.0\n[[intruder.path.segment]]\nkind = \"straight\"\nduration = 1.0\n",
    );
    let e = error(&two);
    assert_eq!(e.field, "intruder[1].id", "{e}");
    assert!(e.to_string().contains("exactly one of"), "{e}");
}

#[test]
fn a_bad_disturbance_is_named() {
    let calm = format!(
        "{}\n[disturbance]\nwind_mean = [2.0, 0.0, 0.0]\ngust_std = 1.0\nposition_noise_std = 0.05\nmass_error = 0.1\n",
        urban()
    );
    let m = Mission::from_toml("windy.toml", &calm).unwrap_or_else(|e| panic!("a light wind is valid: {e}"));
    assert_eq!(m.config.disturbance.gust_time, 2.0, "the gusts' default correlation time");
    let cases = [
        ("wind_mean = [2.0, 0.0, 0.0]", "wind_mean = [20.0, 0.0, 0.0]", "disturbance.wind_mean", "15 m/s"),
        ("gust_std = 1.0", "gust_std = -1.0", "disturbance.gust_std", "-1"),
        ("gust_std = 1.0", "gust_std = 1.0\ngust_time = 0.0", "disturbance.gust_time", "positive"),
        ("position_noise_std = 0.05", "position_noise_std = nan", "disturbance.position_noise_std", "NaN"),
        ("mass_error = 0.1", "mass_error = 0.7", "disturbance.mass_error", "(-0.5, 0.5)"),
    ];
    for (from, to, field, word) in cases {
        let e = error(&edit(&calm, from, to));
        assert_eq!(e.field, field, "{from} -> {to}: {e}");
        assert!(e.to_string().contains(word), "{from} -> {to}: {e}");
        assert!(e.line.is_some(), "{e}");
    }
    let e = error(&edit(&calm, "mass_error = 0.1", "mass_eror = 0.1"));
    assert!(e.to_string().contains("mass_eror"), "an unknown key: {e}");
}

#[test]
fn a_bad_radio_is_named() {
    let lossy = format!("{}\n[comm]\nloss = 0.3\ndelay = 0.2\njitter = 0.05\nburst = 2.0\n", urban());
    let m = Mission::from_toml("lossy.toml", &lossy).unwrap_or_else(|e| panic!("a lossy radio is valid: {e}"));
    assert_eq!((m.config.comm.loss, m.config.comm.range), (0.3, None), "the range defaults to r_comm");
    let cases = [
        ("loss = 0.3", "loss = 1.0", "comm.loss", "[0, 1)"),
        ("delay = 0.2", "delay = -0.1", "comm.delay", "-0.1"),
        ("jitter = 0.05", "jitter = nan", "comm.jitter", "NaN"),
        ("burst = 2.0", "burst = 0.5", "comm.burst", "at least 1"),
        ("burst = 2.0", "burst = 2.0\nrange = 0.0", "comm.range", "positive"),
    ];
    for (from, to, field, word) in cases {
        let e = error(&edit(&lossy, from, to));
        assert_eq!(e.field, field, "{from} -> {to}: {e}");
        assert!(e.to_string().contains(word), "{from} -> {to}: {e}");
        assert!(e.line.is_some(), "{e}");
    }
    let e = error(&edit(&lossy, "jitter = 0.05", "jiter = 0.05"));
    assert!(e.to_string().contains("jiter"), "an unknown key: {e}");
}

#[test]
fn a_climb_faster_than_the_rotors_allow_is_rejected() {
    // 12 m straight up from rest to rest: 4 s at a_max = 3 m/s² both ways, but Corke's quadrotor
    // climbs at 2.1 m/s² (`scenario::Limits`), so 4.41 s at least.
    let one = |time: f64| {
        format!(
            "[mission]\nname = \"up\"\n\n[[uav]]\nid = 1\nstart = [0.0, 0.0, -20.0]\n[[uav.task]]\n\
             kind = \"waypoint\"\nposition = [0.0, 0.0, -32.0]\nvelocity = [0.0, 0.0, 0.0]\ntime = {time:.1}\n"
        )
    };
    let e = Mission::from_toml("up.toml", &one(4.2)).expect_err("too fast a climb");
    let shown = e.to_string();
    assert_eq!(e.field, "uav[0].task[0].time", "{shown}");
    for w in ["needs at least 4.40", "climbs 2.10 m/s²", "earliest feasible time is 4.40"] {
        assert!(shown.contains(w), "{shown:?} lacks {w:?}");
    }
    // The same leg down is braked by a climb as hard: rejected too; with the time it needs, valid.
    let down = one(4.2).replace("start = [0.0, 0.0, -20.0]", "start = [0.0, 0.0, -44.0]");
    assert!(Mission::from_toml("down.toml", &down).is_err());
    Mission::from_toml("up.toml", &one(4.5)).expect("4.5 s is enough");
}

#[test]
fn a_sensing_rate_slower_than_the_sampling_period_is_rejected_and_conflict_period_is_gone() {
    let t = edit(&urban(), "sense_rate = 10.0", "sense_rate = 1.0");
    expect(&error(&t), line_of(&t, "sense_rate = 1.0"), "physics.sense_rate", &["1 Hz", "ts = 0.5 s", "2 Hz"]);
    let t = edit(&urban(), "[planner]", "[planner]\nconflict_period = 0.1");
    expect(
        &error(&t),
        line_of(&t, "conflict_period = 0.1"),
        "planner.conflict_period",
        &["0.1", "no longer a setting"],
    );
}

#[test]
fn an_end_time_beyond_what_is_flown_is_rejected() {
    let t = urban();
    let line = t.lines().find(|l| l.starts_with("end_time")).expect("urban sets end_time").to_string();
    let t = edit(&t, &line, "end_time = 1e300");
    expect(&error(&t), line_of(&t, "end_time = 1e300"), "mission.end_time", &["1e300", "at most 1000000 s"]);
}

#[test]
fn limits_beyond_what_the_vehicle_can_fly_are_rejected() {
    let t = edit(&urban(), "a_max = 3.0 ", "a_max = 9.0 ");
    expect(&error(&t), line_of(&t, "a_max = 9.0"), "params.a_max", &["9", "6.75 m/s²", "level flight"]);
    let t = edit(&urban(), "v_max = 6.0 ", "v_max = 1e9 ");
    expect(&error(&t), line_of(&t, "v_max = 1e9"), "params.v_max", &["1000000000", "30 m/s", "tested"]);
    // Just within both: accepted.
    let t = edit(&edit(&urban(), "a_max = 3.0 ", "a_max = 6.7 "), "v_max = 6.0 ", "v_max = 30.0 ");
    Mission::from_toml("urban-edited.toml", &t).unwrap();
}

#[test]
fn a_delay_bound_below_the_simulated_radio_or_out_of_range_is_rejected() {
    let with = |comm: &str, bound: &str| {
        let t = urban();
        assert!(t.contains("[planner]\n"), "urban has a [planner] section");
        t.replace("[planner]\n", &format!("[planner]\ndelay_bound = {bound}\n")) + comm
    };
    let t = with("\n[comm]\ndelay = 0.2\njitter = 0.05\n", "0.1");
    expect(&error(&t), line_of(&t, "delay_bound = 0.1"), "planner.delay_bound", &["0.1", "0.25 s", "cross unseen"]);
    let t = with("", "-1.0");
    expect(&error(&t), line_of(&t, "delay_bound = -1.0"), "planner.delay_bound", &["-1", "[0, 60] s"]);
    Mission::from_toml("ok.toml", &with("\n[comm]\ndelay = 0.2\n", "0.5")).expect("above the radio's delay");
}

#[test]
fn a_negative_step_weight_is_named_and_the_term_is_off_by_default() {
    assert_eq!(Mission::from_toml("urban.toml", &urban()).unwrap().config.planner.weights.steps, 0.0);
    let t = edit(&urban(), "[planner]", "[planner.weights]\nsteps = -1.0\n\n[planner]");
    expect(&error(&t), line_of(&t, "steps = -1.0"), "planner.weights.steps", &["-1", "zero or positive"]);
    let t = edit(&urban(), "[planner]", "[planner.weights]\nsteps = 10.0\n\n[planner]");
    assert_eq!(Mission::from_toml("urban-edited.toml", &t).unwrap().config.planner.weights.steps, 10.0);
}
