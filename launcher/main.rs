//! `launcher`: the user's entry point: runs missions, checks configs, samples and flies trajectories.

/// Appends one formatted line to a `String` (writing to a `String` cannot fail).
macro_rules! say {
    ($o:expr, $($t:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($o, $($t)*);
    }};
}

mod args;
mod certs;
mod check;
mod compare;
mod generate;
mod mission;
mod network;
mod replay;
mod router;
mod scale;
mod seeds;
mod solvers;
mod track;
mod trajectory;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// tauswarm: decentralized 4D trajectories for UAV teams with the improved tau-G strategy.
///
/// `launcher --uavs 5 configs/urban.toml` flies a mission: world-sim and one agent process per UAV
/// over Zenoh (or `--in-process`); the subcommands check configs and sample, fly and compare pieces.
#[derive(Debug, Parser)]
#[command(name = "launcher", version = app::cli::version(), about, long_about = None, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    verbosity: app::log::Verbosity,
    #[command(flatten)]
    mission: mission::MissionArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// A development CA, certificates and Zenoh configs for a secure run (mutual TLS, access control).
    Certs(certs::CertsArgs),
    /// Validate a mission config and summarize it (exit 2 with the precise error if it is invalid).
    Check(check::CheckArgs),
    /// Print the shell completion script for SHELL (e.g. `launcher completions bash > ~/.local/share/bash-completion/completions/launcher`).
    Completions {
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// tau-G DRHO against the DMPC baseline and the timed DMPC on one mission: the three runs, comparison.json, report.md, plots.
    Compare(compare::CompareArgs),
    /// A mission config made to order (swap, grid, forest, corridor) for N UAVs, feasible by construction.
    Generate(generate::GenerateArgs),
    /// The mission in process over a grid of radio losses and delays, per planner: collisions, separation, arrivals.
    Network(network::NetworkArgs),
    /// Generated missions at growing N, in process and as processes: scale.json and the scale curves' figure.
    Scale(scale::ScaleArgs),
    /// The paper's Table 4: fly the mission in process with SQP and with PSO and compare the local solves.
    Solvers(solvers::SolversArgs),
    /// A Zenoh router for a network with no world-sim (agents flying vehicles over MAVLink), until Ctrl-C.
    Router(router::RouterArgs),
    /// Serve a recorded run (run.mcap) in the live view's page: play, pause, seek, speed.
    Replay(replay::ReplayArgs),
    /// Print a finished run's summary again from its metrics.json (exit 2 if RUN_DIR holds none).
    Summary(mission::SummaryArgs),
    /// Sample one improved tau-G trajectory: position, velocity and acceleration over time.
    Trajectory(trajectory::TrajectoryArgs),
    /// Fly Corke's quadrotor along one tau-G trajectory (same arguments) and report the tracking errors.
    Track(track::TrackArgs),
}

/// Writes a command's output to stdout in one go; a closed pipe surfaces as an error, not a panic.
pub fn emit(text: &str) -> Result<(), Failure> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}

/// The completion script for `shell`, on stdout.
fn completions(shell: clap_complete::Shell) -> Result<(), Failure> {
    use clap::CommandFactory as _;
    let mut script = Vec::new();
    clap_complete::generate(shell, &mut Cli::command(), "launcher", &mut script);
    emit(&String::from_utf8_lossy(&script))
}

/// What a command failed with: usage errors exit 2, everything else 1.
#[derive(Debug)]
pub enum Failure {
    /// Bad input: one line naming the argument and why.
    Usage(String),
    Other(anyhow::Error),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

impl From<std::io::Error> for Failure {
    fn from(e: std::io::Error) -> Self {
        Failure::Other(e.into())
    }
}

impl From<app::store::StoreError> for Failure {
    fn from(e: app::store::StoreError) -> Self {
        Failure::Other(e.into())
    }
}

impl From<app::cli::LoadError> for Failure {
    /// A config that cannot be read or flown is the user's input: exit 2, one line.
    fn from(e: app::cli::LoadError) -> Self {
        Failure::Usage(e.to_string())
    }
}

/// A first argument that is neither a subcommand nor a config file but one or two letters off a
/// subcommand's name: a typo, said as one (clap would take it for the config and then complain
/// that a subcommand cannot follow it).
fn mistyped_command(args: &[std::ffi::OsString]) -> Option<String> {
    use clap::CommandFactory as _;
    let first = args.get(1)?.to_str()?;
    if first.starts_with('-') || first.ends_with(".toml") || std::path::Path::new(first).exists() {
        return None;
    }
    let cli = Cli::command();
    let names: Vec<&str> = cli.get_subcommands().map(|c| c.get_name()).collect();
    if names.contains(&first) {
        return None;
    }
    let near = names.into_iter().min_by_key(|n| edit_distance(first, n)).filter(|n| edit_distance(first, n) <= 2)?;
    Some(format!("'{first}' is neither a subcommand nor a config file: did you mean `launcher {near}`?"))
}

/// Levenshtein distance between two short words.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let here = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(here + 1);
            prev = here;
        }
    }
    row[b.len()]
}

fn main() -> ExitCode {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    if let Some(line) = mistyped_command(&args) {
        eprintln!("error: {line}");
        return ExitCode::from(app::cli::USAGE);
    }
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => return app::cli::exit_for_clap_error(e),
    };
    app::log::init("launcher", cli.verbosity);
    mission::VERBOSITY.set(cli.verbosity).ok();
    let result = match cli.command {
        None => mission::run_mission(&cli.mission),
        Some(Command::Certs(a)) => certs::run(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Check(a)) => check::run(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Completions { shell }) => completions(shell).map(|()| ExitCode::SUCCESS),
        Some(Command::Compare(a)) => compare::run_cmd(&a),
        Some(Command::Generate(a)) => generate::run(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Network(a)) => network::run_cmd(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Replay(a)) => replay::run(&a),
        Some(Command::Router(a)) => router::run(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Summary(a)) => mission::reprint(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Scale(a)) => scale::run(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Solvers(a)) => solvers::run_cmd(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Trajectory(a)) => trajectory::run(&a).map(|()| ExitCode::SUCCESS),
        Some(Command::Track(a)) => track::run(&a).map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(Failure::Usage(line)) => {
            eprintln!("error: {line}");
            ExitCode::from(app::cli::USAGE)
        }
        Err(Failure::Other(e)) => {
            // A closed pipe (e.g. `| head`) is not a failure of ours.
            if e.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe) {
                return ExitCode::SUCCESS;
            }
            let _ = writeln!(std::io::stderr(), "error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
