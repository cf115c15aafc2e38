//! `launcher --uavs N CONFIG`: runs a whole mission, as processes over Zenoh or in this process.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, anyhow};
use app::choices::{CommArgs, Planning, ShowArgs};
use app::clock::WallClock;
use app::show::Show;
use app::store;
use clap::Args;
use planner::Party;
use results::{ARRIVAL_TOLERANCE_M, ARRIVAL_TOLERANCE_MPS, Metrics, Progress, RunMode};
use world::RunOptions;

use crate::Failure;

/// Run a mission: `launcher --uavs 5 configs/urban.toml`.
#[derive(Debug, Clone, Args)]
pub struct MissionArgs {
    /// The mission config (TOML), e.g. configs/urban.toml.
    pub config: Option<PathBuf>,
    /// How many UAVs fly: the first N of the config (default: all).
    #[arg(long)]
    pub uavs: Option<usize>,
    /// Where to write metrics.json, track.csv and the processes' logs (default: runs/<config>-<time>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Fly in real time at this speed factor instead of lockstep (as fast as possible); with
    /// --in-process, pace the run to it. A run that cannot keep up says by how much.
    #[arg(long, value_name = "X")]
    pub speed: Option<f64>,
    /// Run the same mission in this process (the in-process runner) instead of as processes.
    #[arg(long)]
    pub in_process: bool,
    /// Fly over mutual TLS with the router's access control: development certificates and
    /// configs are made in OUT/certs (see `launcher certs`).
    #[arg(long, conflicts_with = "in_process")]
    pub secure: bool,
    /// As processes on one host: world-sim carries every plan a UAV heard in its Sense and the
    /// agents subscribe to no cell key (fewer, larger messages; the same flight).
    #[arg(long, conflicts_with = "in_process")]
    pub plans_in_sense: bool,
    #[command(flatten)]
    pub planning: Planning,
    /// The radio between the UAVs, over the config's [comm] (in process and as processes alike).
    #[command(flatten)]
    pub comm: CommArgs,
    /// Threads for the simulation's parallel parts (in process: the planners and the physics; as
    /// processes: world-sim's physics); default one per core. Results do not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub show: ShowArgs,
    /// As processes: where world-sim's router listens (Zenoh's `-l`, plain TCP), e.g.
    /// tcp/0.0.0.0:7447 to let a viewer or an agent elsewhere in; default a free port on
    /// 127.0.0.1. The agents connect to it (to 127.0.0.1 for an every-interface address).
    #[arg(short = 'l', long = "listen", value_name = "ENDPOINT", conflicts_with_all = ["in_process", "secure"])]
    pub listen: Option<String>,
    /// As processes: a Zenoh router already running (`launcher router -l tcp/HOST:PORT`, or
    /// zenohd) that world-sim and the agents connect to as clients, plain TCP, instead of
    /// world-sim's own router.
    #[arg(short = 'e', long = "connect", value_name = "ENDPOINT", conflicts_with_all = ["in_process", "secure", "listen", "vehicles"])]
    pub connect: Option<String>,
    /// As processes: the agents' Zenoh mode (Zenoh's `-m`; default client, each connected to
    /// world-sim's router or the one `-e` names). world-sim stays the router. Not with --secure:
    /// peers that find each other link directly, past the router's access control.
    #[arg(short = 'm', long = "mode", value_enum, conflicts_with_all = ["in_process", "secure"])]
    pub mode: Option<app::net::Mode>,
    /// As processes: a Zenoh configuration file (json5) for world-sim and every agent (Zenoh's
    /// `-c`); the launcher's own endpoints, mode and scouting override what it says.
    #[arg(short = 'c', long = "zenoh-config", value_name = "FILE", conflicts_with_all = ["in_process", "secure"])]
    pub zenoh_config: Option<PathBuf>,
    /// Who flies the vehicles: `sim` (world-sim flies them on the agents' plans and is their
    /// radio) or `mavlink` (world-sim simulates PX4-like autopilots that the agents fly over
    /// MAVLink, as they would real ones; the agents hear each other over Zenoh through a router
    /// the launcher runs; real time from a common epoch).
    #[arg(long, value_enum, default_value_t = VehiclesArg::Sim, conflicts_with_all = ["in_process", "plans_in_sense", "speed"])]
    pub vehicles: VehiclesArg,
    /// With --vehicles mavlink: the first UAV's MAVLink UDP port, the others' following it
    /// (PX4 SITL uses 14540 + i); default free ports.
    #[arg(long, value_name = "PORT", requires = "vehicles")]
    pub mavlink_port: Option<u16>,
}

/// Who flies the vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VehiclesArg {
    Sim,
    Mavlink,
}

/// How long before mission time 0 the programs of a `--vehicles mavlink` run are started, s:
/// time to open their links, stream setpoints for a second, switch to OFFBOARD and arm.
fn mavlink_lead(uavs: usize) -> f64 {
    3.0 + 0.1 * uavs as f64
}

/// A run flown over MAVLink: the links as the simulated autopilots saw them (the planners report
/// to no world-sim: their figures are in the agents' logs).
fn mavlink_lines(o: &mut String, m: &Metrics) {
    use std::fmt::Write as _;
    let l = &m.links;
    let lowest = l.iter().map(|x| x.rate_hz).fold(f64::INFINITY, f64::min);
    let fold = |f: fn(&results::LinkStats) -> f64| l.iter().map(f).fold(0.0, f64::max);
    let _ = writeln!(
        o,
        "{:<22} setpoints {lowest:.1} Hz per UAV at least; gaps median {:.1} ms, p99 {:.1} ms, max {:.1} ms (the worst UAV's)",
        "MAVLink links",
        fold(|x| x.gap_median_ms),
        fold(|x| x.gap_p99_ms),
        fold(|x| x.gap_max_ms)
    );
    let never: Vec<String> = l.iter().filter(|x| x.offboard_at_s.is_none()).map(|x| format!("U{}", x.uav)).collect();
    let latest = l.iter().filter_map(|x| x.offboard_at_s).fold(f64::NEG_INFINITY, f64::max);
    let lost: u32 = l.iter().map(|x| x.offboard_lost).sum();
    let _ = writeln!(
        o,
        "{:<22} {}; offboard stream lost {lost} time(s)",
        "OFFBOARD",
        if never.is_empty() {
            format!("every UAV in OFFBOARD and armed by t = {latest:.1} s")
        } else {
            format!("never in OFFBOARD: {}", never.join(", "))
        }
    );
    let _ = writeln!(o, "{:<22} in each agent's log (agent-N.log): they report to no world-sim", "planners");
}

/// `n` consecutive UDP ports free on 127.0.0.1, from `first` if given.
fn udp_ports(first: Option<u16>, n: usize) -> anyhow::Result<u16> {
    let free = |base: u16| -> bool {
        (0..n).all(|i| {
            u16::try_from(usize::from(base) + i).is_ok_and(|p| std::net::UdpSocket::bind(("127.0.0.1", p)).is_ok())
        })
    };
    if let Some(base) = first {
        return if free(base) {
            Ok(base)
        } else {
            Err(anyhow!(
                "--mavlink-port {base}: UDP ports {base} to {} are not all free on 127.0.0.1",
                usize::from(base) + n - 1
            ))
        };
    }
    // From a free port the system picked: usually its neighbours are free too.
    for _ in 0..50 {
        let base = std::net::UdpSocket::bind("127.0.0.1:0")?.local_addr()?.port();
        if usize::from(base) + n < 65536 && free(base) {
            return Ok(base);
        }
    }
    Err(anyhow!("no {n} consecutive free UDP ports on 127.0.0.1"))
}

/// `--connect ENDPOINT`: a router's plain TCP endpoint, and its port.
fn connect_endpoint(given: &str) -> Result<u16, Failure> {
    let bad = |why: &str| Failure::Usage(format!("--connect {given}: {why}"));
    let rest = given.strip_prefix("tcp/").ok_or_else(|| bad("the launcher connects in plain TCP (tcp/HOST:PORT)"))?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(|| bad("no port (tcp/HOST:PORT)"))?;
    if host.is_empty() {
        return Err(bad("no host (tcp/HOST:PORT)"));
    }
    port.parse().ok().filter(|&p| p > 0).ok_or_else(|| bad("the port must be 1 to 65535"))
}

/// `--listen ENDPOINT`: the endpoint world-sim listens on and the one the agents connect to.
fn listen_endpoints(given: &str) -> Result<(String, String), Failure> {
    let bad = |why: &str| Failure::Usage(format!("--listen {given}: {why}"));
    let rest = given
        .strip_prefix("tcp/")
        .ok_or_else(|| bad("the launcher listens in plain TCP (tcp/HOST:PORT); --secure picks its own TLS port"))?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(|| bad("no port (tcp/HOST:PORT)"))?;
    let port: u16 = port.parse().ok().filter(|&p| p > 0).ok_or_else(|| bad("the port must be 1 to 65535"))?;
    if host.is_empty() {
        return Err(bad("no host (tcp/HOST:PORT; tcp/0.0.0.0:PORT for every interface)"));
    }
    let reach = match host {
        "0.0.0.0" => "127.0.0.1",
        "[::]" => "[::1]",
        h => h,
    };
    Ok((given.to_string(), format!("tcp/{reach}:{port}")))
}

/// The in-process run's watch: the progress bar, the recording, the view, the pace.
struct Watching<'a> {
    bar: &'a mut Bar,
    show: &'a mut Show,
    failed: Option<app::show::ShowError>,
    pace: Option<Pace>,
}

/// `--speed X` in process: each instant waits for its wall-clock time, t / X after the start.
struct Pace {
    speed: f64,
    start: Instant,
}

impl Pace {
    fn wait(&self, t: f64) {
        let due = Duration::from_secs_f64((t / self.speed).max(0.0));
        if let Some(left) = due.checked_sub(self.start.elapsed()) {
            std::thread::sleep(left);
        }
    }
}

impl world::Watch for Watching<'_> {
    fn progress(&mut self, p: &Progress) {
        self.bar.show(p);
    }
    fn wants_frames(&self) -> bool {
        self.show.active()
    }
    fn map(&mut self, map: results::scene::SceneMap) {
        if let Err(e) = self.show.map(&map) {
            self.failed = Some(e);
        }
    }
    fn frame(&mut self, frame: results::scene::Frame) {
        self.show.frame(frame);
    }
    fn instant(&mut self, t: f64) {
        tracing::trace!(t, "instant");
        if let Some(pace) = &self.pace {
            pace.wait(t);
        }
    }
}

/// The live view ends with the run: say how to see it again.
fn replay_hint(a: &MissionArgs, out: &Path) {
    if a.show.view.is_some() && !a.show.no_record {
        tracing::info!("the live view ended with the run; to watch it again: launcher replay {}", out.display());
    }
}

/// `--view ADDR`, checked by binding it (a busy port or an address that is not this machine's
/// fails here, before anything starts), with a port of 0 turned into a free one (world-sim
/// serves what it is told).
fn resolve_view(addr: &str) -> Result<String, Failure> {
    let l = std::net::TcpListener::bind(addr).map_err(|e| Failure::Usage(format!("--view {addr}: {e}")))?;
    Ok(l.local_addr()?.to_string())
}

/// The launcher's `-v`/`-q`, passed on to world-sim and the agents it starts.
pub static VERBOSITY: std::sync::OnceLock<app::log::Verbosity> = std::sync::OnceLock::new();

/// UTC "YYYYmmdd-HHMMSS" (no date library needed for a folder name).
pub fn timestamp() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}{m:02}{d:02}-{:02}{:02}{:02}", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn stem(path: &Path) -> String {
    let s = path.file_stem().map_or("mission".to_string(), |s| s.to_string_lossy().into_owned());
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

pub fn run_mission(a: &MissionArgs) -> Result<ExitCode, Failure> {
    let Some(config) = &a.config else {
        return Err(Failure::Usage(
            "no mission config given: try `launcher --uavs 5 configs/urban.toml`, or `launcher --help`".to_string(),
        ));
    };
    a.planning.check().map_err(Failure::Usage)?;
    let mut mission = app::cli::load_mission(config)?;
    a.comm.apply(&mut mission.config.comm).map_err(Failure::Usage)?;
    if a.in_process {
        app::cli::use_threads(a.threads).map_err(Failure::Usage)?;
    }
    let defined = mission.uavs.len();
    let uavs = a.uavs.unwrap_or(defined);
    if uavs == 0 || uavs > defined {
        return Err(Failure::Usage(format!(
            "--uavs {uavs}: {} defines {defined} UAV(s); choose 1 to {defined}",
            config.display()
        )));
    }
    if let Some(x) = a.speed
        && !(x > 0.0 && x.is_finite())
    {
        return Err(Failure::Usage(format!("--speed {x}: must be a positive factor")));
    }
    if let Some(given) = &a.listen {
        listen_endpoints(given)?;
    }
    if let Some(given) = &a.connect {
        connect_endpoint(given)?;
    }
    if let Some(file) = &a.zenoh_config {
        zenoh::Config::from_file(file).map_err(|e| {
            Failure::Usage(format!("--zenoh-config {}: not a usable Zenoh configuration: {e}", file.display()))
        })?;
    }
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-{}", stem(config), timestamp())));
    let view = a.show.view.as_deref().map(resolve_view).transpose()?;
    if a.in_process {
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        let mut show =
            Show::new(&out, !a.show.no_record, view.as_deref()).map_err(|e| Failure::Usage(e.to_string()))?;
        if let Some(url) = show.url() {
            tracing::info!("the live view is at {url}");
        }
        let mut bar = Bar::new();
        let pace = a.speed.map(|speed| Pace { speed, start: Instant::now() });
        let mut watching = Watching { bar: &mut bar, show: &mut show, failed: None, pace };
        let mut result = world::run_watched(mission.clone(), a.options(uavs), &WallClock::new(), &mut watching)
            .map_err(|e| Failure::Usage(e.to_string()))?;
        result.metrics.world_peak_rss_mb = app::usage::peak_rss_mb();
        if let Some(speed) = a.speed {
            result.metrics.setup.clock = results::ClockMode::RealTime { speed };
        }
        if let Some(e) = watching.failed.take() {
            return Err(Failure::Other(e.into()));
        }
        bar.finish();
        app::clock::warn_if_slow(a.speed, result.metrics.sim_time_s, result.metrics.wall_time_s);
        show.finish().map_err(|e| Failure::Other(e.into()))?;
        store::write_run(&out, &mission, &result.metrics, &result.recorder.samples)?;
        crate::emit(&summary(&result.metrics, &out))?;
        replay_hint(a, &out);
        return Ok(exit_for(&result.metrics, true));
    }
    let a = &MissionArgs { show: ShowArgs { view, ..a.show.clone() }, ..a.clone() };
    if let Some(v) = &a.show.view {
        tracing::info!("the live view is at http://{v}/ once world-sim is up");
    }
    let flown = fly_processes(config, uavs, &out, a)?;
    app::clock::warn_if_slow(a.speed, flown.metrics.sim_time_s, flown.metrics.wall_time_s);
    crate::emit(&summary(&flown.metrics, &out))?;
    replay_hint(a, &out);
    if flown.interrupted {
        tracing::warn!("interrupted; the results so far are in {}", out.display());
        return Ok(ExitCode::FAILURE);
    }
    Ok(exit_for(&flown.metrics, flown.agents_ok && flown.world_ok))
}

impl MissionArgs {
    /// What the in-process runner is asked to fly.
    pub fn options(&self, uavs: usize) -> RunOptions {
        let p = &self.planning;
        RunOptions {
            planner: p.planner(),
            uavs,
            solver: p.solver(),
            seed: p.seed,
            until: None,
            fail: None,
            record_problems: false,
        }
    }
}

/// What a mission flown as processes left behind.
pub struct Flown {
    /// `metrics.json` as world-sim wrote it.
    pub metrics: Metrics,
    /// Every agent exited with status 0.
    pub agents_ok: bool,
    /// world-sim exited with status 0 (it does not after a collision or a lost agent).
    pub world_ok: bool,
    /// Ctrl-C stopped it early.
    pub interrupted: bool,
}

pub fn exit_for(m: &Metrics, agents_ok: bool) -> ExitCode {
    if m.safe() && agents_ok { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}

fn free_port() -> anyhow::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("finding a free port on 127.0.0.1")?;
    Ok(l.local_addr()?.port())
}

fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the launcher's own executable")?;
    let path = exe.with_file_name(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    if !path.exists() {
        return Err(anyhow!(
            "{} not found next to the launcher (build all binaries: cargo build --release)",
            path.display()
        ));
    }
    Ok(path)
}

/// Flies the mission as world-sim and one agent per UAV over Zenoh on 127.0.0.1; results land in `out`.
pub fn fly_processes(config: &Path, uavs: usize, out: &Path, a: &MissionArgs) -> Result<Flown, Failure> {
    // world-sim and the agents would each refuse it; say so once, before starting any.
    app::cli::check_zenoh_runtime_env().map_err(Failure::Usage)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display())).map_err(Failure::Other)?;
    let (listen, endpoint, port) = match (&a.listen, &a.connect) {
        (_, Some(router)) => (String::new(), router.clone(), connect_endpoint(router)?),
        (Some(given), None) => {
            let (listen, reach) = listen_endpoints(given)?;
            let port = reach.rsplit(':').next().and_then(|p| p.parse().ok()).unwrap_or_default();
            (listen, reach, port)
        }
        (None, None) => {
            let port = free_port().map_err(Failure::Other)?;
            let e = format!("{}/127.0.0.1:{port}", if a.secure { "tls" } else { "tcp" });
            (e.clone(), e, port)
        }
    };
    let mission_id = format!("{}-{}-{}", stem(config), std::process::id(), port);
    let ids: Vec<u32> = app::cli::load_mission(config)?.uavs[..uavs].iter().map(|u| u.id).collect();
    // With --secure: one certificate per program and their Zenoh configs, in the run folder.
    let certs = if a.secure {
        let dir = out.canonicalize().with_context(|| format!("resolving {}", out.display())).map_err(Failure::Other)?;
        let dir = dir.join("certs");
        let hosts = ["127.0.0.1".to_string()];
        let files =
            app::secure::generate(&app::secure::Plan { dir: &dir, uavs: &ids, hosts: &hosts, port, sites: &[] })
                .map_err(|e| Failure::Other(e.into()))?;
        app::secure::write(&dir, &files).map_err(|e| Failure::Other(e.into()))?;
        Some(dir)
    } else {
        None
    };
    // The secure run's own per-program configs, or the one the user gave for all.
    let zenoh_config = |name: &str| -> Vec<String> {
        match (&certs, &a.zenoh_config) {
            (Some(d), _) => vec!["-c".into(), d.join(name).display().to_string()],
            (None, Some(file)) => vec!["-c".into(), file.display().to_string()],
            (None, None) => Vec::new(),
        }
    };
    let mavlink = a.vehicles == VehiclesArg::Mavlink;
    // With --vehicles mavlink world-sim is no router: the launcher runs one for the agents, as
    // zenohd would on a real network, and mission time 0 is a wall-clock epoch given to all.
    let mut mavlink_args: Option<(u16, f64)> = None;
    let _router = if mavlink {
        if !a.comm.to_args().is_empty() {
            return Err(Failure::Usage(
                "--loss, --delay, --jitter and --burst model world-sim's radio; with --vehicles mavlink the agents' radio is the network itself"
                    .into(),
            ));
        }
        let base = udp_ports(a.mavlink_port, uavs).map_err(Failure::Other)?;
        let epoch = app::clock::unix_now() + mavlink_lead(uavs);
        mavlink_args = Some((base, epoch));
        let z = app::net::ZenohArgs {
            mode: Some(app::net::Mode::Router),
            connect: Vec::new(),
            listen: vec![listen.clone()],
            no_multicast_scouting: true,
            zenoh_config: certs.as_ref().map(|d| d.join("world-sim.json5")).or_else(|| a.zenoh_config.clone()),
        };
        let config = z.config(app::net::Mode::Router).map_err(Failure::Other)?;
        use zenoh::Wait as _;
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| Failure::Other(anyhow!("opening the agents' Zenoh router on {listen}: {e}")))?;
        Some(session)
    } else {
        None
    };
    let world_bin = sibling("world-sim").map_err(Failure::Other)?;
    let agent_bin = sibling("agent").map_err(Failure::Other)?;
    let log = |name: &str| -> anyhow::Result<Stdio> {
        let path = out.join(name);
        Ok(std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?.into())
    };
    let mut common: Vec<String> = vec!["--mission-id".into(), mission_id.clone(), "--no-multicast-scouting".into()];
    common.extend(a.planning.to_args());
    common.extend(VERBOSITY.get().map_or(Vec::new(), app::log::Verbosity::to_args));
    let mut wargs: Vec<String> = vec![
        config.display().to_string(),
        "--uavs".into(),
        uavs.to_string(),
        "--out".into(),
        out.display().to_string(),
        "--progress".into(),
    ];
    match mavlink_args {
        Some((base, epoch)) => {
            wargs.extend(["--mavlink".into(), base.to_string(), "--epoch".into(), format!("{epoch:.6}")])
        }
        None if a.connect.is_some() => {
            wargs.extend(["-m".into(), "client".into(), "-e".into(), endpoint.clone()]);
            wargs.extend(zenoh_config("world-sim.json5"));
        }
        None => {
            wargs.extend(["-l".into(), listen.clone()]);
            wargs.extend(zenoh_config("world-sim.json5"));
        }
    }
    wargs.extend(a.comm.to_args());
    if a.plans_in_sense {
        wargs.push("--plans-in-sense".into());
    }
    wargs.extend(a.show.to_args());
    if let Some(n) = a.threads {
        wargs.extend(["--threads".into(), n.to_string()]);
    }
    if let Some(x) = a.speed {
        wargs.extend(["--clock".into(), "realtime".into(), "--speed".into(), x.to_string()]);
    }
    wargs.extend(common.iter().cloned());
    let mut world = Command::new(&world_bin)
        .args(&wargs)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(log("world-sim.log").map_err(Failure::Other)?)
        .spawn()
        .with_context(|| format!("starting {}", world_bin.display()))
        .map_err(Failure::Other)?;
    // world-sim's stdout, line by line: its first line says its router listens.
    let (lines_tx, lines) = std::sync::mpsc::channel::<String>();
    if let Some(stdout) = world.stdout.take() {
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if lines_tx.send(line).is_err() {
                    break;
                }
            }
        });
    }
    // Readiness, not a sleep, and no knock on the port (a bare TCP connection to a TLS router is
    // a failed handshake in its log): the agents start once world-sim says it listens.
    if lines.recv_timeout(Duration::from_secs(15)).is_err() {
        stop_all(&mut world, &mut []);
        let log = std::fs::read_to_string(out.join("world-sim.log")).unwrap_or_default();
        let on =
            if a.connect.is_some() { format!("connecting to {endpoint}") } else { format!("listening on {listen}") };
        return Err(Failure::Other(anyhow!("world-sim did not start {on}: {}", log.trim())));
    }
    let mut agents: Vec<(u32, Child)> = Vec::new();
    for id in &ids {
        let mut args: Vec<String> =
            vec!["--id".into(), id.to_string(), config.display().to_string(), "-e".into(), endpoint.clone()];
        args.extend(common.iter().cloned());
        if let Some((base, epoch)) = mavlink_args {
            let i = ids.iter().position(|x| x == id).unwrap_or(0);
            args.extend([
                "--vehicle".into(),
                format!("mavlink:udpin:127.0.0.1:{}", usize::from(base) + i),
                "--epoch".into(),
                format!("{epoch:.6}"),
            ]);
        }
        if a.plans_in_sense {
            args.push("--no-subscribe".into());
        }
        args.extend(zenoh_config(&format!("agent-{id}.json5")));
        if let Some(mode) = a.mode {
            args.extend(["-m".into(), mode.as_str().into()]);
        }
        let child = Command::new(&agent_bin)
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log(&format!("agent-{id}.log")).map_err(Failure::Other)?)
            .spawn();
        match child {
            Ok(c) => agents.push((*id, c)),
            Err(e) => {
                stop_all(&mut world, &mut agents);
                return Err(Failure::Other(anyhow!("starting agent {id}: {e}")));
            }
        }
    }
    // Ctrl-C reaches the whole process group; the launcher stays to collect what the children write.
    let interrupted = Arc::new(AtomicBool::new(false));
    let stdin = Arc::new(Mutex::new(world.stdin.take()));
    {
        let interrupted = interrupted.clone();
        let stdin = stdin.clone();
        std::thread::spawn(move || {
            let Ok(rt) = tokio::runtime::Builder::new_current_thread().enable_all().build() else { return };
            rt.block_on(async {
                if tokio::signal::ctrl_c().await.is_ok() {
                    interrupted.store(true, Ordering::SeqCst);
                    if let Ok(mut guard) = stdin.lock()
                        && let Some(pipe) = guard.as_mut()
                    {
                        let _ = pipe.write_all(b"stop\n");
                        let _ = pipe.flush();
                    }
                }
            });
        });
    }
    let mut bar = Bar::new();
    // Each agent's peak memory (a running peak, so the last reading before it ends is its peak
    // but for that last stretch), read at every progress line and once more when world-sim ends.
    let mut peaks: BTreeMap<u32, f64> = BTreeMap::new();
    let mut read_peaks = |agents: &[(u32, Child)]| {
        for (id, child) in agents {
            if let Some(mb) = app::usage::peak_rss_mb_of(child.id()) {
                let peak = peaks.entry(*id).or_insert(mb);
                *peak = peak.max(mb);
            }
        }
    };
    for line in lines {
        // world-sim prints one `results::Progress` per line; anything else is not ours to show.
        if let Ok(p) = serde_json::from_str::<Progress>(&line) {
            bar.show(&p);
            read_peaks(&agents);
        }
    }
    read_peaks(&agents);
    bar.finish();
    let status = world.wait().context("waiting for world-sim").map_err(Failure::Other)?;
    let mut agents_ok = true;
    let deadline = Instant::now() + Duration::from_secs(5);
    for (id, child) in &mut agents {
        let code = loop {
            match child.try_wait() {
                Ok(Some(s)) => break s.code(),
                Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
            }
        };
        if code != Some(0) {
            agents_ok = false;
            tracing::warn!(
                uav = *id,
                "agent {id} ended with {} (log: {})",
                code.map_or("a signal or a kill".to_string(), |c| format!("exit status {c}")),
                out.join(format!("agent-{id}.log")).display()
            );
        }
    }
    let metrics_path = out.join("metrics.json");
    if !metrics_path.exists() {
        let tail = std::fs::read_to_string(out.join("world-sim.log")).unwrap_or_default();
        let tail: Vec<&str> = tail.lines().rev().take(5).collect();
        let why = tail.into_iter().rev().collect::<Vec<_>>().join("\n  ");
        return Err(Failure::Other(anyhow!(
            "world-sim ended ({status}) without writing {}:\n  {why}",
            metrics_path.display()
        )));
    }
    let mut metrics = store::read_metrics(&metrics_path)?;
    if mavlink {
        // world-sim never heard from the agents: the launcher knows their processes.
        metrics.agents = agents
            .iter()
            .map(|(uav, c)| results::AgentEntry { uav: *uav, pid: c.id(), peak_rss_mb: None, keys: Default::default() })
            .collect();
        metrics.setup.transport = if a.secure { results::Transport::Tls } else { results::Transport::Tcp };
        store::write_metrics(&metrics_path, &metrics)?;
    }
    if !peaks.is_empty() {
        for a in &mut metrics.agents {
            a.peak_rss_mb = peaks.get(&a.uav).copied();
        }
        store::write_metrics(&metrics_path, &metrics)?;
    }
    Ok(Flown { metrics, agents_ok, world_ok: status.success(), interrupted: interrupted.load(Ordering::SeqCst) })
}

fn stop_all(world: &mut Child, agents: &mut [(u32, Child)]) {
    let _ = world.kill();
    let _ = world.wait();
    for (_, c) in agents {
        let _ = c.kill();
        let _ = c.wait();
    }
}

/// A progress bar on a terminal, plain lines every 10 simulated seconds otherwise.
struct Bar {
    tty: bool,
    /// `-q`: no bar, no lines.
    quiet: bool,
    last_line: f64,
}

impl Bar {
    fn new() -> Self {
        let quiet = VERBOSITY.get().is_some_and(|v| v.quiet);
        Bar { tty: std::io::stderr().is_terminal(), quiet, last_line: -10.0 }
    }

    fn show(&mut self, p: &Progress) {
        let (t, end, replans) = (p.t, p.end, p.replans);
        let min_sep = p.min_separation.unwrap_or(f64::INFINITY);
        // `-v`: every simulated second as an event, in process as from world-sim.
        tracing::debug!(t, replans, min_separation = min_sep, "progress");
        if self.quiet {
            return;
        }
        let mut err = std::io::stderr().lock();
        if self.tty {
            let frac = if end > 0.0 { (t / end).clamp(0.0, 1.0) } else { 0.0 };
            let filled = (frac * 30.0).round() as usize;
            let _ = write!(
                err,
                "\r[{}{}] t = {t:6.1} / {end:.1} s  replans {replans:6}  min separation {min_sep:6.3} m",
                "#".repeat(filled),
                ".".repeat(30 - filled)
            );
            let _ = err.flush();
        } else if t - self.last_line >= 10.0 || t >= end {
            self.last_line = t;
            let _ = writeln!(err, "t = {t:.1} / {end:.1} s, replans {replans}, min separation {min_sep:.3} m");
        }
    }

    fn finish(&self) {
        if self.tty && !self.quiet {
            eprintln!();
        }
    }
}

/// `launcher summary RUN_DIR`.
#[derive(Debug, Clone, Args)]
pub struct SummaryArgs {
    /// A run's folder (the `--out` it was flown with): its metrics.json is read back.
    pub dir: PathBuf,
}

/// A finished run's summary again, from its `metrics.json` (read into the type that wrote it).
pub fn reprint(a: &SummaryArgs) -> Result<(), Failure> {
    let path = a.dir.join("metrics.json");
    if !path.exists() {
        let what = if a.dir.is_dir() { "holds no metrics.json" } else { "is not a folder" };
        return Err(Failure::Usage(format!("{}: {what} (give the --out folder of a run)", a.dir.display())));
    }
    let m = store::read_metrics(&path).map_err(|e| Failure::Usage(e.to_string()))?;
    crate::emit(&summary(&m, &a.dir))
}

/// The summary table printed after a mission.
pub fn summary(m: &Metrics, out: &Path) -> String {
    let mut o = String::new();
    say!(
        o,
        "mission {} ({}, {}, {}, seed {}): {} UAVs, {:.1} s simulated in {:.2} s ({:.0}x real time)",
        m.config,
        m.planner,
        m.mode,
        m.solver,
        m.seed,
        m.uavs,
        m.sim_time_s,
        m.wall_time_s,
        m.sim_time_s / m.wall_time_s.max(1e-9)
    );
    say!(o, "{:<22} {}", "flown", m.setup);
    let c = &m.collisions;
    say!(
        o,
        "{:<22} {} UAV-UAV, {} UAV-building, {} UAV-ground, {} UAV-intruder",
        "collisions",
        c.uav_uav,
        c.uav_obstacle,
        c.uav_ground,
        c.uav_intruder
    );
    match (m.min_separation_m, m.min_separation_at) {
        (Some(d), Some(at)) => {
            say!(o, "{:<22} {d:.3} m (t = {:.1} s, U{}-U{})", "min separation", at.t_s, at.uavs[0], at.uavs[1])
        }
        _ => say!(o, "{:<22} none (a single UAV)", "min separation"),
    }
    match (m.min_obstacle_distance_m, &m.min_obstacle_at) {
        (Some(d), Some(at)) => {
            say!(o, "{:<22} {d:.3} m (t = {:.1} s, U{} to {})", "min building distance", at.t_s, at.uav, at.building)
        }
        _ => say!(o, "{:<22} none (no buildings)", "min building distance"),
    }
    if let (Some(d), Some(at)) = (m.min_intruder_distance_m, &m.min_intruder_at) {
        say!(
            o,
            "{:<22} {d:.3} m from its surface (t = {:.1} s, U{} to {}); {} replans for sensed bodies",
            "min intruder distance",
            at.t_s,
            at.uav,
            at.intruder,
            m.replans_for_bodies
        );
    }
    for f in &m.failed_agents {
        say!(o, "{:<22} U{}'s agent at t = {:.1} s: its vehicle held, its radio silent", "agent gone", f.uav, f.t_s);
    }
    say!(o, "arrivals (4D goals):");
    for a in &m.arrivals {
        let uavs: Vec<String> = a.uavs.iter().map(|u| format!("U{u}")).collect();
        say!(
            o,
            "  t = {:6.1} s  task {} ({:<9}) {:<18} position mean {:.4} max {:.4} m, velocity mean {:.4} max {:.4} m/s",
            a.time_s,
            a.task,
            a.kind,
            uavs.join(","),
            a.mean_position_error_m,
            a.max_position_error_m,
            a.mean_velocity_error_mps,
            a.max_velocity_error_mps
        );
    }
    if !m.missed_arrivals.is_empty() {
        say!(
            o,
            "missed arrivals ({} beyond {} m or {} m/s):",
            m.missed_arrivals.len(),
            ARRIVAL_TOLERANCE_M,
            ARRIVAL_TOLERANCE_MPS
        );
        for a in &m.missed_arrivals {
            say!(
                o,
                "  U{} task {} at t = {:.1} s: {:.3} m, {:.3} m/s off ({})",
                a.uav,
                a.task,
                a.time_s,
                a.position_error_m,
                a.velocity_error_mps,
                a.reason
            );
        }
    }
    let fm = &m.formation;
    if fm.samples > 0 {
        say!(
            o,
            "{:<22} {:.3} m mean ({:.3} of the slot spacing)",
            "formation error",
            fm.mean_position_error_m,
            fm.mean_normalized_error
        );
    }
    if let Some(u) = m.per_uav.iter().max_by(|a, b| a.max_plan_deviation_m.total_cmp(&b.max_plan_deviation_m)) {
        say!(
            o,
            "{:<22} at most {:.3} m off the plan it flew (U{}, at the 10 Hz samples)",
            "tracking",
            u.max_plan_deviation_m,
            u.uav
        );
    }
    if m.setup.vehicles == results::Vehicles::Mavlink {
        mavlink_lines(&mut o, m);
    } else {
        say!(
            o,
            "{:<22} {:.1} per UAV; unresolved conflicts {}",
            "replans",
            m.replans_per_uav_mean,
            m.unresolved_conflicts
        );
        const SHOWN: usize = 5;
        for u in m.unresolved.iter().take(SHOWN) {
            let with = match u.with {
                Party::Neighbour(id) => format!("U{id}"),
                Party::Obstacle => "an obstacle".to_string(),
                Party::Body => "a sensed body".to_string(),
            };
            say!(
                o,
                "  t = {:.1} s: U{} with {with}, {:.3} m predicted at t = {:.1} s",
                u.t_s,
                u.uav,
                u.distance_m,
                u.predicted_at_s
            );
        }
        if m.unresolved.len() > SHOWN {
            say!(o, "  ... {} more in metrics.json", m.unresolved.len() - SHOWN);
        }
        let dc = &m.delay_check;
        if dc.waited > 0 {
            say!(
                o,
                "{:<22} {} new plans waited out the radio's delay before they flew, {} of them dropped instead",
                "delay check",
                dc.waited,
                dc.dropped
            );
        }
        let ls = &m.local_solve_ms;
        say!(
            o,
            "{:<22} median {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} solves)",
            "local problem",
            ls.median,
            ls.p99,
            ls.max,
            ls.count
        );
        let cpu = &m.planner_cpu;
        say!(
            o,
            "{:<22} {:.3} ms per UAV-second, tick median {:.3} ms, p99 {:.3} ms ({:.1} ms in all, CPU)",
            "planner, every tick",
            cpu.ms_per_sim_s,
            cpu.tick_ms.median,
            cpu.tick_ms.p99,
            cpu.total_ms
        );
        let msg = &m.messages;
        say!(
            o,
            "{:<22} sent {}, received {}, out of range {}, malformed {}",
            "messages",
            msg.sent,
            msg.received,
            msg.out_of_range,
            msg.malformed
        );
    }
    if let Some(s) = m.startup_s {
        say!(o, "{:<22} every agent ready {s:.2} s after world-sim started", "startup");
    }
    if let Some(mb) = m.world_peak_rss_mb {
        let who = if m.mode == RunMode::InProcess { "this process" } else { "world-sim" };
        say!(o, "{:<22} {mb:.1} MB peak resident ({who})", "memory");
    }
    if let Some(a) = m.agent_memory() {
        say!(o, "{:<22} median {:.1} MB, largest {:.1} MB peak resident", "agents' memory", a.median_mb, a.largest_mb);
    }
    say!(o, "{:<22} {}", "results", out.display());
    o
}
