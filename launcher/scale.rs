//! `launcher scale`: generated missions flown at growing N, in process and as processes; the
//! curves (real-time factor, local solve times, broadcasts per agent) as `scale.json` and a figure.

use std::path::PathBuf;

use app::choices::{CommArgs, Planning, ShowArgs};
use app::clock::WallClock;
use app::store;
use clap::Args;
use results::scale::ScalePoint;
use scenario::generate::generate;
use world::RunOptions;

use crate::Failure;
use crate::generate::KindArg;
use crate::mission::{MissionArgs, fly_processes};

#[derive(Debug, Args)]
pub struct ScaleArgs {
    /// UAV counts to fly in process; 0 for none. Without this and --processes: 10,25,50,100.
    #[arg(long, value_delimiter = ',', value_name = "N,N,...")]
    pub in_process: Option<Vec<usize>>,
    /// UAV counts to fly as world-sim and one agent process each (lockstep); 0 for none.
    /// Without this and --in-process: 10,25,50.
    #[arg(long, value_delimiter = ',', value_name = "N,N,...")]
    pub processes: Option<Vec<usize>>,
    /// The generated mission (see `launcher generate`).
    #[arg(long, value_enum, default_value_t = KindArg::Grid)]
    pub kind: KindArg,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where the configs, the runs, scale.json and scale.png/.svg go.
    #[arg(long, value_name = "DIR", default_value = "runs/scale")]
    pub out: PathBuf,
    /// The process runs with world-sim carrying the plans in each Sense, no cell subscriptions
    /// (`launcher --plans-in-sense`).
    #[arg(long)]
    pub plans_in_sense: bool,
    /// Fly nothing: draw the figure and print the table again from the scale.json in --out.
    #[arg(long)]
    pub replot: bool,
}

/// The sizes flown when neither list is given.
const IN_PROCESS: [usize; 4] = [10, 25, 50, 100];
const PROCESSES: [usize; 3] = [10, 25, 50];

/// The sizes to fly in process and as processes: those asked for, only; the defaults when
/// neither list is given (and said so).
fn sizes(a: &ScaleArgs) -> Result<(Vec<usize>, Vec<usize>), Failure> {
    let some = |v: &[usize]| v.iter().copied().filter(|&n| n > 0).collect::<Vec<usize>>();
    let (in_process, processes) = match (&a.in_process, &a.processes) {
        (None, None) => {
            tracing::info!(
                "flying the default sizes: {IN_PROCESS:?} in process, {PROCESSES:?} as processes (--in-process and --processes choose)"
            );
            (IN_PROCESS.to_vec(), PROCESSES.to_vec())
        }
        (i, p) => (some(i.as_deref().unwrap_or_default()), some(p.as_deref().unwrap_or_default())),
    };
    if in_process.is_empty() && processes.is_empty() {
        return Err(Failure::Usage(
            "nothing to fly: give UAV counts to --in-process or --processes (0 means none)".into(),
        ));
    }
    Ok((in_process, processes))
}

pub fn run(a: &ScaleArgs) -> Result<(), Failure> {
    if a.replot {
        let path = a.out.join("scale.json");
        if !path.exists() {
            return Err(Failure::Usage(format!(
                "--replot: {} holds no scale.json (fly `launcher scale --out {}` first)",
                a.out.display(),
                a.out.display()
            )));
        }
        let points = store::read_scale(&path).map_err(|e| Failure::Usage(e.to_string()))?;
        return report(a, &points);
    }
    let (in_process, processes) = sizes(a)?;
    std::fs::create_dir_all(&a.out)
        .map_err(|e| Failure::Other(anyhow::anyhow!("creating {}: {e}", a.out.display())))?;
    let name = format!("{:?}", a.kind).to_lowercase();
    let config = |n: usize| -> Result<PathBuf, Failure> {
        let text = generate(a.kind.kind(false), n, a.seed).map_err(|e| Failure::Usage(e.to_string()))?;
        let path = a.out.join(format!("{name}{n}.toml"));
        std::fs::write(&path, text).map_err(|e| Failure::Other(anyhow::anyhow!("writing {}: {e}", path.display())))?;
        Ok(path)
    };
    let mut points = Vec::new();
    for &n in &in_process {
        let path = config(n)?;
        let mission = app::cli::load_mission(&path)?;
        tracing::info!("{name}{n}: in process");
        app::usage::reset_peak();
        let mut r = world::run(mission, RunOptions::new(planner::PlannerKind::TauG, n), &WallClock::new(), &mut |_| {})
            .map_err(|e| Failure::Usage(e.to_string()))?;
        r.metrics.world_peak_rss_mb = app::usage::peak_rss_mb();
        points.push(ScalePoint::new(&r.metrics));
    }
    for &n in &processes {
        let path = config(n)?;
        let dir = a.out.join(format!("{name}{n}-processes"));
        tracing::info!("{name}{n}: as {n} agent processes");
        let args = MissionArgs {
            config: Some(path.clone()),
            uavs: Some(n),
            out: Some(dir.clone()),
            speed: None,
            in_process: false,
            secure: false,
            plans_in_sense: a.plans_in_sense,
            planning: Planning { planner: app::choices::PlannerArg::Taug, solver: None, seed: None },
            comm: CommArgs::default(),
            threads: None,
            show: ShowArgs { view: None, no_record: true },
            listen: None,
            connect: None,
            mode: None,
            zenoh_config: None,
            vehicles: crate::mission::VehiclesArg::Sim,
            mavlink_port: None,
        };
        let flown = fly_processes(&path, n, &dir, &args)?;
        if flown.interrupted {
            return Err(Failure::Other(anyhow::anyhow!("interrupted at {n} UAVs as processes")));
        }
        points.push(ScalePoint::new(&flown.metrics));
    }
    store::write_json(&a.out.join("scale.json"), &points)?;
    report(a, &points)
}

/// The figure in --out, and the table on the standard output.
fn report(a: &ScaleArgs, points: &[ScalePoint]) -> Result<(), Failure> {
    let figure = plots::scale(points).map_err(|e| Failure::Other(e.into()))?;
    store::write_figures(&a.out, &[figure])?;
    let mut text = String::from(
        "| UAVs | mode | simulated | wall | x real time | solve median / p99 | heard per agent | on cell keys | startup | peak memory | largest agent | collisions | worst arrival |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let or_blank = |x: Option<f64>, unit: &str| x.map_or(String::new(), |v| format!("{v:.1} {unit}"));
    for p in points {
        text.push_str(&format!(
            "| {} | {} | {:.0} s | {:.1} s | {:.1}x | {:.2} / {:.1} ms | {:.0} | {} | {} | {} | {} | {} | {:.1} mm, {:.1} mm/s |\n",
            p.uavs,
            p.mode.as_str(),
            p.sim_time_s,
            p.wall_time_s,
            p.real_time_factor,
            p.solve_median_ms,
            p.solve_p99_ms,
            p.heard_per_agent,
            p.on_cell_keys_per_agent.map_or(String::new(), |v| format!("{v:.0}")),
            or_blank(p.startup_s, "s"),
            or_blank(p.world_peak_rss_mb, "MB"),
            or_blank(p.agent_peak_rss_mb, "MB"),
            p.collisions,
            p.max_arrival_error_m * 1e3,
            p.max_arrival_error_mps * 1e3,
        ));
    }
    text.push_str(&format!("\n{}: scale.json, scale.png, scale.svg\n", a.out.display()));
    crate::emit(&text)
}
