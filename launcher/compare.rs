//! `launcher compare CONFIG`: tau-G DRHO against the DMPC baseline on the same mission, seed and world.
//!
//! The three planners (tau-G, DMPC, timed DMPC) fly as processes over Zenoh (or `--in-process`); the report, `comparison.json` and the
//! side-by-side figures are then built from the two results folders alone, so every number in them
//! is read from what the runs wrote.

use std::path::PathBuf;
use std::process::ExitCode;

use app::choices::{CommArgs, PlannerArg, Planning, ShowArgs};
use app::clock::WallClock;
use app::store;
use clap::Args;
use planner::PlannerKind;
use results::{Metrics, RunMode};
use scenario::LegKind;
use serde::Serialize;
use world::RunOptions;

use crate::Failure;
use crate::mission::{MissionArgs, fly_processes};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The mission config, e.g. configs/urban.toml.
    pub config: PathBuf,
    /// Where to write both runs, comparison.json, report.md and plots/ (default: runs/compare-<mission>-<UTC time>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override the config's seed (every planner gets the same).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Fly each planner with this many seeds (the seed and the ones after it) and report every
    /// metric's mean, standard deviation, minimum and maximum; the figures and tables are the
    /// first seed's.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub seeds: u64,
    /// Skip the light and strong wind and sensor noise runs. Without it the three planners also
    /// fly under both (in process, every seed), and the report adds the table of arrival errors,
    /// formation, separation and collisions under each, beside the mission's own conditions.
    #[arg(long)]
    pub no_weather: bool,
    /// How many UAVs fly: the first N of the config (default: all).
    #[arg(long)]
    pub uavs: Option<usize>,
    /// Fly both in this process (the in-process runner) instead of as world-sim and agent processes.
    #[arg(long)]
    pub in_process: bool,
}

/// `comparison.json`: both runs' metrics side by side and the ratios tau-G / DMPC.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct Comparison {
    config: String,
    mode: RunMode,
    seed: u64,
    taug: Metrics,
    dmpc: Metrics,
    /// The DMPC that tracks a timed reference (MATH.md 10): the strongest fair DMPC.
    dmpc_timed: Metrics,
    /// tau-G / DMPC.
    ratios: Ratios,
    /// tau-G / timed DMPC.
    ratios_timed: Ratios,
    /// With `--seeds N` above 1: every metric across the seeds, tau-G, DMPC, timed DMPC.
    across_seeds: Option<AcrossSeeds>,
    /// Unless `--no-weather`: each planner under each condition, over the seeds.
    weather: Vec<WeatherRow>,
}

/// The conditions compare flies besides the mission's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
enum Conditions {
    /// The mission's own `[disturbance]` (none: the ideal world).
    AsConfigured,
    /// 2 m/s wind, 1 m/s gusts, 5 cm and 5 cm/s noise.
    Light,
    /// 5 m/s wind, 3 m/s gusts, 20 cm and 20 cm/s noise.
    Strong,
}

impl Conditions {
    fn label(self) -> &'static str {
        match self {
            Conditions::AsConfigured => "as configured",
            Conditions::Light => "light (2 m/s wind, 1 m/s gusts, 5 cm noise)",
            Conditions::Strong => "strong (5 m/s wind, 3 m/s gusts, 20 cm noise)",
        }
    }

    /// The `[disturbance]` these conditions fly in (None: the mission's own).
    fn disturbance(self) -> Option<scenario::Disturbance> {
        let (wind, gust, noise) = match self {
            Conditions::AsConfigured => return None,
            Conditions::Light => (2.0, 1.0, 0.05),
            Conditions::Strong => (5.0, 3.0, 0.2),
        };
        Some(scenario::Disturbance {
            wind_mean: [wind, 0.0, 0.0],
            gust_std: gust,
            position_noise_std: noise,
            velocity_noise_std: noise,
            obstacle_noise_std: noise,
            ..scenario::Disturbance::default()
        })
    }

    fn dir(self) -> &'static str {
        match self {
            Conditions::AsConfigured => "as-configured",
            Conditions::Light => "light",
            Conditions::Strong => "strong",
        }
    }
}

/// One planner under one condition, over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct WeatherRow {
    conditions: Conditions,
    planner: PlannerKind,
    runs: usize,
    worst_arrival_position_m: Option<crate::seeds::Spread>,
    worst_arrival_velocity_mps: Option<crate::seeds::Spread>,
    formation_error_m: Option<crate::seeds::Spread>,
    min_separation_m: Option<crate::seeds::Spread>,
    collisions: u64,
    missed_arrivals: u64,
}

impl WeatherRow {
    fn of(conditions: Conditions, planner: PlannerKind, runs: &[Metrics]) -> WeatherRow {
        use crate::seeds::{SeedMetric, Spread};
        let spread = |m: SeedMetric| Spread::of(&runs.iter().filter_map(|r| m.of(r)).collect::<Vec<f64>>());
        WeatherRow {
            conditions,
            planner,
            runs: runs.len(),
            worst_arrival_position_m: spread(SeedMetric::WorstArrivalPosition),
            worst_arrival_velocity_mps: spread(SeedMetric::WorstArrivalVelocity),
            formation_error_m: spread(SeedMetric::FormationError),
            min_separation_m: spread(SeedMetric::MinSeparation),
            collisions: runs.iter().map(|r| u64::from(r.collisions.total())).sum(),
            missed_arrivals: runs.iter().map(|r| r.missed_arrivals.len() as u64).sum(),
        }
    }
}

/// The metrics of every seed's runs, summarised.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct AcrossSeeds {
    /// Each row's `sides` are tau-G, DMPC and timed DMPC.
    #[serde(flatten)]
    across: crate::seeds::Across,
    /// No `[disturbance]` and no intruders: only PSO draws from the seed.
    calm: bool,
}

/// tau-G / DMPC; None (`null`) where DMPC's value is zero or either is not a number.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct Ratios {
    cost_total: Option<f64>,
    cost_tracking: Option<f64>,
    cost_tracking_legs: Vec<LegRatio>,
    replans_per_uav: Option<f64>,
    solve_ms_median: Option<f64>,
    solve_ms_p99: Option<f64>,
    /// The planners' time over every tick, tau-G / DMPC.
    planner_cpu_total: Option<f64>,
    formation_error: Option<f64>,
}

/// One tracking leg flown in both runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct LegRatio {
    task: usize,
    leg: usize,
    kind: LegKind,
    t0_s: f64,
    t1_s: f64,
    taug: f64,
    dmpc: f64,
    ratio: Option<f64>,
}

fn ratio(a: f64, b: f64) -> Option<f64> {
    (b.abs() > 0.0 && a.is_finite() && b.is_finite()).then(|| a / b)
}

impl Comparison {
    fn new(taug: Metrics, dmpc: Metrics, dmpc_timed: Metrics) -> Comparison {
        let ratios = Ratios::of(&taug, &dmpc);
        let ratios_timed = Ratios::of(&taug, &dmpc_timed);
        Comparison {
            config: taug.config.clone(),
            mode: taug.mode,
            seed: taug.seed,
            ratios,
            ratios_timed,
            taug,
            dmpc,
            dmpc_timed,
            across_seeds: None,
            weather: Vec::new(),
        }
    }
}

impl Ratios {
    /// tau-G's metrics over another planner's.
    fn of(t: &Metrics, d: &Metrics) -> Ratios {
        let legs = t
            .cost
            .tracking_legs
            .iter()
            .filter_map(|l| {
                let o = d.cost.tracking_legs.iter().find(|o| o.task == l.task && o.leg == l.leg)?;
                Some(LegRatio {
                    task: l.task,
                    leg: l.leg,
                    kind: l.kind,
                    t0_s: l.t0_s,
                    t1_s: l.t1_s,
                    taug: l.cost,
                    dmpc: o.cost,
                    ratio: ratio(l.cost, o.cost),
                })
            })
            .collect();
        Ratios {
            cost_total: ratio(t.cost.total, d.cost.total),
            cost_tracking: ratio(t.cost.tracking, d.cost.tracking),
            cost_tracking_legs: legs,
            replans_per_uav: ratio(t.replans_per_uav_mean, d.replans_per_uav_mean),
            solve_ms_median: ratio(t.local_solve_ms.median, d.local_solve_ms.median),
            solve_ms_p99: ratio(t.local_solve_ms.p99, d.local_solve_ms.p99),
            planner_cpu_total: ratio(t.planner_cpu.total_ms, d.planner_cpu.total_ms),
            formation_error: ratio(t.formation.mean_position_error_m, d.formation.mean_position_error_m),
        }
    }
}

pub fn run_cmd(a: &CompareArgs) -> Result<ExitCode, Failure> {
    let mission = app::cli::load_mission(&a.config)?;
    let name = mission.name().to_string();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("compare-{name}-{}", crate::mission::timestamp())));
    let defined = mission.uavs.len();
    let uavs = a.uavs.unwrap_or(defined);
    if uavs == 0 || uavs > defined {
        return Err(Failure::Usage(format!(
            "--uavs {uavs}: {} defines {defined} UAV(s); choose 1 to {defined}",
            a.config.display()
        )));
    }
    let base = a.seed.unwrap_or(mission.config.mission.seed);
    let seeds: Vec<u64> = (0..a.seeds).map(|k| base.wrapping_add(k)).collect();
    let mut ok = true;
    for (k, &seed) in seeds.iter().enumerate() {
        let root = if k == 0 { out.clone() } else { seed_dir(&out, seed) };
        match fly_planners(a, &mission, uavs, &root, if a.seeds == 1 { a.seed } else { Some(seed) })? {
            Flown::Interrupted => {
                tracing::warn!("interrupted; the results so far are in {}", out.display());
                return Ok(ExitCode::FAILURE);
            }
            Flown::Done { agents_ok } => ok &= agents_ok,
        }
    }
    let taug = store::read_run(&out.join("taug"))?;
    let dmpc = store::read_run(&out.join("dmpc"))?;
    let timed = store::read_run(&out.join(planner_dir(PlannerKind::DmpcTimed)))?;
    for (run, planner) in [(&taug, PlannerKind::TauG), (&dmpc, PlannerKind::Dmpc), (&timed, PlannerKind::DmpcTimed)] {
        if run.metrics.planner != planner {
            return Err(Failure::Other(anyhow::anyhow!(
                "{}: flown by {}, expected {planner}",
                out.join(planner_dir(planner)).join("metrics.json").display(),
                run.metrics.planner
            )));
        }
    }
    let mut across = None;
    if seeds.len() > 1 {
        let mut sides: [Vec<Metrics>; 3] =
            [vec![taug.metrics.clone()], vec![dmpc.metrics.clone()], vec![timed.metrics.clone()]];
        for &seed in &seeds[1..] {
            for (side, planner) in sides.iter_mut().zip([PlannerKind::TauG, PlannerKind::Dmpc, PlannerKind::DmpcTimed])
            {
                side.push(store::read_metrics(&seed_dir(&out, seed).join(planner_dir(planner)).join("metrics.json"))?);
            }
        }
        let refs: Vec<Vec<&Metrics>> = sides.iter().map(|s| s.iter().collect()).collect();
        let calm = mission.config.disturbance.is_calm() && mission.intruders.is_empty();
        let rows = crate::seeds::spreads(&refs);
        across = Some(AcrossSeeds { across: crate::seeds::Across { seeds: seeds.clone(), rows }, calm });
    }
    let mut weather = Vec::new();
    if !a.no_weather {
        let planners = [PlannerKind::TauG, PlannerKind::Dmpc, PlannerKind::DmpcTimed];
        for (i, planner) in planners.into_iter().enumerate() {
            let mut own = vec![[&taug.metrics, &dmpc.metrics, &timed.metrics][i].clone()];
            for &seed in &seeds[1..] {
                own.push(store::read_metrics(&seed_dir(&out, seed).join(planner_dir(planner)).join("metrics.json"))?);
            }
            weather.push(WeatherRow::of(Conditions::AsConfigured, planner, &own));
        }
        for conditions in [Conditions::Light, Conditions::Strong] {
            let mut windy = mission.clone();
            windy.config.disturbance = conditions.disturbance().unwrap_or(windy.config.disturbance);
            for planner in planners {
                let mut runs = Vec::new();
                for &seed in &seeds {
                    let dir =
                        out.join("weather").join(conditions.dir()).join(seed.to_string()).join(planner_dir(planner));
                    tracing::info!("flying {} in {} wind into {}", planner.label(), conditions.dir(), dir.display());
                    let opts = RunOptions { seed: Some(seed), ..RunOptions::new(planner, uavs) };
                    let result = world::run(windy.clone(), opts, &WallClock::new(), &mut |_| {})
                        .map_err(|e| Failure::Usage(e.to_string()))?;
                    store::write_run(&dir, &windy, &result.metrics, &result.recorder.samples)?;
                    runs.push(result.metrics);
                }
                weather.push(WeatherRow::of(conditions, planner, &runs));
            }
        }
    }
    let figures = plots::compare(&mission, &taug.figures_input(), &dmpc.figures_input())
        .map_err(|e| anyhow::anyhow!("drawing the figures: {e}"))?;
    let comparison =
        Comparison { across_seeds: across, weather, ..Comparison::new(taug.metrics, dmpc.metrics, timed.metrics) };
    store::write_json(&out.join("comparison.json"), &comparison)?;
    store::write_figures(&out.join("plots"), &figures)?;
    let report = report(&comparison, &figures);
    let path = out.join("report.md");
    std::fs::write(&path, &report).map_err(|e| Failure::Other(anyhow::anyhow!("writing {}: {e}", path.display())))?;
    crate::emit(&format!(
        "{report}\nwritten: {}/{{comparison.json,report.md,plots/,taug/,dmpc/,dmpc-timed/}}\n",
        out.display()
    ))?;
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// Where the runs of a seed after the first go.
fn seed_dir(out: &std::path::Path, seed: u64) -> PathBuf {
    out.join("seeds").join(seed.to_string())
}

/// How one seed's runs ended.
enum Flown {
    Interrupted,
    /// Both flew; `agents_ok` is false when an agent process was lost.
    Done {
        agents_ok: bool,
    },
}

/// Flies tau-G, DMPC and timed DMPC with `seed` into `root/taug`, `root/dmpc`, `root/dmpc-timed`.
fn fly_planners(
    a: &CompareArgs,
    mission: &scenario::Mission,
    uavs: usize,
    root: &std::path::Path,
    seed: Option<u64>,
) -> Result<Flown, Failure> {
    let mut ok = true;
    for planner in [PlannerArg::Taug, PlannerArg::Dmpc, PlannerArg::DmpcTimed] {
        let dir = root.join(planner_dir(planner.kind()));
        tracing::info!("flying {} into {}", planner.kind().label(), dir.display());
        if a.in_process {
            let opts = RunOptions { seed, ..RunOptions::new(planner.kind(), uavs) };
            let result = world::run(mission.clone(), opts, &WallClock::new(), &mut |_| {})
                .map_err(|e| Failure::Usage(e.to_string()))?;
            store::write_run(&dir, mission, &result.metrics, &result.recorder.samples)?;
        } else {
            let args = MissionArgs {
                config: Some(a.config.clone()),
                uavs: Some(uavs),
                out: Some(dir.clone()),
                speed: None,
                in_process: false,
                secure: false,
                plans_in_sense: false,
                planning: Planning { planner, solver: None, seed },
                comm: CommArgs::default(),
                threads: None,
                show: ShowArgs::default(),
                listen: None,
                connect: None,
                mode: None,
                zenoh_config: None,
                vehicles: crate::mission::VehiclesArg::Sim,
                mavlink_port: None,
            };
            let flown = fly_processes(&a.config, uavs, &dir, &args)?;
            if flown.interrupted {
                return Ok(Flown::Interrupted);
            }
            // A collision is a result to report, not a failure of the comparison; a lost agent is.
            ok &= flown.agents_ok;
        }
    }
    Ok(Flown::Done { agents_ok: ok })
}

/// The folder each planner's run is written to.
fn planner_dir(p: PlannerKind) -> &'static str {
    match p {
        PlannerKind::TauG => "taug",
        PlannerKind::Dmpc => "dmpc",
        PlannerKind::DmpcTimed => "dmpc-timed",
    }
}

/// A distance in metres, or `none` when the run had nothing to measure it against.
fn metres(v: Option<f64>, none: &str) -> String {
    v.map_or(none.to_string(), |d| format!("{d:.3} m"))
}

/// A number as JSON writes it (`91.0`, not `91`), as the report has always shown times.
fn json_number(x: f64) -> String {
    serde_json::to_string(&x).unwrap_or_else(|_| x.to_string())
}

/// Which planner a metric favours: `lower` says whether smaller is better.
fn winner(a: f64, b: f64, lower: bool) -> &'static str {
    winner_within(a, b, lower, 1e-9)
}

/// The same, calling values within `rel` of each other (relative) a tie: wall-clock times vary by
/// a few percent from run to run.
fn winner_within(a: f64, b: f64, lower: bool, rel: f64) -> &'static str {
    if !(a.is_finite() && b.is_finite()) {
        return "n/a";
    }
    let tol = rel * a.abs().max(b.abs()).max(if rel < 1e-6 { 1.0 } else { 0.0 });
    if (a - b).abs() <= tol {
        "tie"
    } else if (a < b) == lower {
        "tau-G DRHO"
    } else {
        "DMPC"
    }
}

/// The paper's tables from the two runs: every number is read from them.
fn report(c: &Comparison, figures: &[plots::Figure]) -> String {
    let (t, d) = (&c.taug, &c.dmpc);
    let mut o = String::new();
    say!(o, "# tau-G DRHO against DMPC and the timed DMPC on `{}`\n", c.config);
    say!(
        o,
        "The three planners flew the same mission, seed ({}) and world, {}. Every number below is read from \
         the three results folders (`taug/`, `dmpc/`, `dmpc-timed/`).\n",
        c.seed,
        match c.mode {
            RunMode::MultiProcess => "each as world-sim and one agent process per UAV over Zenoh",
            RunMode::InProcess => "in one process",
        }
    );
    if let Some(x) = &c.across_seeds {
        let list: Vec<String> = x.across.seeds.iter().map(u64::to_string).collect();
        say!(o, "## Across {} seeds\n", x.across.seeds.len());
        say!(
            o,
            "Each planner flew seeds {} (`seeds/<seed>/` beside the first). Mean ± standard deviation [minimum, \
             maximum] over the runs; the tables and figures after this one are seed {}'s.\n",
            list.join(", "),
            c.seed
        );
        if x.calm {
            say!(
                o,
                "This mission has no `[disturbance]` and no intruders: only PSO draws from the seed, so tau-G with \
                 SQP, DMPC and the world repeat exactly and only the computation times vary.\n"
            );
        }
        say!(o, "{}", crate::seeds::table(&["tau-G DRHO", "DMPC", "timed DMPC"], &x.across.rows));
    }
    say!(o, "## Receding optimizations and arrivals (paper Table 6)\n");
    say!(o, "| arrival | tau-G position error | tau-G velocity error | DMPC position error | DMPC velocity error |");
    say!(o, "|---|---|---|---|---|");
    for (x, y) in t.arrivals.iter().zip(&d.arrivals) {
        say!(
            o,
            "| t = {} s, task {} ({}) | {:.4} m | {:.4} m/s | {:.4} m | {:.4} m/s |",
            json_number(x.time_s),
            x.task,
            x.kind,
            x.mean_position_error_m,
            x.mean_velocity_error_mps,
            y.mean_position_error_m,
            y.mean_velocity_error_mps
        );
    }
    say!(
        o,
        "\nReceding optimizations per UAV (tau-G: DRHO replans; DMPC: one QP per period): tau-G {:.1}, DMPC {:.1}.\n",
        t.replans_per_uav_mean,
        d.replans_per_uav_mean
    );
    let has_tracking = !t.cost.tracking_legs.is_empty();
    let has_formation = t.formation.samples > 0;
    say!(o, "## Formation keeping (paper Table 7)\n");
    if has_formation {
        say!(o, "| planner | mean error | normalized by the slot spacing |");
        say!(o, "|---|---|---|");
        for (name, x) in [("tau-G", t), ("DMPC", d)] {
            say!(
                o,
                "| {name} | {:.3} m | {:.3} |",
                x.formation.mean_position_error_m,
                x.formation.mean_normalized_error
            );
        }
    } else {
        say!(o, "This mission keeps no formation.");
    }
    say!(o, "\n## The whole run (paper Table 8)\n");
    say!(
        o,
        "| planner | local problem median / p99 | solves, all | every tick: per UAV-second, tick p99, all | cost (eq. 19) | tracking cost | min separation | min distance to buildings | collisions UAV-UAV / UAV-building / UAV-ground |"
    );
    say!(o, "|---|---|---|---|---|---|---|---|---|");
    for (name, x) in [("tau-G", t), ("DMPC", d)] {
        let ls = &x.local_solve_ms;
        say!(
            o,
            "| {name} | {:.3} / {:.3} ms | {:.1} ms | {:.3} ms/s, {:.3} ms, {:.1} ms | {:.4} | {} | {} | {} | {} / {} / {} |",
            ls.median,
            ls.p99,
            ls.total(),
            x.planner_cpu.ms_per_sim_s,
            x.planner_cpu.tick_ms.p99,
            x.planner_cpu.total_ms,
            x.cost.total,
            if has_tracking { format!("{:.4}", x.cost.tracking) } else { "none".to_string() },
            metres(x.min_separation_m, "none"),
            metres(x.min_obstacle_distance_m, "no buildings"),
            x.collisions.uav_uav,
            x.collisions.uav_obstacle,
            x.collisions.uav_ground
        );
    }
    say!(o, "\n## The timed DMPC beside both (MATH.md 10)\n");
    say!(
        o,
        "The paper's DMPC drives to each goal position with no time. The timed DMPC (`--planner dmpc-timed`) keeps \
         its QP and tracks, over the horizon, a minimum-jerk reference that meets each goal's arrival time and \
         velocity, recomputed every period: the strongest fair DMPC. Same mission, seed and world.\n"
    );
    say!(o, "{}", crate::seeds::values(&["tau-G DRHO", "DMPC", "timed DMPC"], &[t, d, &c.dmpc_timed]));
    let rt = &c.ratios_timed;
    say!(
        o,
        "tau-G / timed DMPC: cost {}, tracking cost {}, planner time over every tick {}.\n",
        rt.cost_total.map_or("n/a".to_string(), |x| format!("{x:.4}")),
        rt.cost_tracking.map_or("n/a".to_string(), |x| format!("{x:.4}")),
        rt.planner_cpu_total.map_or("n/a".to_string(), |x| format!("{x:.3}"))
    );
    if !c.weather.is_empty() {
        say!(o, "\n## Under wind and sensor noise\n");
        say!(
            o,
            "Each planner flew the mission as configured and, in process, in light and strong wind with sensor \
             noise (`weather/<conditions>/<seed>/`), {} seed(s) each. Worst arrival error and formation error: mean \
             ± std [min, max] over the seeds; separation: the closest of any run; collisions and missed arrivals: \
             summed over the runs.\n",
            c.weather.first().map_or(0, |w| w.runs)
        );
        say!(
            o,
            "| conditions | planner | worst arrival position (m) | worst arrival velocity (m/s) | formation error (m) | min separation (m) | collisions | missed arrivals |"
        );
        say!(o, "|---|---|---|---|---|---|---|---|");
        let show = |s: Option<crate::seeds::Spread>| s.map_or("–".to_string(), |s| s.show());
        for w in &c.weather {
            say!(
                o,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                w.conditions.label(),
                w.planner.label(),
                show(w.worst_arrival_position_m),
                show(w.worst_arrival_velocity_mps),
                show(w.formation_error_m),
                w.min_separation_m.map_or("–".to_string(), |s| format!("{:.3}", s.min)),
                w.collisions,
                w.missed_arrivals
            );
        }
    }
    let r = &c.ratios;
    say!(o, "\n## Cost per tracking leg (paper Fig. 12)\n");
    if r.cost_tracking_legs.is_empty() {
        say!(o, "This mission has no tracking tasks.");
    } else {
        say!(o, "| task, leg | time | tau-G | DMPC | tau-G / DMPC |");
        say!(o, "|---|---|---|---|---|");
        for l in &r.cost_tracking_legs {
            say!(
                o,
                "| task {}, leg {} ({}) | {:.0}–{:.0} s | {:.4} | {:.4} | {:.3} |",
                l.task,
                l.leg,
                l.kind,
                l.t0_s,
                l.t1_s,
                l.taug,
                l.dmpc,
                l.ratio.unwrap_or(f64::NAN)
            );
        }
    }
    say!(o, "\n## Cost ratio tau-G / DMPC\n");
    let pct = |v: Option<f64>| {
        v.map_or("n/a".to_string(), |x| {
            format!("{:.1} % {}", (1.0 - x).abs() * 100.0, if x < 1.0 { "lower for tau-G" } else { "higher for tau-G" })
        })
    };
    say!(o, "- tracking tasks: {} (paper: 16.8 % lower)", pct(r.cost_tracking));
    say!(o, "- whole mission: {} (paper: 18.1 % lower)", pct(r.cost_total));
    say!(o, "\n## Which planner each metric favours\n");
    let nan = f64::NAN;
    let collisions = |x: &Metrics| f64::from(x.collisions.total());
    let rows: [(&str, f64, f64, bool); 9] = [
        ("collisions", collisions(t), collisions(d), true),
        ("minimum separation", t.min_separation_m.unwrap_or(nan), d.min_separation_m.unwrap_or(nan), false),
        (
            "minimum distance to buildings",
            t.min_obstacle_distance_m.unwrap_or(nan),
            d.min_obstacle_distance_m.unwrap_or(nan),
            false,
        ),
        (
            "worst arrival position error",
            t.worst_arrival_position_m().unwrap_or(nan),
            d.worst_arrival_position_m().unwrap_or(nan),
            true,
        ),
        (
            "worst arrival velocity error",
            t.worst_arrival_velocity_mps().unwrap_or(nan),
            d.worst_arrival_velocity_mps().unwrap_or(nan),
            true,
        ),
        ("formation error", t.formation.mean_position_error_m, d.formation.mean_position_error_m, true),
        ("receding optimizations per UAV", t.replans_per_uav_mean, d.replans_per_uav_mean, true),
        ("tracking cost (eq. 19)", t.cost.tracking, d.cost.tracking, true),
        ("whole-run cost (eq. 19)", t.cost.total, d.cost.total, true),
    ];
    say!(o, "| metric | tau-G | DMPC | better |");
    say!(o, "|---|---|---|---|");
    for (name, a, b, lower) in rows {
        // What the mission does not have is left out rather than called a tie.
        let absent = (name == "formation error" && !has_formation)
            || (name == "tracking cost (eq. 19)" && !has_tracking)
            || !(a.is_finite() && b.is_finite());
        if !absent {
            say!(o, "| {name} | {a:.4} | {b:.4} | {} |", winner(a, b, lower));
        }
    }
    let (ts, ds) = (&t.local_solve_ms, &d.local_solve_ms);
    for (name, a, b) in [
        ("computation per local problem, median (ms)", ts.median, ds.median),
        ("computation per local problem, p99 (ms)", ts.p99, ds.p99),
        ("computation in solves over the run (ms)", ts.total(), ds.total()),
        ("planner time per tick, every tick, p99 (ms)", t.planner_cpu.tick_ms.p99, d.planner_cpu.tick_ms.p99),
        ("planner time over the run, every tick (ms)", t.planner_cpu.total_ms, d.planner_cpu.total_ms),
    ] {
        say!(o, "| {name} | {a:.4} | {b:.4} | {} |", winner_within(a, b, true, 0.05));
    }
    say!(
        o,
        "\nTimes are the planner thread's CPU time. \"Every tick\" counts all a planner does each instant (taking in what it sensed and heard, the conflict check, its solves), not only its solves. Times within 5 % of each other count as a tie: they vary from run to run."
    );
    say!(o, "\n## Figures\n");
    for fig in figures {
        say!(o, "![{}](plots/{}.png)\n", fig.caption, fig.name);
    }
    o
}
