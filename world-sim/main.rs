//! `world-sim`: owns simulated time and the world; talks to the agents over Zenoh, in lockstep or real time.
//! With `--mavlink PORT` it only simulates the vehicles, as PX4-like autopilots (`mavlink.rs`).

mod mavlink;

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use app::choices::{CommArgs, Planning, ShowArgs};
use app::door::{Door, Refused};
use app::log::Repeats;
use app::show::Show;
use app::{cli, net, store};
use brain::{Broadcast, Shared};
use clap::{Parser, ValueEnum};
use proto::{
    Body, CellKeys, Channel, Control, Fetch, Heard, Kept, Keys, MissionDigest, Ready, Said, Sender, Sense, Stamp,
};
use results::{AgentEntry, RunMode};
use tokio::sync::mpsc;
use tracing::{error, info, warn};
use world::{Lockstep, RunOptions};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::SampleKind;

/// How often partial results are written, simulated s.
const SAVE_EVERY: f64 = 10.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ClockKind {
    /// As fast as possible; every instant waits for every live agent (deterministic).
    Lockstep,
    /// Paced to the wall clock times `--speed`; late agents are not waited for.
    Realtime,
}

/// The simulated world of a tauswarm mission: vehicles, leader, buildings, sensing, ground truth.
#[derive(Debug, Parser)]
#[command(name = "world-sim", version = app::cli::version(), about, long_about = None)]
struct Args {
    /// The mission config (TOML).
    config: PathBuf,
    /// How many UAVs fly (the first N of the config).
    #[arg(long)]
    uavs: usize,
    /// Names this mission's Zenoh keys (agents must use the same).
    #[arg(long, default_value = "default")]
    mission_id: String,
    /// Where to write metrics.json and track.csv.
    #[arg(long, default_value = "runs/world-sim")]
    out: PathBuf,
    /// What the agents were told (the metrics name it).
    #[command(flatten)]
    planning: Planning,
    /// The radio between the UAVs (world-sim is their radio), over the config's [comm].
    #[command(flatten)]
    comm: CommArgs,
    /// Carry every broadcast a UAV heard whole in its Sense, rather than name those the senders
    /// put on their cell keys (for agents run with `--no-subscribe` on one host: fewer, larger
    /// messages; the same flight).
    #[arg(long)]
    plans_in_sense: bool,
    /// Threads for the vehicles of a physics step; default one per core (results do not depend on it).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// run.mcap in --out, and the live view.
    #[command(flatten)]
    show: ShowArgs,
    #[arg(long, value_enum, default_value_t = ClockKind::Lockstep)]
    clock: ClockKind,
    /// Real-time speed factor (with --clock realtime).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// How long to wait for every agent to be ready, s.
    #[arg(long, default_value_t = 30.0)]
    ready_timeout: f64,
    /// How long an agent may take for one instant before it counts as failed, s.
    #[arg(long, default_value_t = 10.0)]
    step_timeout: f64,
    /// Print one JSON progress line per simulated second on stdout, and a first one (t = 0) as
    /// soon as the router listens: a launcher starts the agents on it.
    #[arg(long)]
    progress: bool,
    /// Simulate the vehicles only: each UAV is a PX4-like autopilot on its own UDP link,
    /// sending to its agent on PORT + i (PX4 SITL's offboard link sends to 14540 + i), in real
    /// time from --epoch. The agents are their own radio; no Zenoh here.
    #[arg(long, value_name = "PORT")]
    mavlink: Option<u16>,
    /// The host UAV i's agent listens on (with --mavlink): once per UAV in order, the last one
    /// given for the rest (one host for all by default).
    #[arg(long, value_name = "HOST", default_value = "127.0.0.1")]
    mavlink_host: Vec<String>,
    /// Mission time 0 on this machine's clock, Unix seconds (with --mavlink; the agents are given
    /// the same).
    #[arg(long, value_name = "UNIX_S")]
    epoch: Option<f64>,
    #[command(flatten)]
    zenoh: net::ZenohArgs,
    #[command(flatten)]
    verbosity: app::log::Verbosity,
}

enum Event {
    Done(String, Vec<u8>),
    /// A UAV's agent token appeared (true) or vanished (false); None for a key that names no UAV.
    Alive(Option<u32>, bool),
    Stop(Stop),
}

/// Why the mission ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    Completed,
    /// Ctrl-C.
    Interrupted,
    /// The launcher wrote "stop" on standard input.
    ByLauncher,
    /// The event loop's channel closed (the program is ending anyway).
    ChannelClosed,
}

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Stop::Completed => "completed",
            Stop::Interrupted => "interrupted",
            Stop::ByLauncher => "stopped by the launcher",
            Stop::ChannelClosed => "event channel closed",
        })
    }
}

fn main() -> ExitCode {
    match cli::parse::<Args>() {
        Ok(args) => cli::run_main("world-sim", cli::Role::Router, args.verbosity, run(args)),
        Err(code) => code,
    }
}

async fn run(args: Args) -> Result<ExitCode> {
    let started = Instant::now();
    let mut mission = match cli::mission_or_exit(&args.config) {
        Ok(m) => m,
        Err(code) => return Ok(code),
    };
    // The file as loaded, before world-sim's own radio flags: the agents load the same file.
    let digest = args.planning.digest(&args.config, &mission.config);
    if let Err(e) = args
        .planning
        .check()
        .and_then(|()| args.comm.apply(&mut mission.config.comm))
        .and_then(|()| cli::use_threads(args.threads))
    {
        error!("{e}");
        return Ok(ExitCode::from(cli::USAGE));
    }
    let keys = match cli::keys_or_exit(&args.mission_id) {
        Ok(k) => k,
        Err(code) => return Ok(code),
    };
    let p = args.planning;
    let opts = RunOptions {
        planner: p.planner(),
        uavs: args.uavs,
        solver: p.solver(),
        seed: p.seed,
        until: None,
        fail: None,
        record_problems: false,
    };
    let mut ls = match Lockstep::new(mission, opts) {
        Ok(ls) => ls,
        Err(e) => {
            error!("{e}");
            return Ok(ExitCode::from(2));
        }
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut show = match Show::new(&args.out, !args.show.no_record, args.show.view.as_deref()) {
        Ok(s) => s,
        Err(e) => {
            error!("{e}");
            return Ok(ExitCode::from(cli::USAGE));
        }
    };
    if let Some(url) = show.url() {
        info!("the live view is at {url}");
    }
    if show.active() {
        ls.watch();
        show.map(&ls.scene_map())?;
    }
    if let Some(port) = args.mavlink {
        let Some(epoch) = args.epoch.filter(|e| e.is_finite()) else {
            error!("--mavlink {port} needs --epoch UNIX_S: mission time 0, the same the agents are given");
            discard(show, &args.out);
            return Ok(ExitCode::from(cli::USAGE));
        };
        if let Err(e) = app::clock::check_epoch(epoch, ls.end_time(), app::clock::unix_now()) {
            error!("{e}");
            discard(show, &args.out);
            return Ok(ExitCode::from(cli::USAGE));
        }
        if args.speed != 1.0 || args.plans_in_sense {
            error!(
                "--mavlink flies in real time with the agents as the radio: --speed and --plans-in-sense do not apply"
            );
            discard(show, &args.out);
            return Ok(ExitCode::from(cli::USAGE));
        }
        let links = mavlink::Links { hosts: args.mavlink_host.clone(), port, epoch };
        let ok = tokio::task::block_in_place(|| mavlink::run(ls, &mut show, &links, &args.out, args.progress))?;
        tokio::task::block_in_place(|| show.finish()).context("finishing the recording")?;
        return Ok(mavlink::exit(ok));
    }
    if args.epoch.is_some() {
        error!("--epoch is for --mavlink (a lockstep or real-time world-sim keeps its own time)");
        discard(show, &args.out);
        return Ok(ExitCode::from(cli::USAGE));
    }
    let ids: Vec<u32> = ls.world().mission().uavs[..args.uavs].iter().map(|u| u.id).collect();
    let link = args.zenoh.link(net::Mode::Router)?;
    info!(
        "mission {} ({}, digest {}), mission id {}, UAVs {}; {link}; waiting up to {} s for their agents",
        ls.world().mission().config.mission.name,
        args.config.display(),
        digest.hex(),
        args.mission_id,
        list_ids(&ids),
        args.ready_timeout
    );
    if link.open_to_all() && args.zenoh.zenoh_config.is_none() {
        warn!(
            "plain TCP on every interface: anyone who reaches this machine can join the mission; \
             run `launcher certs` and pass -c for TLS and access control, or -l tcp/127.0.0.1:7447 to stay on this machine"
        );
    }
    let mut net = match Net::open(&args, &keys, &ids).await {
        Ok(net) => net,
        Err(e) => {
            discard(show, &args.out);
            return Err(e);
        }
    };
    if args.progress {
        // The router listens: a readiness line, so nobody has to knock on the port to know.
        print_progress(&ls);
    }
    let mut fleet = Fleet::new(ids, digest);
    let mut stop = match wait_ready(&mut net, &mut ls, &mut fleet, &args).await? {
        Waited::Ready(stop) => stop,
        Waited::Refused(why) => {
            error!("{why}; nothing flew");
            net.shutdown(ls.time(), format!("world-sim refused an agent: {why}")).await;
            let _ = net.session.close().await;
            discard(show, &args.out);
            return Ok(ExitCode::from(cli::USAGE));
        }
        Waited::Missing(why) => {
            net.shutdown(ls.time(), "agents missing").await;
            let _ = net.session.close().await;
            discard(show, &args.out);
            bail!("{why}");
        }
    };
    let startup = started.elapsed().as_secs_f64();
    info!("{} agents ready {startup:.2} s after world-sim started", fleet.ids.len());
    let wall0 = Instant::now();
    let mut next_progress = 0.0;
    let mut unbuildable = Repeats::default();
    let mut next_save = SAVE_EVERY;
    // The partial track grows by what is new at each save.
    let mut partial_track: Option<store::TrackWriter> = None;
    while stop.is_none() {
        let t = ls.time();
        tracing::trace!(t, agents = fleet.alive.len(), "instant");
        send_senses(&mut net, &mut ls, &fleet, args.plans_in_sense).await?;
        let answers = gather(&mut net, &mut ls, &mut fleet, &args, &mut stop).await;
        apply(&mut ls, answers, &mut unbuildable);
        if let Some(frame) = ls.frame() {
            show.frame(frame);
        }
        if args.progress && t >= next_progress {
            next_progress = t + 1.0;
            print_progress(&ls);
        }
        if args.clock == ClockKind::Realtime {
            let due = Duration::from_secs_f64((t / args.speed).max(0.0));
            let elapsed = wall0.elapsed();
            if due > elapsed {
                tokio::time::sleep(due - elapsed).await;
            }
        }
        if t >= next_save {
            // Partial results every 10 simulated seconds: a crash loses at most that much.
            next_save = t + SAVE_EVERY;
            let m = ls.metrics_so_far(RunMode::MultiProcess, wall0.elapsed().as_secs_f64());
            // Files on another thread, so Zenoh's one worker (this loop's) keeps its links alive.
            let saved = tokio::task::block_in_place(|| {
                store::write_metrics(&args.out.join("metrics.json"), &m).and_then(|()| {
                    let track = match &mut partial_track {
                        Some(t) => t,
                        None => {
                            partial_track.insert(store::TrackWriter::create(&args.out.join("track.csv"), &m.ids())?)
                        }
                    };
                    track.append(ls.samples())
                })
            });
            if let Err(e) = saved {
                // Written again whole next time: a failed append may have left part of a row.
                partial_track = None;
                warn!(t, "partial results not written: {e}");
            }
        }
        if !ls.advance() {
            break;
        }
    }
    drop(partial_track);
    let reason = stop.unwrap_or(Stop::Completed);
    net.shutdown(ls.time(), reason).await;
    let mission = ls.world().mission().clone();
    let mut result = ls.finish(RunMode::MultiProcess, wall0.elapsed().as_secs_f64());
    result.metrics.agents = fleet
        .pids
        .iter()
        .map(|(&uav, &pid)| {
            let keys = fleet.index.get(&uav).map(|&i| fleet.keys[i]).unwrap_or_default();
            AgentEntry { uav, pid, peak_rss_mb: None, keys }
        })
        .collect();
    result.metrics.startup_s = Some(startup);
    result.metrics.setup.clock = match args.clock {
        ClockKind::Lockstep => results::ClockMode::Lockstep,
        ClockKind::Realtime => results::ClockMode::RealTime { speed: args.speed },
    };
    if link.listen.iter().chain(&link.connect).any(|e| e.starts_with("tls/")) {
        result.metrics.setup.transport = results::Transport::Tls;
    }
    result.metrics.world_peak_rss_mb = app::usage::peak_rss_mb();
    let m = &result.metrics;
    if args.clock == ClockKind::Realtime {
        app::clock::warn_if_slow(Some(args.speed), m.sim_time_s, m.wall_time_s);
    }
    // The figures take a while: on another thread, so the shutdown above goes out meanwhile.
    tokio::task::block_in_place(|| {
        store::write_run(&args.out, &mission, m, &result.recorder.samples).context("writing the results")?;
        show.finish().context("finishing the recording")
    })?;
    info!(
        "{reason} at t = {:.1} s; collisions {} UAV-UAV, {} UAV-building; min separation {:.3} m; results in {}",
        m.sim_time_s,
        m.collisions.uav_uav,
        m.collisions.uav_obstacle,
        m.min_separation_m.unwrap_or(f64::INFINITY),
        args.out.display()
    );
    let _ = net.session.close().await;
    // A lost agent that came back (restarted with its id) leaves the mission whole.
    let ok = m.safe() && fleet.alive.len() == fleet.ids.len() && reason == Stop::Completed;
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// What world-sim keeps open on the network while it runs: the router session, the subscriptions
/// and signal watchers feeding `rx`, and the publishers.
struct Net {
    session: zenoh::Session,
    _token: LivelinessToken,
    _dones: Subscriber<()>,
    _alive: Subscriber<()>,
    sense: Vec<Publisher<'static>>,
    control: Publisher<'static>,
    rx: mpsc::UnboundedReceiver<Event>,
    /// Numbers and dates what world-sim sends.
    stamp: Stamp,
    /// Refuses malformed, replayed, duplicated, mismatched and future messages on `done/*`.
    door: Door,
    /// The broadcasts the `Sense`s named lately, for the agents that fetch one.
    named: BTreeMap<(u32, u64), Arc<Shared>>,
}

impl Net {
    async fn open(args: &Args, keys: &Keys, ids: &[u32]) -> Result<Net> {
        let session = args.zenoh.open(net::Mode::Router).await?;
        let token = net::token(&session, keys.alive_world()).await?;
        let (tx, rx) = mpsc::unbounded_channel::<Event>();
        let dones = net::forward(&session, keys.dones(), &tx, |s| {
            Event::Done(s.key_expr().to_string(), s.payload().to_bytes().into_owned())
        })
        .await?;
        let alive_keys = keys.clone();
        let alive = net::forward_liveliness(&session, keys.alives(), &tx, move |s| {
            // A token outside the UAV pattern cannot happen under our key prefix; map it to no one.
            Event::Alive(alive_keys.uav_of(s.key_expr().as_str()), s.kind() == SampleKind::Put)
        })
        .await?;
        let tx_stop = tx.clone();
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                let _ = tx_stop.send(Event::Stop(Stop::Interrupted));
            }
        });
        // The launcher asks for a clean stop by writing "stop" on our standard input.
        std::thread::spawn(move || {
            let mut line = String::new();
            while std::io::stdin().read_line(&mut line).is_ok_and(|n| n > 0) {
                if line.trim() == "stop" {
                    let _ = tx.send(Event::Stop(Stop::ByLauncher));
                    return;
                }
                line.clear();
            }
        });
        let mut sense = Vec::new();
        for id in ids {
            sense.push(net::publisher(&session, keys.sense(*id)).await?);
        }
        let control = net::publisher(&session, keys.control()).await?;
        Ok(Net {
            session,
            _token: token,
            _dones: dones,
            _alive: alive,
            sense,
            control,
            rx,
            stamp: Stamp::new(&args.mission_id, Sender::World, app::clock::first_sequence()),
            door: Door::new(keys, &args.mission_id),
            named: BTreeMap::new(),
        })
    }

    /// Answers agent `i`'s fetch with what the `Sense`s named of it, in the order asked.
    async fn answer(&mut self, i: usize, fetch: Fetch, t: f64) -> Result<()> {
        let broadcasts =
            fetch.wanted.iter().filter_map(|said| self.named.get(&said.key())).map(|b| b.broadcast().clone()).collect();
        let bytes = self.stamp.seal(t, Body::Kept(Kept { step: fetch.step, broadcasts }));
        net::put(&self.sense[i], bytes).await
    }

    /// Tells every agent the mission is over (best effort: a gone agent cannot hear it).
    /// Tells the agent that sent `r` that it is not flown, and why.
    async fn refuse(&mut self, t: f64, r: &Ready, why: &str) {
        let body = Body::Control(Control::Refused { uav: r.id, instance: r.instance, why: why.to_string() });
        let bytes = self.stamp.seal(t, body);
        let _ = self.control.put(bytes).await;
    }

    async fn shutdown(&mut self, t: f64, reason: impl fmt::Display) {
        let bytes = self.stamp.seal(t, Body::Control(Control::Shutdown { reason: reason.to_string() }));
        let _ = self.control.put(bytes).await;
    }

    /// The body of a payload from `key` (a `done/<uav>` key), when it decodes and passes the gate
    /// for a message dated at most `latest`; otherwise counted and None.
    fn admit(&mut self, key: &str, bytes: &[u8], latest: f64, ls: &mut Lockstep) -> Option<Body> {
        match self.door.admit(Channel::Done, key, bytes, latest) {
            Ok(body) => Some(body),
            Err(Refused::Malformed) => {
                ls.count_malformed(1);
                None
            }
            Err(Refused::Rejected(why)) => {
                let mut counts = brain::Rejected::default();
                why.count(&mut counts);
                ls.count_rejected(counts);
                None
            }
        }
    }
}

/// The UAVs and which of them still have an agent.
struct Fleet {
    ids: Vec<u32>,
    index: BTreeMap<u32, usize>,
    alive: BTreeSet<usize>,
    /// Ids of the agents lost, in order.
    failures: Vec<u32>,
    /// Each UAV's agent process (the latest, after a rejoin).
    pids: BTreeMap<u32, u32>,
    /// Each UAV's agent process by its instance: another that says it is the same UAV while
    /// this one lives is refused.
    instances: BTreeMap<u32, u64>,
    /// What each agent did on the cell keys, summed over its `Done`s.
    keys: Vec<CellKeys>,
    /// The mission world-sim loaded: an agent that loaded another is refused.
    digest: MissionDigest,
}

impl Fleet {
    fn new(ids: Vec<u32>, digest: MissionDigest) -> Fleet {
        let index = ids.iter().enumerate().map(|(i, id)| (*id, i)).collect();
        let alive = (0..ids.len()).collect();
        let keys = vec![CellKeys::default(); ids.len()];
        Fleet {
            ids,
            index,
            alive,
            failures: Vec::new(),
            pids: BTreeMap::new(),
            instances: BTreeMap::new(),
            keys,
            digest,
        }
    }

    /// Why the agent that sent `r` cannot fly its UAV, if it cannot: it loaded another mission,
    /// or another process is that UAV's agent (`live`: the one registered still flies).
    fn judge(&self, r: &Ready, live: bool) -> Option<String> {
        let ours = &self.digest;
        if r.mission.whole != ours.whole {
            let at = ours
                .first_difference(&r.mission)
                .map_or(String::new(), |p| format!("; the first setting that differs: {p}"));
            return Some(format!(
                "agent {} (pid {}) flies another mission: its {} has digest {}, world-sim's {} has {}{at}",
                r.id,
                r.pid,
                r.mission.file,
                r.mission.hex(),
                ours.file,
                ours.hex()
            ));
        }
        match self.instances.get(&r.id) {
            Some(&first) if live && first != r.instance => Some(format!(
                "two agents say they are UAV {} (pids {} and {}): the later one is refused; give each agent its own --id",
                r.id,
                self.pids.get(&r.id).copied().unwrap_or_default(),
                r.pid
            )),
            _ => None,
        }
    }

    /// Its vehicle holds its position from now on.
    fn lose(&mut self, i: usize, ls: &mut Lockstep) {
        if self.alive.remove(&i) {
            self.failures.push(self.ids[i]);
            ls.fail(i);
        }
    }

    /// A lost UAV's agent, restarted with the same id, said it is ready: from the next instant it
    /// senses again and its first plan replaces the hold.
    fn rejoin(&mut self, i: usize, r: &Ready, ls: &mut Lockstep) {
        if self.alive.insert(i) {
            self.pids.insert(r.id, r.pid);
            self.instances.insert(r.id, r.instance);
            ls.rejoin(i);
        }
    }
}

/// One JSON line on stdout: the launcher reads it back as `results::Progress`.
fn print_progress(ls: &Lockstep) {
    if let Ok(line) = serde_json::to_string(&ls.progress()) {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
    }
}

/// How the wait for the agents ended.
enum Waited {
    /// Every agent is ready (or a stop came first: why).
    Ready(Option<Stop>),
    /// An agent cannot be flown (another mission, a second agent for one UAV): why. It was told.
    Refused(String),
    /// Some agents never said they were ready: which, and what to do.
    Missing(String),
}

/// `1, 2, 3` (or `1 to 50` for a run of ids).
fn list_ids(ids: &[u32]) -> String {
    match (ids.first(), ids.last()) {
        (Some(a), Some(b)) if ids.len() > 3 && ids.windows(2).all(|w| w[1] == w[0] + 1) => format!("{a} to {b}"),
        _ => ids.iter().map(u32::to_string).collect::<Vec<_>>().join(", "),
    }
}

/// A run that never flew leaves nothing behind: no recording of an empty mission.
fn discard(show: Show, out: &std::path::Path) {
    drop(show);
    let _ = std::fs::remove_file(out.join("run.mcap"));
    // Only if empty: a folder the user made with other files stays.
    let _ = std::fs::remove_dir(out);
}

/// Waits until every agent said it is ready (subscribed) with the mission world-sim loaded,
/// registering their processes in `fleet`.
async fn wait_ready(net: &mut Net, ls: &mut Lockstep, fleet: &mut Fleet, args: &Args) -> Result<Waited> {
    let deadline = Instant::now() + Duration::from_secs_f64(args.ready_timeout);
    let missing =
        |fleet: &Fleet| -> Vec<u32> { fleet.ids.iter().filter(|id| !fleet.pids.contains_key(id)).copied().collect() };
    let mut next_word = Instant::now() + net::SAY_EVERY;
    while fleet.pids.len() < fleet.ids.len() {
        if Instant::now() >= next_word {
            next_word += net::SAY_EVERY;
            info!(
                "waiting for the agents of UAVs {} ({} of {} ready): each runs `agent --id ID {} --mission-id {}`",
                list_ids(&missing(fleet)),
                fleet.pids.len(),
                fleet.ids.len(),
                args.config.display(),
                args.mission_id
            );
        }
        let left = deadline.min(next_word).saturating_duration_since(Instant::now());
        match tokio::time::timeout(left, net.rx.recv()).await {
            Ok(Some(Event::Done(key, bytes))) => {
                if let Some(Body::Ready(r)) = net.admit(&key, &bytes, ls.time(), ls)
                    && fleet.index.contains_key(&r.id)
                {
                    if let Some(why) = fleet.judge(&r, true) {
                        net.refuse(ls.time(), &r, &why).await;
                        return Ok(Waited::Refused(why));
                    }
                    fleet.pids.insert(r.id, r.pid);
                    fleet.instances.insert(r.id, r.instance);
                }
            }
            Ok(Some(Event::Alive(Some(id), false))) => {
                // Gone before the start: a restarted agent for this UAV is welcome.
                fleet.pids.remove(&id);
                fleet.instances.remove(&id);
            }
            Ok(Some(Event::Alive(..))) => {}
            Ok(Some(Event::Stop(why))) => return Ok(Waited::Ready(Some(why))),
            Err(_) if Instant::now() < deadline => {}
            Ok(None) | Err(_) => {
                return Ok(Waited::Missing(format!(
                    "the agents of UAVs {} were not ready within {} s (mission id {}): nothing flew, no results written",
                    list_ids(&missing(fleet)),
                    args.ready_timeout,
                    args.mission_id
                )));
            }
        }
    }
    Ok(Waited::Ready(None))
}

/// How long world-sim keeps a named broadcast for a fetch after no `Sense` can name it any more,
/// s: in real time an agent may fetch for an instant it skipped to.
const KEEP_NAMED: f64 = 2.0;

/// Sends each live agent what its UAV senses now and what its radio heard: by name what the
/// senders put on their cell keys, whole what the radio made (hand-overs, gone notices).
async fn send_senses(net: &mut Net, ls: &mut Lockstep, fleet: &Fleet, carry: bool) -> Result<()> {
    let (step, last) = (ls.instant(), ls.is_last_instant());
    let mut sensed = ls.sense_all();
    let heard_all: Vec<(usize, Vec<Arc<Shared>>)> = fleet.alive.iter().map(|&i| (i, ls.heard(i))).collect();
    let named_since = ls.heard_since();
    net.named.retain(|&(_, bits), _| f64::from_bits(bits) >= named_since - KEEP_NAMED);
    for (i, heard) in heard_all {
        let own = sensed.get_mut(i).and_then(Option::take).unwrap_or_else(|| ls.sense(i));
        let heard = heard
            .into_iter()
            .map(|b| {
                if carry || b.handed_over() || matches!(b.broadcast(), Broadcast::Gone { .. }) {
                    return Heard::Carried(b.broadcast().clone());
                }
                let said = Said::of(b.broadcast());
                net.named.entry(said.key()).or_insert(b);
                Heard::Said(said)
            })
            .collect();
        let msg = Sense {
            step,
            sensed: own,
            heard,
            named_since,
            rebroadcast: ls.rebroadcast(),
            delay_bound: ls.delay_bound(),
            last,
        };
        let bytes = net.stamp.seal(ls.time(), Body::Sense(msg));
        net::put(&net.sense[i], bytes).await?;
    }
    Ok(())
}

/// One instant's answers, by UAV index.
struct Answers {
    on_time: BTreeMap<usize, proto::Done>,
    /// In real time an agent may answer after its instant: its plan still flies, one instant late.
    late: Vec<(usize, proto::Done)>,
}

/// Collects this instant's `Done`s until every live agent answered or the wait is over; an agent
/// whose liveliness ends, or that stays silent past `--step-timeout` in lockstep, is lost.
async fn gather(net: &mut Net, ls: &mut Lockstep, fleet: &mut Fleet, args: &Args, stop: &mut Option<Stop>) -> Answers {
    let (step, t) = (ls.instant(), ls.time());
    let mut answers = Answers { on_time: BTreeMap::new(), late: Vec::new() };
    let mut waiting: BTreeSet<usize> = fleet.alive.clone();
    let wait = match args.clock {
        ClockKind::Lockstep => Duration::from_secs_f64(args.step_timeout),
        ClockKind::Realtime => Duration::from_secs_f64((0.1 / args.speed).clamp(0.001, args.step_timeout)),
    };
    let deadline = Instant::now() + wait;
    while !waiting.is_empty() && stop.is_none() {
        let left = deadline.saturating_duration_since(Instant::now());
        match tokio::time::timeout(left, net.rx.recv()).await {
            Ok(Some(Event::Done(key, bytes))) => match net.admit(&key, &bytes, t, ls) {
                Some(Body::Done(d)) if d.step == step => {
                    if let Some(&i) = fleet.index.get(&d.id)
                        && waiting.remove(&i)
                    {
                        fleet.keys[i] += d.keys;
                        answers.on_time.insert(i, d);
                    }
                }
                Some(Body::Fetch(f)) => {
                    if let Some(&i) = fleet.index.get(&f.id)
                        && fleet.alive.contains(&i)
                        && let Err(e) = net.answer(i, f, t).await
                    {
                        warn!(uav = fleet.ids[i], t, "could not answer agent {}'s fetch: {e}", fleet.ids[i]);
                    }
                }
                Some(Body::Ready(r)) => {
                    let Some(&i) = fleet.index.get(&r.id) else { continue };
                    let live = fleet.alive.contains(&i);
                    if let Some(why) = fleet.judge(&r, live) {
                        warn!(uav = r.id, t, "{why}");
                        net.refuse(t, &r, &why).await;
                    } else if !live {
                        fleet.rejoin(i, &r, ls);
                        info!(
                            uav = r.id,
                            t,
                            "agent {} is back at t = {t:.1} s (pid {}): its vehicle holds until its first plan",
                            r.id,
                            r.pid
                        );
                    }
                }
                Some(Body::Done(d)) if d.step < step && args.clock == ClockKind::Realtime => {
                    if let Some(&i) = fleet.index.get(&d.id)
                        && fleet.alive.contains(&i)
                    {
                        fleet.keys[i] += d.keys;
                        answers.late.push((i, d));
                    }
                }
                _ => {}
            },
            Ok(Some(Event::Alive(Some(id), false))) => {
                if let Some(&i) = fleet.index.get(&id)
                    && fleet.alive.contains(&i)
                {
                    waiting.remove(&i);
                    warn!(uav = id, t, "agent {id} is gone at t = {t:.1} s: its vehicle holds its position");
                    fleet.lose(i, ls);
                }
            }
            Ok(Some(Event::Alive(..))) => {}
            Ok(Some(Event::Stop(why))) => *stop = Some(why),
            Ok(None) => *stop = Some(Stop::ChannelClosed),
            Err(_) => {
                if args.clock == ClockKind::Lockstep {
                    for i in std::mem::take(&mut waiting) {
                        warn!(
                            uav = fleet.ids[i],
                            t,
                            "agent {} did not answer instant {step} within {} s: counted as failed",
                            fleet.ids[i],
                            args.step_timeout
                        );
                        fleet.lose(i, ls);
                    }
                }
                break;
            }
        }
    }
    answers
}

/// Applies the answers (late ones first, then in id order): their plans fly and go on the radio.
/// A plan that cannot be rebuilt is logged at its 1st, 10th, 100th, ... time per UAV.
fn apply(ls: &mut Lockstep, answers: Answers, repeats: &mut Repeats) {
    let t = ls.time();
    for (i, d) in answers.late.into_iter().chain(answers.on_time) {
        if let Err(e) = ls.apply(i, d.outcome)
            && let Some(count) = repeats.tell(&d.id.to_string())
        {
            warn!(uav = d.id, t, count, "agent {} sent a plan that cannot be rebuilt: {e}", d.id);
        }
    }
}
