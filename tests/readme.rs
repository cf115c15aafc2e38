//! The README's figures that a calm, seeded flight decides (closest pairs, arrival errors,
//! replans, formation errors, cost ratios) are the figures the programs produce now, to the
//! precision the README prints them: a changed number fails here instead of drifting. Times
//! and CPU figures are not decided by a flight; the README gives them with their command and
//! date.

use brain::NoClock;
use planner::PlannerKind;
use results::Metrics;
use scenario::{Mission, TaskKind};
use world::{RunOptions, run};

fn fly(name: &str, planner: PlannerKind) -> Metrics {
    let path = format!("{}/configs/{name}", env!("CARGO_MANIFEST_DIR"));
    let m = Mission::from_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    let n = m.uavs.len();
    run(m, RunOptions::new(planner, n), &NoClock, &mut |_| {}).unwrap().metrics
}

/// The README with every run of white space made one space (its lines wrap anywhere).
fn readme() -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Every sentence the README must say, with what it says instead where it does not.
fn check(readme: &str, sentences: &[String]) {
    let missing: Vec<&String> = sentences.iter().filter(|s| !readme.contains(s.as_str())).collect();
    assert!(missing.is_empty(), "README.md should say (to the digit):\n{}", {
        missing.iter().map(|s| format!("  {s}")).collect::<Vec<_>>().join("\n")
    });
}

/// The worst position (mm) and velocity (mm/s) error over the arrivals `keep` selects.
fn worst(m: &Metrics, keep: impl Fn(&results::ArrivalMetric) -> bool) -> (f64, f64) {
    m.arrivals
        .iter()
        .filter(|a| keep(a))
        .fold((0.0, 0.0), |(p, v), a| (p.max(a.max_position_error_m * 1e3), v.max(a.max_velocity_error_mps * 1e3)))
}

/// `x` % lower (or higher) for tau-G, as `launcher compare` words it.
fn ratio(taug: f64, dmpc: f64) -> String {
    let x = taug / dmpc;
    format!("{:.1} % {}", (1.0 - x).abs() * 100.0, if x < 1.0 { "lower" } else { "higher" })
}

#[test]
fn the_readme_quotes_the_reference_missions_as_they_fly() {
    let urban = fly("urban.toml", PlannerKind::TauG);
    let urban_dmpc = fly("urban.toml", PlannerKind::Dmpc);
    let urban_timed = fly("urban.toml", PlannerKind::DmpcTimed);
    let middle = fly("middle10.toml", PlannerKind::TauG);
    let middle_dmpc = fly("middle10.toml", PlannerKind::Dmpc);
    let sep = |m: &Metrics| m.min_separation_m.unwrap();
    let (mid_p, mid_v) = worst(&urban, |a| a.kind == TaskKind::Waypoint);
    let (slot_p, slot_v) = worst(&urban, |a| a.kind == TaskKind::Formation);
    let (all_p, all_v) = worst(&urban, |_| true);
    let (m10_p, m10_v) = worst(&middle, |_| true);
    let (dmpc_p, dmpc_v) = worst(&urban_dmpc, |_| true);
    let form = |m: &Metrics| m.formation.mean_position_error_m;
    // The solver table's identical problems: `launcher solvers`, the real binary.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(["solvers", "configs/middle10.toml", "--json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let same = &table["identical"];
    check(
        &readme(),
        &[
            // The urban paragraph under "fly a mission".
            format!("every pair at least {:.3} m apart", sep(&urban)),
            format!("every building at least {:.2} m away", urban.min_obstacle_distance_m.unwrap()),
            format!("through the middle point within {mid_p:.1} mm and {mid_v:.1} mm/s"),
            format!("at exactly T = 91 s within {slot_p:.1} mm and {slot_v:.1} mm/s"),
            // The comparison's summary.
            format!(
                "tau-G arrives within {all_p:.1} mm and {all_v:.1} mm/s at every 4D goal, DMPC up to {:.1} m and {:.1} m/s away",
                dmpc_p / 1e3,
                dmpc_v / 1e3
            ),
            format!("formation error {:.3} m against {:.3} m", form(&urban), form(&urban_dmpc)),
            format!("minimum separation {:.3} m against {:.3} m", sep(&urban), sep(&urban_dmpc)),
            format!(
                "{:.1} replans per UAV against {:.0} QPs; eq. 19 cost {} for tau-G while tracking and {} over the whole run",
                urban.replans_per_uav_mean,
                urban_dmpc.replans_per_uav_mean,
                ratio(urban.cost.tracking, urban_dmpc.cost.tracking),
                ratio(urban.cost.total, urban_dmpc.cost.total)
            ),
            format!(
                "tau-G {} by eq. 19, DMPC keeps more separation, {:.2} m against {:.2} m",
                ratio(middle.cost.total, middle_dmpc.cost.total).replace("lower", "cheaper"),
                sep(&middle_dmpc),
                sep(&middle)
            ),
            // The paper-against-measured table.
            format!(
                "worst arrival over every goal: urban {all_p:.1} mm and {all_v:.1} mm/s, middle10 {m10_p:.1} mm and {m10_v:.1} mm/s"
            ),
            format!(
                "DMPC misses all {} urban arrivals (up to {:.1} m and {:.1} m/s)",
                urban_dmpc.missed_arrivals.len(),
                dmpc_p / 1e3,
                dmpc_v / 1e3
            ),
            format!("urban: {:.3} m against {:.3} m", form(&urban), form(&urban_dmpc)),
            format!(
                "urban {} and {} (middle10, no tracking task: {} over the run); against the timed DMPC {} while tracking and {} over the run",
                ratio(urban.cost.tracking, urban_dmpc.cost.tracking).replace(" lower", ""),
                ratio(urban.cost.total, urban_dmpc.cost.total),
                ratio(middle.cost.total, middle_dmpc.cost.total),
                ratio(urban.cost.tracking, urban_timed.cost.tracking),
                ratio(urban.cost.total, urban_timed.cost.total)
            ),
            format!("the same {} middle10 problems solved by both", same["problems"]),
            format!(
                "PSO cheaper on {}, SQP on {}, the same on {}, median difference 0 (p99 {:.1e} of a cost near 1)",
                same["pso_better"],
                same["sqp_better"],
                same["ties"],
                same["cost_difference_p99"].as_f64().unwrap()
            ),
            format!(
                "urban: {:.1} replans per UAV against {:.0} QPs; middle10 {:.1} against {:.0}",
                urban.replans_per_uav_mean,
                urban_dmpc.replans_per_uav_mean,
                middle.replans_per_uav_mean,
                middle_dmpc.replans_per_uav_mean
            ),
        ],
    );
}

#[test]
fn the_readme_names_the_contracts_the_programs_speak() {
    check(
        &readme(),
        &[
            format!("| `schema_version` | {}; changes whenever", results::SCHEMA_VERSION),
            format!("(protocol {}, results schema {})", proto::PROTOCOL_VERSION, results::SCHEMA_VERSION),
        ],
    );
}
