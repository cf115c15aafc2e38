//! The agent flying its own vehicle: an autopilot over MAVLink (PX4 offboard), its own clock
//! from a mission epoch, and a radio of its own over Zenoh, with no world-sim in the loop.
//!
//! What world-sim does for a simulated UAV, the agent does here itself: it reads its state from
//! the autopilot (`LOCAL_POSITION_NED`, shifted by the home offset into the mission frame), steps
//! its planner at every sampling instant of the wall clock, streams the plan's position, velocity
//! and acceleration as setpoints, and hears its neighbours through its cell subscriptions (range
//! judged on the positions they report, a gone neighbour told by its liveliness token or its
//! silence). Before the epoch it says `Ready` on its cell's key twice a second, so that its
//! neighbours check its mission and its clock before anything flies.

use std::collections::{BTreeMap, BTreeSet};
use std::process::ExitCode;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use app::clock::{WallClock, unix_now};
use app::door::{Door, Refused};
use app::net;
use brain::{Brain, Broadcast, Fly, Sensed};
use clap::{Args as ClapArgs, ValueEnum};
use glam::DVec3;
use mavlink::error::MessageReadError;
use offboard::{Config, Event as LinkEvent, Failsafe, MavHeader, MavMessage, Offboard, Phase, Setpoint, Why};
use planner::{BodySeen, DmpcTrack, Plan, Rebroadcast};
use proto::{Body, Cell, Channel, Keys, MissionDigest, Ready, Sender, Stamp};
use scenario::Mission;
use tokio::sync::mpsc;
use tracing::{error, info, warn};
use zenoh::sample::SampleKind;

use crate::{Cells, Event, Net};

/// How long a gone neighbour's vehicle may fly on before its autopilot holds it, s (PX4's
/// `COM_OF_LOSS_T` default): the body it is avoided as is as wide as it goes in that time.
const GONE_DRIFT: f64 = 1.0;
/// How often the agent says `Ready` on its cell's key before the epoch, s.
const BEACON_EVERY: f64 = 0.5;
/// How often the link thread wakes to read the autopilot and send what is due.
const LINK_TICK: Duration = Duration::from_millis(1);
/// A state older than this is not flown on: the instant is skipped (the autopilot's own
/// heartbeat watch takes the failsafe).
const STALE_STATE: f64 = 0.5;
/// How long the last hold is streamed after the mission's end, before the agent leaves (PX4
/// then holds on its own after `COM_OF_LOSS_T`).
const END_HOLD: f64 = 0.5;

/// What the failsafe does, on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FailsafeArg {
    Hold,
    Land,
}

/// What the agent flies.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VehicleArg {
    /// world-sim's simulated vehicle, world-sim being its sensors and its radio.
    Sim,
    /// An autopilot at this MAVLink address (`udpin:0.0.0.0:14540`, `serial:/dev/ttyACM0:921600`, ...).
    Mavlink(String),
}

impl VehicleArg {
    pub fn parse(s: &str) -> Result<VehicleArg, String> {
        if s == "sim" {
            return Ok(VehicleArg::Sim);
        }
        let Some(address) = s.strip_prefix("mavlink:") else {
            return Err(format!(
                "{s:?}: give `sim` or `mavlink:ADDRESS` (mavlink:udpin:0.0.0.0:14540, mavlink:udpout:HOST:PORT, mavlink:tcpout:HOST:PORT, mavlink:serial:/dev/ttyACM0:921600)"
            ));
        };
        let known = ["udpin:", "udpout:", "udpbcast:", "tcpin:", "tcpout:", "serial:"];
        if !known.iter().any(|k| address.starts_with(k)) {
            return Err(format!("{s:?}: the MAVLink address must start with one of {}", known.join(", ")));
        }
        Ok(VehicleArg::Mavlink(address.to_string()))
    }
}

/// The settings of a vehicle flown over MAVLink.
#[derive(Debug, Clone, ClapArgs)]
pub struct MavlinkArgs {
    /// Mission time 0 on this machine's clock, in seconds since the Unix epoch (every agent and
    /// the vehicle simulator of one mission are given the same; clocks synchronized by NTP/PTP).
    #[arg(long, value_name = "UNIX_S")]
    pub epoch: Option<f64>,
    /// The vehicle's local NED origin in the mission frame, N,E,D in m (default: the UAV's start,
    /// as for a vehicle whose EKF origin is where it starts).
    #[arg(long, value_name = "N,E,D", allow_hyphen_values = true)]
    pub home: Option<String>,
    /// Offboard setpoints per second (PX4 needs more than 2; 20 to 1000).
    #[arg(long, default_value_t = 50.0)]
    pub setpoint_rate: f64,
    /// What the vehicle does when the autopilot link, the swarm's network or the planner fails.
    #[arg(long, value_enum, default_value_t = FailsafeArg::Hold)]
    pub failsafe: FailsafeArg,
    /// The autopilot's heartbeat silence that counts as a lost link, s.
    #[arg(long, default_value_t = 3.0)]
    pub heartbeat_timeout: f64,
    /// The largest clock offset against a neighbour's message dates this agent flies with, s.
    #[arg(long, default_value_t = 0.1)]
    pub clock_tolerance: f64,
}

impl MavlinkArgs {
    /// The flags given that only a MAVLink vehicle uses, for a `--vehicle sim` agent to refuse.
    pub fn given(&self) -> Option<&'static str> {
        if self.epoch.is_some() {
            Some("--epoch")
        } else if self.home.is_some() {
            Some("--home")
        } else {
            None
        }
    }

    /// `--epoch` for a mission of `end_time` s, or why it cannot be flown now.
    pub fn epoch_for(&self, end_time: f64) -> Result<f64, String> {
        let Some(epoch) = self.epoch.filter(|e| e.is_finite()) else {
            return Err("needs --epoch UNIX_S: mission time 0, the same for every program of the mission".into());
        };
        app::clock::check_epoch(epoch, end_time, app::clock::unix_now())
    }

    /// The link's settings for a UAV starting at `start`, or the flag that cannot work.
    pub fn config(&self, start: DVec3) -> Result<Config, String> {
        let mut cfg = Config::px4(self.home(start)?);
        cfg.setpoint_rate = self.setpoint_rate;
        cfg.heartbeat_timeout = self.heartbeat_timeout;
        cfg.failsafe = match self.failsafe {
            FailsafeArg::Hold => Failsafe::Hold,
            FailsafeArg::Land => Failsafe::Land,
        };
        cfg.check().map_err(|e| e.to_string())?;
        if !(self.clock_tolerance > 0.0 && self.clock_tolerance < 60.0) {
            return Err(format!(
                "--clock-tolerance {}: give a positive number of seconds below 60",
                self.clock_tolerance
            ));
        }
        Ok(cfg)
    }

    fn home(&self, start: DVec3) -> Result<DVec3, String> {
        let Some(text) = &self.home else { return Ok(start) };
        let parts: Vec<f64> = text
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("--home {text}: give N,E,D in metres, e.g. --home 0,0,0"))?;
        match parts[..] {
            [n, e, d] if [n, e, d].iter().all(|v| v.is_finite()) => Ok(DVec3::new(n, e, d)),
            _ => Err(format!("--home {text}: give three finite numbers N,E,D")),
        }
    }
}

/// What the planner has the vehicle fly.
#[derive(Debug, Clone)]
enum Flight {
    Plan(Plan),
    Dmpc(DmpcTrack),
}

impl Flight {
    fn setpoint(&self, t: f64) -> Setpoint {
        match self {
            Flight::Plan(plan) => {
                let s = plan.state(t);
                Setpoint { p: s.p, v: s.v, a: s.a }
            }
            Flight::Dmpc(track) => {
                let (p, v, a) = track.state(t);
                Setpoint { p, v, a }
            }
        }
    }
}

/// What the link thread and the planner share.
struct Shared {
    offboard: Offboard,
    flight: Option<Flight>,
    /// Past the mission's end: hold where the vehicle is.
    ended: bool,
    stop: bool,
}

fn lock(shared: &Mutex<Shared>) -> MutexGuard<'_, Shared> {
    // A panicked link thread leaves the state as it was; flying on it beats stopping mid-air.
    shared.lock().unwrap_or_else(|e| e.into_inner())
}

/// The link to the autopilot: a reader thread and a thread that sends what is due.
fn open_link(address: &str, shared: Arc<Mutex<Shared>>, epoch: f64, standby: DVec3) -> Result<()> {
    let mut conn = mavlink::connect::<MavMessage>(address)
        .with_context(|| format!("--vehicle mavlink:{address}: cannot open the MAVLink link"))?;
    // Sent as MAVLink 2 (PX4's); an older peer's MAVLink 1 is read too.
    mavlink::MavConnection::set_allow_recv_any_version(&mut conn, true);
    let conn = Arc::new(conn);
    let (tx, rx) = std::sync::mpsc::channel::<(f64, MavHeader, MavMessage)>();
    let reader = Arc::clone(&conn);
    std::thread::Builder::new().name("mavlink-in".into()).spawn(move || {
        let mut garbage = app::log::Repeats::default();
        loop {
            match mavlink::MavConnection::recv(&*reader) {
                Ok((h, m)) => {
                    if tx.send((unix_now(), h, m)).is_err() {
                        return;
                    }
                }
                Err(MessageReadError::Io(e)) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(MessageReadError::Io(e)) => {
                    if let Some(count) = garbage.tell("io") {
                        warn!(count, "reading the MAVLink link: {e}");
                    }
                    std::thread::sleep(Duration::from_millis(100));
                }
                Err(e) => {
                    if let Some(count) = garbage.tell("parse") {
                        warn!(count, "dropped an unreadable MAVLink message: {e}");
                    }
                }
            }
        }
    })?;
    let address = address.to_string();
    std::thread::Builder::new().name("mavlink-out".into()).spawn(move || {
        loop {
            let now = unix_now();
            let (out, events, header, stop) = {
                let mut s = lock(&shared);
                while let Ok((at, h, m)) = rx.try_recv() {
                    s.offboard.receive(at, h, &m);
                }
                let t = now - epoch;
                let wanted = if t >= 0.0 && !s.ended { s.flight.as_ref().map(|f| f.setpoint(t)) } else { None };
                let standby = if t >= 0.0 { s.offboard.state().map_or(standby, |m| m.p) } else { standby };
                let out = s.offboard.poll(now, wanted, standby);
                (out, s.offboard.take_events(), s.offboard.header(), s.stop)
            };
            for m in &out {
                let _ = mavlink::MavConnection::send(&*conn, &header, m);
            }
            for e in events {
                tell(&address, &e);
            }
            if stop {
                return;
            }
            std::thread::sleep(LINK_TICK);
        }
    })?;
    Ok(())
}

fn tell(address: &str, e: &LinkEvent) {
    match e {
        LinkEvent::AutopilotFound { system, component } => {
            info!("autopilot found on {address}: system {system}, component {component}; streaming setpoints")
        }
        LinkEvent::Accepted { command } => info!("the autopilot accepted {command}"),
        LinkEvent::Refused { command, result, tries } => {
            warn!("the autopilot refused {command} ({result:?}, try {tries}); trying again")
        }
        LinkEvent::Unanswered { command, tries } => error!("the autopilot did not accept {command} in {tries} tries"),
        LinkEvent::AutopilotLost { silent_s } => error!("no heartbeat from the autopilot for {silent_s:.1} s"),
        LinkEvent::AutopilotBack => warn!("the autopilot's heartbeats are back (the failsafe stays)"),
        LinkEvent::Failsafe { action, why } => error!("failsafe: {} because {why}", failsafe_word(*action)),
    }
}

fn failsafe_word(f: Failsafe) -> &'static str {
    match f {
        Failsafe::Hold => "holding position",
        Failsafe::Land => "landing",
    }
}

/// Why the free-running agent stopped before the mission's end.
enum Refusal {
    Clock { uav: u32, offset: f64 },
    Mission { uav: u32, theirs: MissionDigest },
}

/// Everything the free-running agent needs from `main`.
pub struct Free {
    pub id: u32,
    pub index: usize,
    pub mission: Mission,
    pub brain: Brain,
    pub digest: MissionDigest,
    pub mission_id: String,
    pub keys: Keys,
    pub address: String,
    pub settings: MavlinkArgs,
    pub config_path: std::path::PathBuf,
}

/// The agent's flight with its own vehicle and radio, to the mission's end.
pub async fn fly(
    f: Free,
    net: Net,
    mut rx: mpsc::UnboundedReceiver<Event>,
    mut cells: Cells,
    client: bool,
) -> Result<ExitCode> {
    let Free { id, index, mission, mut brain, digest, mission_id, keys, address, settings, config_path } = f;
    let Some(epoch) = settings.epoch else { bail!("--vehicle mavlink needs --epoch (mission time 0, Unix seconds)") };
    let start = mission.uavs[index].start;
    // Checked by `main` before anything opened.
    let cfg = settings.config(start).map_err(|e| anyhow::anyhow!(e))?;
    let home = cfg.home;
    let shared = Arc::new(Mutex::new(Shared { offboard: Offboard::new(cfg), flight: None, ended: false, stop: false }));
    open_link(&address, Arc::clone(&shared), epoch, start)?;
    let c = &mission.config;
    // No world-sim hands plans to newcomers or tells who is gone: the plan in force goes out at
    // every instant and silence counts as gone.
    brain.set_rebroadcast(Rebroadcast::EverySample);
    brain.set_delay_bound(c.planner.delay_bound.unwrap_or(c.comm.delay_bound(1.0 / c.physics.sense_rate)));
    let rate = c.physics.sense_rate;
    let end = mission.end_time;
    let instance = app::clock::first_sequence();
    let mut stamp = Stamp::new(&mission_id, Sender::Uav(id), instance);
    let mut door = Door::new(&keys, &mission_id);
    let ready = Body::Ready(Ready { id, pid: std::process::id(), instance, mission: digest.clone() });
    let alive = net::forward_liveliness(&net.session, keys.alives(), &net.tx, {
        let keys = keys.clone();
        move |s| Event::UavAlive(keys.uav_of(s.key_expr().as_str()), s.kind() == SampleKind::Put)
    })
    .await?;
    info!(
        "UAV {id}: vehicle over MAVLink at {address} (home {:.2},{:.2},{:.2}), radio over Zenoh between the agents; mission time 0 in {:.1} s",
        home.x,
        home.y,
        home.z,
        epoch - unix_now()
    );
    let size = cells.size;
    let mut last_seq: BTreeMap<u32, u64> = BTreeMap::new();
    // The least (receipt - date) seen per neighbour: its clock offset plus the least delay.
    let mut offsets: BTreeMap<u32, f64> = BTreeMap::new();
    let mut ears = Ears::default();
    let mut ignored: BTreeSet<u32> = BTreeSet::new();
    let mut counts = Counts::default();
    let mut next_beacon = unix_now();
    let mut next_word = unix_now() + net::SAY_EVERY.as_secs_f64();
    let mut next_router_check = unix_now() + 1.0;
    let mut k: u64 = ((unix_now() - epoch).max(0.0) * rate).ceil() as u64;
    let mut refusal: Option<Refusal> = None;
    let mut mismatched: BTreeMap<u32, MissionDigest> = BTreeMap::new();
    let mut judged = false;
    let mut had_router = false;
    let outcome = loop {
        let now = unix_now();
        let t_now = now - epoch;
        let t_k = k as f64 / rate;
        if t_k > end + 1e-9 {
            break Ok(());
        }
        if t_now >= 0.0 && !judged {
            // The neighbours' clocks and missions are judged once, at the epoch, over every
            // beacon heard before it (the least delay of many is the offset's best estimate).
            judged = true;
            if let Some(r) = judge(&offsets, &mismatched, settings.clock_tolerance) {
                refusal = Some(r);
                break Ok(());
            }
        }
        if t_now >= t_k {
            match step(&shared, &mut brain, &mission, index, t_k, &mut ears) {
                Stepped::Said { from, broadcast } => {
                    if let Some(cell) = Cell::of(from.to_array(), size) {
                        let bytes = stamp.seal(t_k, Body::Say(broadcast));
                        net::put_on(&net.session, keys.plan(cell, id), bytes).await?;
                        counts.sent += 1;
                    }
                }
                Stepped::Quiet => {}
                Stepped::NoState => {
                    if now >= next_word {
                        next_word = now + net::SAY_EVERY.as_secs_f64();
                        warn!("t = {t_now:.1} s: no state from the autopilot at {address} yet; not planning");
                    }
                }
            }
            let here = lock(&shared).offboard.state();
            if let Some(m) = here {
                cells.follow(&net, &keys, m.p.to_array()).await?;
            }
            // A late instant is not made up for: the next is the one due now.
            let next = k + 1;
            k = next.max(((unix_now() - epoch) * rate).floor() as u64);
            counts.skipped += k - next;
            continue;
        }
        if t_now < 0.0 && now >= next_beacon {
            next_beacon = now + BEACON_EVERY;
            let p = lock(&shared).offboard.state().map_or(start, |m| m.p);
            if let Some(cell) = Cell::of(p.to_array(), size) {
                net::put_on(&net.session, keys.plan(cell, id), stamp.seal(t_now, ready.clone())).await?;
            }
        }
        if t_now < 0.0 && now >= next_word {
            next_word = now + net::SAY_EVERY.as_secs_f64();
            let phase = lock(&shared).offboard.phase();
            info!("mission time 0 in {:.1} s; the autopilot link: {}", -t_now, phase_word(phase));
        }
        if client && now >= next_router_check {
            next_router_check = now + 1.0;
            let routers = net.session.info().routers_zid().await.count();
            if routers > 0 {
                had_router = true;
            } else if had_router && t_now >= 0.0 {
                lock(&shared).offboard.failsafe(Why::SwarmLost);
            }
        }
        // Sleep until the next instant, or before the epoch the next beacon or word, or the
        // router's check: the timers of the other phase are behind and must not wake it.
        let mut wake = epoch + t_k;
        if t_now < 0.0 {
            wake = wake.min(next_beacon).min(next_word);
        }
        if client {
            wake = wake.min(next_router_check);
        }
        let timeout = Duration::from_secs_f64((wake - unix_now()).clamp(0.0, 1.0));
        let event = match tokio::time::timeout(timeout, rx.recv()).await {
            Ok(Some(e)) => e,
            Ok(None) => bail!("the event channel closed"),
            Err(_) => continue,
        };
        match event {
            Event::Said(key, bytes) => {
                let Some(from) = keys.uav_of(&key) else { continue };
                if from == id || ignored.contains(&from) {
                    continue;
                }
                let (sent, body, seq) = match door.admit_envelope(Channel::Radio, &key, &bytes, f64::INFINITY) {
                    Ok(e) => (e.t, e.body, e.seq),
                    Err(Refused::Malformed) => {
                        counts.malformed += 1;
                        continue;
                    }
                    Err(Refused::Rejected(_)) => {
                        counts.rejected += 1;
                        continue;
                    }
                };
                // Zenoh keeps one key's order, not a sender's across cells: an older one is late.
                if last_seq.get(&from).is_some_and(|&s| seq <= s) {
                    counts.rejected += 1;
                    continue;
                }
                last_seq.insert(from, seq);
                let d = (unix_now() - epoch) - sent;
                let least = offsets.entry(from).or_insert(d);
                *least = least.min(d);
                let offset = *least;
                if offset.abs() > settings.clock_tolerance && t_now >= 0.0 {
                    error!(
                        "UAV {from}'s messages are dated {offset:+.3} s off this clock (--clock-tolerance {} s): its plans cannot be timed; failsafe",
                        settings.clock_tolerance
                    );
                    lock(&shared).offboard.failsafe(Why::SwarmLost);
                    ignored.insert(from);
                    continue;
                }
                match body {
                    Body::Ready(r) if r.mission != digest => {
                        if t_now < 0.0 {
                            mismatched.insert(from, r.mission);
                            continue;
                        }
                        error!("UAV {from} flies another mission (digest {}): not heard", r.mission.hex());
                        ignored.insert(from);
                    }
                    Body::Ready(_) => counts.beacons += 1,
                    Body::Say(b) => {
                        counts.heard += 1;
                        ears.heard(from, b);
                    }
                    _ => {}
                }
            }
            Event::UavAlive(Some(j), false) if j != id => {
                ears.gone(j, (unix_now() - epoch).max(0.0));
            }
            Event::UavAlive(Some(j), true) if ears.ghosts.contains_key(&j) => {
                ears.ghosts.remove(&j);
                info!("UAV {j}'s agent is back: its plans are heard again");
            }
            Event::Interrupted => {
                lock(&shared).offboard.failsafe(Why::SwarmLost);
                break Err(130u8);
            }
            _ => {}
        }
    };
    drop(alive);
    {
        let mut s = lock(&shared);
        s.ended = true;
    }
    let flew = lock(&shared).offboard.has_flown();
    let failsafe = match lock(&shared).offboard.phase() {
        Phase::Failsafe(action, why) => Some((action, why)),
        _ => None,
    };
    tokio::time::sleep(Duration::from_secs_f64(END_HOLD)).await;
    let sent_setpoints = {
        let mut s = lock(&shared);
        s.stop = true;
        s.offboard.setpoints_sent()
    };
    let code = match (outcome, refusal) {
        (Err(code), _) => {
            info!("interrupted; the vehicle holds");
            ExitCode::from(code)
        }
        (Ok(()), Some(Refusal::Clock { uav, offset })) => {
            error!(
                "UAV {uav}'s messages are dated {offset:+.3} s off this clock, beyond --clock-tolerance {} s: refusing to fly (synchronize the clocks, e.g. with NTP or PTP, and give every program the same --epoch)",
                settings.clock_tolerance
            );
            ExitCode::from(app::cli::USAGE)
        }
        (Ok(()), Some(Refusal::Mission { uav, theirs })) => {
            let first = digest.first_difference(&theirs).map(|d| format!("; the first setting that differs: {d}"));
            error!(
                "UAV {uav} flies another mission (digest {}) than {} (digest {}){}: refusing to fly",
                theirs.hex(),
                config_path.display(),
                digest.hex(),
                first.unwrap_or_default()
            );
            ExitCode::from(app::cli::USAGE)
        }
        (Ok(()), None) => {
            info!(
                "mission over at t = {end:.1} s: {} plans sent, {} heard from neighbours (and {} ready beacons), {} setpoints to the autopilot, {} instants skipped{}",
                counts.sent,
                counts.heard,
                counts.beacons,
                sent_setpoints,
                counts.skipped,
                if counts.malformed + counts.rejected > 0 {
                    format!(", {} malformed and {} refused messages", counts.malformed, counts.rejected)
                } else {
                    String::new()
                }
            );
            match failsafe {
                _ if !flew => {
                    error!("the vehicle never flew in OFFBOARD: is its autopilot at {address}?");
                    ExitCode::FAILURE
                }
                Some((action, why)) => {
                    error!("the flight ended in its failsafe ({}, because {why})", failsafe_word(action));
                    ExitCode::FAILURE
                }
                None => ExitCode::SUCCESS,
            }
        }
    };
    let _ = net.session.close().await;
    Ok(code)
}

/// The first neighbour, by id, whose mission differs or whose clock is beyond `tolerance`.
fn judge(offsets: &BTreeMap<u32, f64>, mismatched: &BTreeMap<u32, MissionDigest>, tolerance: f64) -> Option<Refusal> {
    if let Some((&uav, theirs)) = mismatched.iter().next() {
        return Some(Refusal::Mission { uav, theirs: theirs.clone() });
    }
    offsets.iter().find(|(_, o)| o.abs() > tolerance).map(|(&uav, &offset)| Refusal::Clock { uav, offset })
}

fn phase_word(p: Phase) -> String {
    match p {
        Phase::Connecting => "no heartbeat from the autopilot yet".into(),
        Phase::Streaming => "streaming setpoints".into(),
        Phase::Switching => "asking for OFFBOARD".into(),
        Phase::Arming => "arming".into(),
        Phase::Flying => "in OFFBOARD and armed".into(),
        Phase::Failsafe(a, why) => format!("failsafe ({}, because {why})", failsafe_word(a)),
    }
}

#[derive(Debug, Default)]
struct Counts {
    sent: u64,
    heard: u64,
    beacons: u64,
    malformed: u64,
    rejected: u64,
    skipped: u64,
}

/// What the agent heard since its last instant, and what it keeps of its neighbours.
#[derive(Debug, Default)]
struct Ears {
    /// The newest broadcast of each sender since the last instant.
    inbox: BTreeMap<u32, Broadcast>,
    /// The neighbours found gone since the last instant.
    gone: Vec<Broadcast>,
    /// The newest plan heard from each neighbour.
    plans: BTreeMap<u32, Plan>,
    /// The vehicles of gone neighbours, still avoided as bodies.
    ghosts: BTreeMap<u32, BodySeen>,
}

impl Ears {
    fn heard(&mut self, from: u32, b: Broadcast) {
        if let Broadcast::Plan(msg) = &b
            && let Ok(plan) = Plan::from_params(&msg.segments)
        {
            self.plans.insert(from, plan);
        }
        if self.inbox.get(&from).is_none_or(|old| old.t() <= b.t()) {
            self.inbox.insert(from, b);
        }
    }

    /// Neighbour `j`'s agent is gone at `t`. Its autopilot flies its last setpoint until its
    /// offboard-loss failsafe holds it (PX4's `COM_OF_LOSS_T`): it is avoided where its plan had
    /// it, as a body as wide as it goes in that time. Nothing else shows it: no onboard sensor
    /// is read.
    fn gone(&mut self, j: u32, t: f64) {
        self.gone.push(Broadcast::Gone { id: j, t });
        self.inbox.remove(&j);
        match self.plans.remove(&j) {
            Some(plan) => {
                let s = plan.state(t);
                let body = BodySeen { p: s.p, v: DVec3::ZERO, radius: s.v.length() * GONE_DRIFT };
                info!(
                    "UAV {j}'s agent is gone (its liveliness token vanished): its vehicle is avoided as a body at {:.1},{:.1},{:.1} within {:.1} m",
                    s.p.x, s.p.y, s.p.z, body.radius
                );
                self.ghosts.insert(j, body);
            }
            None => info!("UAV {j}'s agent is gone (its liveliness token vanished); no plan of it was heard"),
        }
    }
}

/// What one instant gave.
enum Stepped {
    /// No fresh state from the autopilot: nothing planned.
    NoState,
    /// Nothing to broadcast (or nothing flyable: the failsafe was taken).
    Quiet,
    /// The broadcast to put, from the position the UAV was at.
    Said { from: DVec3, broadcast: Broadcast },
}

/// One sampling instant: the planner steps on the autopilot's state and what was heard; what it
/// flies goes to the link.
fn step(
    shared: &Mutex<Shared>,
    brain: &mut Brain,
    mission: &Mission,
    index: usize,
    t: f64,
    ears: &mut Ears,
) -> Stepped {
    let Some(state) = lock(shared).offboard.state() else { return Stepped::NoState };
    if unix_now() - state.at > STALE_STATE {
        return Stepped::NoState;
    }
    let target = mission.task_at(index, t).map(|task| {
        let ts = mission.target_state(index, task, t).unwrap_or_default();
        planner::TargetSeen { task, t, p: ts.p, v: ts.v }
    });
    // No onboard sensor is read: the map's buildings are the planner's (`use_map`), and the
    // neighbours are heard, not seen; only the vehicles of gone neighbours are bodies.
    let bodies = ears.ghosts.values().copied().collect();
    let sensed = Sensed { t, p: state.p, v: state.v, target, points: Vec::new(), bodies };
    let heard: Vec<Broadcast> = ears.gone.drain(..).chain(std::mem::take(&mut ears.inbox).into_values()).collect();
    let outcome = brain.step(&sensed, &heard, &WallClock::new());
    let broadcast = outcome.broadcast();
    match outcome.fly {
        Some(Fly::Plan(msg)) => match Plan::from_params(&msg.segments) {
            Ok(plan) => lock(shared).flight = Some(Flight::Plan(plan)),
            Err(e) => {
                error!("t = {t:.2} s: the planner's plan does not rebuild ({e})");
                lock(shared).offboard.failsafe(Why::PlannerError);
                return Stepped::Quiet;
            }
        },
        Some(Fly::Dmpc { track, .. }) => lock(shared).flight = Some(Flight::Dmpc(track)),
        None => {}
    }
    match broadcast {
        Some(broadcast) => Stepped::Said { from: state.p, broadcast },
        None => Stepped::Quiet,
    }
}
