//! `agent --id N CONFIG`: one UAV's planner as its own process, talking over Zenoh.
//!
//! It links the planner, the protocol and the programs' boundary, not the simulator: this is
//! the program that would run on a UAV's own computer. world-sim is its sensors and its radio:
//! each `Sense` carries what the UAV senses and names the broadcasts it heard, so an instant
//! never waits for a neighbour. The broadcasts themselves travel on cell keys
//! (`plan/<x>/<y>/<z>/<uav>`): the agent puts its own on its cell's key and subscribes to the
//! columns of cells a sender within range can be in, so what it receives grows with its
//! neighbours; one its subscriptions did not bring, it fetches from world-sim.
//!
//! With `--vehicle mavlink:ADDRESS` it flies an autopilot instead, on its own clock and radio
//! (`free.rs`).

mod free;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use app::choices::Planning;
use app::clock::WallClock;
use app::door::{Door, Refused};
use app::{cli, net};
use brain::{Brain, Broadcast};
use clap::{Args as ClapArgs, Parser};
use proto::{
    Body, Cell, CellKeys, Channel, Column, Control, Done, Fetch, Heard, Kept, Keys, MissionDigest, Ready, Said, Sender,
    Sense, Stamp,
};
use tokio::sync::mpsc;
use tracing::{error, info};
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::SampleKind;

/// Between two attempts to reach world-sim's router while it starts.
const CONNECT_RETRY: Duration = Duration::from_millis(100);

/// How long the network may take to say whether the UAV already has a live agent.
const LIVELINESS_WAIT: Duration = Duration::from_secs(2);

/// One UAV of a tauswarm mission: plans with improved tau-G DRHO, hears only neighbours within R_c.
#[derive(Debug, Parser)]
#[command(name = "agent", version = app::cli::version(), about, long_about = None)]
struct Args {
    /// The UAV's id in the config.
    #[arg(long)]
    id: u32,
    /// The mission config (TOML), the same file world-sim flies.
    config: PathBuf,
    /// Names this mission's Zenoh keys (as world-sim's).
    #[arg(long, default_value = "default")]
    mission_id: String,
    #[command(flatten)]
    planning: Planning,
    #[command(flatten)]
    timeouts: Timeouts,
    /// What it flies: `sim` (world-sim's simulated vehicle; world-sim is also its sensors and its
    /// radio) or `mavlink:ADDRESS`, an autopilot over MAVLink (PX4 offboard: udpin:0.0.0.0:14540,
    /// udpout:HOST:PORT, tcpout:HOST:PORT, serial:/dev/ttyACM0:921600), the radio then being
    /// Zenoh between the agents, with no world-sim in the loop.
    #[arg(long, default_value = "sim", value_parser = free::VehicleArg::parse)]
    vehicle: free::VehicleArg,
    #[command(flatten)]
    mavlink: free::MavlinkArgs,
    /// Subscribe to no cell key: take what world-sim carries (`world-sim --plans-in-sense`) and
    /// fetch the rest from it (a check of the fetch path: the flight is the same).
    #[arg(long)]
    no_subscribe: bool,
    #[command(flatten)]
    zenoh: net::ZenohArgs,
    #[command(flatten)]
    verbosity: app::log::Verbosity,
}

/// How long the agent waits for what, in seconds.
#[derive(Debug, Clone, Copy, ClapArgs)]
struct Timeouts {
    /// Leave with an error when world-sim has been silent (or gone) this long, s.
    #[arg(long, default_value_t = 15.0)]
    world_timeout: f64,
    /// Repeat the readiness message this often until world-sim starts the mission, s.
    #[arg(long, default_value_t = 0.25)]
    ready_interval: f64,
}

impl Timeouts {
    fn check(&self) -> Result<(), String> {
        for (name, v) in [("--world-timeout", self.world_timeout), ("--ready-interval", self.ready_interval)] {
            if !(v > 0.0 && v.is_finite() && v < 1e6) {
                return Err(format!("{name} {v}: must be a positive number of seconds"));
            }
        }
        Ok(())
    }

    fn world(&self) -> Duration {
        Duration::from_secs_f64(self.world_timeout)
    }

    fn ready(&self) -> Duration {
        Duration::from_secs_f64(self.ready_interval)
    }
}

enum Event {
    Sense(Vec<u8>),
    /// A put on a cell key: the key and the payload.
    Said(String, Vec<u8>),
    Control(Vec<u8>),
    WorldAlive(bool),
    /// A UAV's agent token appeared (true) or vanished (false) (flying without world-sim).
    UavAlive(Option<u32>, bool),
    Interrupted,
}

fn main() -> ExitCode {
    let args: Args = match cli::parse() {
        Ok(a) => a,
        Err(code) => return code,
    };
    let prog = format!("agent {}", args.id);
    cli::run_main(&prog, cli::Role::Client, args.verbosity, run(args))
}

async fn run(args: Args) -> Result<ExitCode> {
    let id = args.id;
    if let Err(e) = args.timeouts.check().and_then(|()| args.planning.check()) {
        error!("{e}");
        return Ok(ExitCode::from(cli::USAGE));
    }
    let mission = match cli::mission_or_exit(&args.config) {
        Ok(m) => m,
        Err(code) => return Ok(code),
    };
    let Some(index) = mission.uavs.iter().position(|u| u.id == id) else {
        let known: Vec<u32> = mission.uavs.iter().map(|u| u.id).collect();
        error!("--id {id}: {} defines no UAV with this id (it has {known:?})", args.config.display());
        return Ok(ExitCode::from(cli::USAGE));
    };
    let keys = match cli::keys_or_exit(&args.mission_id) {
        Ok(k) => k,
        Err(code) => return Ok(code),
    };
    if let (free::VehicleArg::Sim, Some(flag)) = (&args.vehicle, args.mavlink.given()) {
        error!("{flag} is for a vehicle over MAVLink: give --vehicle mavlink:ADDRESS as well");
        return Ok(ExitCode::from(cli::USAGE));
    }
    if let free::VehicleArg::Mavlink(address) = &args.vehicle {
        if let Err(e) = args.mavlink.epoch_for(mission.end_time) {
            error!("--vehicle mavlink:{address} {e}");
            return Ok(ExitCode::from(cli::USAGE));
        }
        if !mission.config.planner.use_map {
            error!(
                "{}: [planner] use_map = false needs a sensor, and an agent flying over MAVLink reads none yet: fly it with the map",
                args.config.display()
            );
            return Ok(ExitCode::from(cli::USAGE));
        }
        if args.no_subscribe {
            error!("--no-subscribe takes plans from world-sim, which is not the radio with --vehicle mavlink");
            return Ok(ExitCode::from(cli::USAGE));
        }
        if let Err(e) = args.mavlink.config(mission.uavs[index].start) {
            error!("{e}");
            return Ok(ExitCode::from(cli::USAGE));
        }
    }
    let p = args.planning;
    let brain = Brain::new(p.planner(), &mission, index, p.solver(), p.seed.unwrap_or(mission.config.mission.seed));
    // World-sim may still be starting its router: retry for as long as we would wait for it anyway.
    let digest = p.digest(&args.config, &mission.config);
    let link = args.zenoh.link(net::Mode::Client)?;
    if let free::VehicleArg::Mavlink(address) = &args.vehicle {
        info!(
            "UAV {id} of mission {} ({}, digest {}), mission id {}; {link}",
            mission.config.mission.name,
            args.config.display(),
            digest.hex(),
            args.mission_id
        );
        // The router may start after the agent: retry until the epoch, at least 15 s.
        let within = (args.mavlink.epoch.unwrap_or(0.0) - app::clock::unix_now()).max(15.0);
        let session = args
            .zenoh
            .open_retrying(net::Mode::Client, Duration::from_secs_f64(within), CONNECT_RETRY, u64::from(id))
            .await?;
        let Some((net, rx, cells)) = join(session, &keys, &mission, index, &args.mission_id, true).await? else {
            return Ok(ExitCode::from(cli::USAGE));
        };
        let f = free::Free {
            id,
            index,
            brain,
            digest,
            mission_id: args.mission_id.clone(),
            keys,
            address: address.clone(),
            settings: args.mavlink.clone(),
            config_path: args.config.clone(),
            mission,
        };
        return free::fly(f, net, rx, cells, link.mode == net::Mode::Client).await;
    }
    info!(
        "UAV {id} of mission {} ({}, digest {}), mission id {}; {link}; then waiting for world-sim to start",
        mission.config.mission.name,
        args.config.display(),
        digest.hex(),
        args.mission_id
    );
    let session =
        args.zenoh.open_retrying(net::Mode::Client, args.timeouts.world(), CONNECT_RETRY, u64::from(id)).await?;
    let Some((net, rx, cells)) = join(session, &keys, &mission, index, &args.mission_id, !args.no_subscribe).await?
    else {
        return Ok(ExitCode::from(cli::USAGE));
    };
    let instance = app::clock::first_sequence();
    let mut agent = Agent {
        id,
        instance,
        digest,
        mission_id: args.mission_id.clone(),
        brain,
        cells,
        fetching: None,
        malformed: 0,
        rejected: brain::Rejected::default(),
        net,
        stamp: Stamp::new(&args.mission_id, Sender::Uav(id), instance),
        door: Door::new(&keys, &args.mission_id),
        keys,
    };
    let end = agent.run(rx, args.timeouts).await;
    let _ = agent.net.session.close().await;
    match end? {
        End::Shutdown(reason) => {
            info!(reason = %reason, "world-sim ended the mission ({reason}); leaving");
            Ok(ExitCode::SUCCESS)
        }
        End::Refused(why) => {
            error!("world-sim refused this agent: {why}");
            Ok(ExitCode::from(cli::USAGE))
        }
        End::Interrupted => {
            info!("interrupted; leaving");
            Ok(ExitCode::from(130))
        }
        End::WorldGone { started: true } => bail!("world-sim is gone (its liveliness token disappeared)"),
        End::WorldGone { started: false } => {
            bail!(
                "world-sim left before the mission started (its log says why: another mission, or a second agent for a UAV?)"
            )
        }
        End::WorldSilent { started } => bail!(
            "world-sim has been silent for {} s ({}); is it running with the same --mission-id {}?",
            args.timeouts.world_timeout,
            if started { "mid-mission" } else { "never heard" },
            args.mission_id
        ),
    }
}

/// Joins the mission's network as UAV `index`: refuses (None, said) if the UAV already has a
/// live agent, else declares its token and listens to the cells around its start, before it
/// says anything (the first instant's plans find the subscriptions).
async fn join(
    session: zenoh::Session,
    keys: &Keys,
    mission: &scenario::Mission,
    index: usize,
    mission_id: &str,
    subscribe: bool,
) -> Result<Option<(Net, mpsc::UnboundedReceiver<Event>, Cells)>> {
    let id = mission.uavs[index].id;
    // Before our own token: a UAV flown by two agents would take whichever spoke last.
    if net::is_alive(&session, &keys.alive(id), LIVELINESS_WAIT).await? {
        error!(
            "--id {id}: UAV {id} already has a live agent on mission id {mission_id}; refusing to fly it twice (give each agent its own --id)"
        );
        let _ = session.close().await;
        return Ok(None);
    }
    let (net, rx) = Net::open(session, keys, id).await?;
    let range = mission.config.comm.range_or(mission.config.params.r_comm);
    let margin = (0.25 * range).max(2.0 * mission.config.params.v_max / mission.config.physics.sense_rate);
    let mut cells = Cells::new(range, margin, subscribe);
    cells.follow(&net, keys, mission.uavs[index].start.to_array()).await?;
    Ok(Some((net, rx, cells)))
}

/// What the agent keeps open on the network: the client session, the subscriptions feeding the
/// event loop, its publishers and its liveliness token.
struct Net {
    session: zenoh::Session,
    _subscribers: Vec<Subscriber<()>>,
    _token: zenoh::liveliness::LivelinessToken,
    done: Publisher<'static>,
    /// Feeds the event loop; the cell subscriptions declared later send into it too.
    tx: mpsc::UnboundedSender<Event>,
}

impl Net {
    async fn open(session: zenoh::Session, keys: &Keys, id: u32) -> Result<(Net, mpsc::UnboundedReceiver<Event>)> {
        let (tx, rx) = mpsc::unbounded_channel::<Event>();
        let bytes = |s: &zenoh::sample::Sample| s.payload().to_bytes().into_owned();
        let subscribers = vec![
            net::forward(&session, keys.sense(id), &tx, move |s| Event::Sense(bytes(s))).await?,
            net::forward(&session, keys.control(), &tx, move |s| Event::Control(bytes(s))).await?,
            net::forward_liveliness(&session, keys.alive_world(), &tx, |s| {
                Event::WorldAlive(s.kind() == SampleKind::Put)
            })
            .await?,
        ];
        let interrupted = tx.clone();
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                let _ = interrupted.send(Event::Interrupted);
            }
        });
        let done = net::publisher(&session, keys.done(id)).await?;
        let token = net::token(&session, keys.alive(id)).await?;
        Ok((Net { session, _subscribers: subscribers, _token: token, done, tx }, rx))
    }
}

/// Why the agent's loop ended.
enum End {
    Shutdown(String),
    /// World-sim will not fly this agent: why.
    Refused(String),
    Interrupted,
    WorldGone {
        started: bool,
    },
    WorldSilent {
        started: bool,
    },
}

/// The agent's side of the cell keys: the columns of cells it listens to, what it took off them
/// (and fetched), and its counts for the next `Done`.
struct Cells {
    /// A cell's side: the radio's range, m.
    size: f64,
    /// Beyond the range, how far a sender may be and still be listened to, m: it covers a UAV's
    /// move in an instant and the sensors' error, on both sides.
    margin: f64,
    /// False: subscribe to nothing, fetch what is not carried (`--no-subscribe`).
    subscribe: bool,
    subscribed: BTreeMap<Column, Subscriber<()>>,
    /// The broadcasts to hand in when a `Sense` names them, by sender and date.
    said: BTreeMap<(u32, u64), Broadcast>,
    counts: CellKeys,
}

impl Cells {
    fn new(size: f64, margin: f64, subscribe: bool) -> Cells {
        Cells {
            size,
            margin,
            subscribe,
            subscribed: BTreeMap::new(),
            said: BTreeMap::new(),
            counts: CellKeys::default(),
        }
    }

    /// Listens to every column of cells a sender within range plus the margin of `p` can be in,
    /// and lets go of the columns beyond twice the margin (so a UAV on a cell's edge does not
    /// redeclare every instant). New ones are declared before old ones go: a move loses nothing.
    async fn follow(&mut self, net: &Net, keys: &Keys, p: [f64; 3]) -> Result<()> {
        if !self.subscribe {
            return Ok(());
        }
        for column in Column::around(p, self.size + self.margin, self.size) {
            if self.subscribed.contains_key(&column) {
                continue;
            }
            let sub = net::forward(&net.session, keys.plans_in(column), &net.tx, |s| {
                Event::Said(s.key_expr().to_string(), s.payload().to_bytes().into_owned())
            })
            .await?;
            self.subscribed.insert(column, sub);
            self.counts.declared += 1;
        }
        let (size, keep) = (self.size, self.size + 2.0 * self.margin);
        // A position that is not a number meets no cell: keep listening where it was.
        if p.iter().all(|v| v.is_finite()) {
            self.subscribed.retain(|column, _| column.meets(p, keep, size));
        }
        Ok(())
    }

    /// What `heard` names, in its order, or the named ones not at hand.
    fn resolve(&self, heard: &[Heard]) -> Result<Vec<Broadcast>, Vec<Said>> {
        let mut out = Vec::with_capacity(heard.len());
        let mut missing = Vec::new();
        for h in heard {
            match h {
                Heard::Carried(b) => out.push(b.clone()),
                Heard::Said(said) => match self.said.get(&said.key()) {
                    Some(b) => out.push(b.clone()),
                    None => missing.push(*said),
                },
            }
        }
        if missing.is_empty() { Ok(out) } else { Err(missing) }
    }

    fn keep(&mut self, b: Broadcast) {
        self.said.insert(Said::of(&b).key(), b);
    }
}

/// A fetch on its way: for which instant, and whether world-sim answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Fetching {
    step: u64,
    answered: bool,
}

/// One UAV's planner on the network.
struct Agent {
    id: u32,
    /// This process among others that may say they are `id`: its stamp's first number.
    instance: u64,
    /// The mission it loaded, in its `Ready`.
    digest: MissionDigest,
    mission_id: String,
    brain: Brain,
    cells: Cells,
    /// The fetch for the pending `Sense`, if one went out.
    fetching: Option<Fetching>,
    /// Undecodable payloads since the last `Done` (reported in it).
    malformed: u64,
    /// Well-formed messages refused since the last `Done` (reported in it).
    rejected: brain::Rejected,
    net: Net,
    /// Numbers and dates what this agent sends.
    stamp: Stamp,
    /// Refuses malformed, replayed, duplicated, mismatched and future messages.
    door: Door,
    keys: Keys,
}

impl Agent {
    /// The event loop: announce readiness until world-sim starts, then step every instant it
    /// sends. When several wait (a slow step in real time), only the newest is stepped, with
    /// every broadcast heard in those before it.
    async fn run(&mut self, mut rx: mpsc::UnboundedReceiver<Event>, limits: Timeouts) -> Result<End> {
        let ready = Body::Ready(Ready {
            id: self.id,
            pid: std::process::id(),
            instance: self.instance,
            mission: self.digest.clone(),
        });
        net::put(&self.net.done, self.stamp.seal(0.0, ready.clone())).await?;
        let mut started = false;
        let mut next_ready = Instant::now() + limits.ready();
        let mut heard_world = Instant::now();
        let mut pending: Option<Sense> = None;
        // Before the start: whether world-sim's token was seen, and when to say we still wait.
        let mut world_up = false;
        let mut next_word = Instant::now() + net::SAY_EVERY;
        loop {
            if rx.is_empty()
                && let Some(s) = pending.take()
            {
                match self.cells.resolve(&s.heard) {
                    Ok(heard) => {
                        self.step(s, heard).await?;
                        heard_world = Instant::now();
                    }
                    Err(missing) => pending = Some(self.fetch(s, missing).await?),
                }
            }
            // Sleep until the next thing that can happen without an event.
            let mut wake = heard_world + limits.world();
            if !started {
                wake = wake.min(next_ready).min(next_word);
            }
            let timeout = wake.saturating_duration_since(Instant::now());
            match tokio::time::timeout(timeout, rx.recv()).await {
                Ok(Some(Event::Sense(bytes))) => {
                    let key = self.keys.sense(self.id);
                    // world-sim keeps the time: its instants are never "in the future".
                    let body = self.admit(Channel::Sense, &key, &bytes, f64::INFINITY);
                    if let Some(Body::Kept(kept)) = body {
                        self.kept(kept);
                    } else if let Some(Body::Sense(mut s)) = body {
                        started = true;
                        heard_world = Instant::now();
                        if let Some(old) = pending.take() {
                            // Heard is heard: the skipped instant's broadcasts go first.
                            s.heard = old.heard.into_iter().chain(s.heard).collect();
                        }
                        pending = Some(s);
                    }
                }
                Ok(Some(Event::Said(key, bytes))) => {
                    // Its own puts come back from its own cell: nobody names them to it.
                    if self.keys.uav_of(&key) == Some(self.id) {
                        continue;
                    }
                    // Believed only once a Sense names it: its date is not checked here.
                    if let Some(Body::Say(b)) = self.admit(Channel::Plan, &key, &bytes, f64::INFINITY) {
                        self.cells.counts.received += 1;
                        self.cells.keep(b);
                    }
                }
                Ok(Some(Event::Control(bytes))) => {
                    let key = self.keys.control();
                    match self.admit(Channel::Control, &key, &bytes, f64::INFINITY) {
                        Some(Body::Control(Control::Shutdown { reason })) => return Ok(End::Shutdown(reason)),
                        Some(Body::Control(Control::Refused { uav, instance, why }))
                            if uav == self.id && instance == self.instance =>
                        {
                            return Ok(End::Refused(why));
                        }
                        _ => {}
                    }
                }
                Ok(Some(Event::WorldAlive(true))) => {
                    heard_world = Instant::now();
                    world_up = true;
                }
                Ok(Some(Event::WorldAlive(false))) => return Ok(End::WorldGone { started }),
                Ok(Some(Event::Interrupted)) => return Ok(End::Interrupted),
                Ok(Some(Event::UavAlive(..))) => {}
                Ok(None) => bail!("the event channel closed"),
                Err(_) => {}
            }
            if !started && Instant::now() >= next_word {
                next_word += net::SAY_EVERY;
                if world_up {
                    info!("world-sim is up and has not started yet: it waits for every agent of the mission");
                } else {
                    info!(
                        "connected, but no world-sim on mission id {} yet: is it running, with the same --mission-id?",
                        self.mission_id
                    );
                }
            }
            if !started && Instant::now() >= next_ready {
                // World-sim may have subscribed after our first Ready.
                net::put(&self.net.done, self.stamp.seal(0.0, ready.clone())).await?;
                next_ready = Instant::now() + limits.ready();
            }
            if heard_world.elapsed() > limits.world() {
                return Ok(End::WorldSilent { started });
            }
        }
    }

    /// The body of a payload from `key` when it decodes and passes the gate for a message dated
    /// at most `latest`; otherwise counted for the next `Done` and None.
    fn admit(&mut self, channel: Channel, key: &str, bytes: &[u8], latest: f64) -> Option<Body> {
        match self.door.admit(channel, key, bytes, latest) {
            Ok(body) => Some(body),
            Err(Refused::Malformed) => {
                self.malformed += 1;
                None
            }
            Err(Refused::Rejected(why)) => {
                why.count(&mut self.rejected);
                None
            }
        }
    }

    /// Asks world-sim for the broadcasts `sense` names that are not at hand, once per instant;
    /// once it answered, those it no longer keeps are given up (they cannot be heard). Returns
    /// the `Sense` still to step.
    async fn fetch(&mut self, mut sense: Sense, missing: Vec<Said>) -> Result<Sense> {
        match self.fetching {
            Some(f) if f.step == sense.step && f.answered => {
                tracing::warn!(
                    uav = self.id,
                    t = sense.sensed.t,
                    lost = missing.len(),
                    "world-sim no longer keeps {} broadcast(s) this instant names: not heard",
                    missing.len()
                );
                let gone: Vec<(u32, u64)> = missing.iter().map(Said::key).collect();
                sense.heard.retain(|h| !matches!(h, Heard::Said(s) if gone.contains(&s.key())));
            }
            Some(f) if f.step == sense.step => {}
            _ => {
                self.fetching = Some(Fetching { step: sense.step, answered: false });
                let body = Body::Fetch(Fetch { id: self.id, step: sense.step, wanted: missing });
                net::put(&self.net.done, self.stamp.seal(sense.sensed.t, body)).await?;
            }
        }
        Ok(sense)
    }

    /// World-sim's answer to a fetch: its broadcasts are at hand from now on.
    fn kept(&mut self, kept: Kept) {
        if let Some(f) = &mut self.fetching
            && f.step == kept.step
        {
            f.answered = true;
        }
        self.cells.counts.fetched += kept.broadcasts.len() as u64;
        for b in kept.broadcasts {
            self.cells.keep(b);
        }
    }

    /// One instant: listen to the cells around, step the planner on what it senses and heard,
    /// put its broadcast on its cell's key, report the outcome to world-sim (which flies it and
    /// puts it on its radio).
    async fn step(&mut self, sense: Sense, heard: Vec<Broadcast>) -> Result<()> {
        let p = sense.sensed.p.to_array();
        self.cells.follow(&self.net, &self.keys, p).await?;
        self.cells.counts.named += sense.heard.iter().filter(|h| matches!(h, Heard::Said(_))).count() as u64;
        self.brain.set_rebroadcast(sense.rebroadcast);
        self.brain.set_delay_bound(sense.delay_bound);
        let mut outcome = self.brain.step(&sense.sensed, &heard, &WallClock::new());
        tracing::debug!(
            uav = self.id,
            t = sense.sensed.t,
            heard = sense.heard.len(),
            solves = outcome.solves.len(),
            tick_ms = outcome.tick_ms,
            "stepped"
        );
        outcome.messages.malformed += std::mem::take(&mut self.malformed);
        outcome.messages.rejected += std::mem::take(&mut self.rejected);
        // What no later Sense names can go.
        let since = sense.named_since;
        self.cells.said.retain(|&(_, bits), _| f64::from_bits(bits) >= since);
        self.fetching = None;
        if let (Some(b), Some(cell)) = (outcome.broadcast(), Cell::of(p, self.cells.size)) {
            // Before the Done: world-sim names it only after the Done, and the router keeps order.
            let bytes = self.stamp.seal(sense.sensed.t, Body::Say(b));
            net::put_on(&self.net.session, self.keys.plan(cell, self.id), bytes).await?;
            self.cells.counts.put += 1;
        }
        let keys = std::mem::take(&mut self.cells.counts);
        let done = Done { id: self.id, step: sense.step, outcome, keys };
        net::put(&self.net.done, self.stamp.seal(sense.sensed.t, Body::Done(done))).await
    }
}
