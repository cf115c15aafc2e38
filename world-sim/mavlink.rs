//! `world-sim --mavlink PORT`: world-sim as a vehicle simulator only. Each UAV is a PX4-like
//! autopilot (`offboard::Px4`) on its own UDP link, sending to its agent at PORT + i as PX4
//! SITL's offboard link sends to 14540 + i; Corke's model and its controller follow the offboard
//! setpoints, in real time from the mission epoch. world-sim is not the radio here: the agents
//! hear each other over Zenoh. It records the ground truth and writes the same results.

use std::io::Write as _;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use app::clock::unix_now;
use app::show::Show;
use app::store;
use glam::DVec3;
use mavlink::MavConnection;
use offboard::{MavMessage, Px4, Px4Config, Px4Event, Target};
use results::{LinkStats, RunMode};
use tracing::{error, info, warn};
use vehicle::Reference;
use world::Lockstep;

/// How often the loop wakes to read the links, step the physics and send what is due.
const TICK: Duration = Duration::from_millis(1);
/// AUTO.LAND's descent, m/s.
const LAND_SPEED: f64 = 0.7;

/// Where the vehicles' links go.
pub struct Links {
    /// UAV i's host, the last for the rest.
    pub hosts: Vec<String>,
    pub port: u16,
    pub epoch: f64,
}

struct Vehicle {
    px4: Px4,
    conn: Arc<mavlink::Connection<MavMessage>>,
    /// Receipt times of its setpoints from t = 0 on, mission time.
    received: Vec<f64>,
    offboard_at: Option<f64>,
    lost: u32,
}

/// One message from a vehicle's link: whose, when (Unix seconds), what.
struct Received {
    uav: usize,
    at: f64,
    msg: MavMessage,
}

/// Each vehicle's link, its local origin at `homes[i]` (its start, as a PX4 vehicle's EKF
/// origin is where it starts).
fn open(links: &Links, homes: &[DVec3]) -> Result<(Vec<Vehicle>, Receiver<Received>)> {
    let (tx, rx) = channel();
    let mut vehicles = Vec::with_capacity(homes.len());
    for (i, &home) in homes.iter().enumerate() {
        let port = u32::from(links.port) + i as u32;
        let port = u16::try_from(port)
            .with_context(|| format!("--mavlink {}: UAV {} would be on port {port}", links.port, i + 1))?;
        let host = links.hosts.get(i).or(links.hosts.last()).map_or("127.0.0.1", String::as_str);
        let address = format!("udpout:{host}:{port}");
        let conn = Arc::new(
            mavlink::connect::<MavMessage>(&address).with_context(|| format!("opening the MAVLink link {address}"))?,
        );
        let reader = Arc::clone(&conn);
        let tx = tx.clone();
        std::thread::Builder::new().name(format!("mavlink-{i}")).spawn(move || {
            loop {
                match reader.recv() {
                    Ok((_, msg)) => {
                        if tx.send(Received { uav: i, at: unix_now(), msg }).is_err() {
                            return;
                        }
                    }
                    // Garbage and a peer not yet listening are nothing to stop for.
                    Err(_) => std::thread::sleep(Duration::from_millis(1)),
                }
            }
        })?;
        let system_id = u8::try_from(i + 1).unwrap_or(u8::MAX);
        vehicles.push(Vehicle {
            px4: Px4::new(Px4Config::new(system_id, home)),
            conn,
            received: Vec::new(),
            offboard_at: None,
            lost: 0,
        });
    }
    Ok((vehicles, rx))
}

/// The simulated vehicles' flight to the mission's end; the results are written to `out`.
pub fn run(mut ls: Lockstep, show: &mut Show, links: &Links, out: &std::path::Path, progress: bool) -> Result<bool> {
    let n = ls.world().len();
    if n > 254 {
        anyhow::bail!("--mavlink flies at most 254 vehicles (one MAVLink system id each, 1 to 254); --uavs {n}");
    }
    let homes: Vec<DVec3> = ls.world().mission().uavs[..n].iter().map(|u| u.start).collect();
    let (mut vehicles, rx) = open(links, &homes)?;
    info!(
        "{n} simulated PX4-like vehicles sending to {} ports {}..{}; mission time 0 in {:.1} s",
        links.hosts.join(", "),
        links.port,
        u32::from(links.port) + n as u32 - 1,
        links.epoch - unix_now()
    );
    if progress {
        print_progress(&ls);
    }
    let wall0 = Instant::now();
    let mut next_progress = 0.0;
    let mut last_frame = u64::MAX;
    let mut next_word = unix_now() + app::net::SAY_EVERY.as_secs_f64();
    loop {
        let now = unix_now();
        let t = now - links.epoch;
        while let Ok(Received { uav, at, msg }) = rx.try_recv() {
            let v = &mut vehicles[uav];
            let before = v.px4.setpoints_received();
            if let Some(ack) = v.px4.receive(at, &msg) {
                let _ = v.conn.send(&v.px4.header(), &ack);
            }
            if v.px4.setpoints_received() > before && at - links.epoch >= 0.0 {
                v.received.push(at - links.epoch);
            }
        }
        let sim_t = ls.time();
        for (i, v) in vehicles.iter_mut().enumerate() {
            let here = ls.world().vehicle(i).state().p;
            let (reference, at) = match v.px4.target(now, here) {
                Target::Hold(p) => (Reference::hover(p), sim_t),
                Target::Follow { setpoint, at } => {
                    (Reference { p: setpoint.p, v: setpoint.v, a: setpoint.a, yaw: 0.0 }, (at - links.epoch).max(0.0))
                }
                Target::Land { from, at } => {
                    let down = (LAND_SPEED * (now - at)).min(-from.z).max(0.0);
                    let p = from + DVec3::new(0.0, 0.0, down);
                    let v = if p.z < 0.0 { DVec3::new(0.0, 0.0, LAND_SPEED) } else { DVec3::ZERO };
                    (Reference { p, v, a: DVec3::ZERO, yaw: 0.0 }, sim_t)
                }
            };
            ls.steer(i, reference, at);
            for e in v.px4.take_events() {
                let uav = ls.world().mission().uavs[i].id;
                match e {
                    Px4Event::Offboard | Px4Event::Armed => {
                        info!(uav, t, "UAV {uav}: {e:?}");
                        if v.px4.in_offboard() && v.px4.armed() && v.offboard_at.is_none() {
                            v.offboard_at = Some(t);
                        }
                    }
                    Px4Event::ModeRefused => warn!(uav, t, "UAV {uav}: OFFBOARD refused, no setpoint stream yet"),
                    Px4Event::OffboardLost { silent_s } => {
                        v.lost += 1;
                        error!(uav, t, "UAV {uav}: no setpoint for {silent_s:.2} s: left OFFBOARD, holding");
                    }
                    Px4Event::Landing => warn!(uav, t, "UAV {uav}: landing"),
                }
            }
        }
        let going = if t >= 0.0 { ls.run_to(ls.step_of(t)) } else { true };
        for (i, v) in vehicles.iter_mut().enumerate() {
            let s = ls.world().vehicle(i).state();
            for m in v.px4.poll(now, s.p, s.v) {
                let _ = v.conn.send(&v.px4.header(), &m);
            }
        }
        // A frame per sensing instant passed, as in lockstep (not one per tick).
        if ls.instant() != last_frame
            && let Some(frame) = ls.frame()
        {
            last_frame = ls.instant();
            show.frame(frame);
        }
        if progress && t >= next_progress {
            next_progress = t.max(0.0) + 1.0;
            print_progress(&ls);
        }
        if t < 0.0 && now >= next_word {
            next_word = now + app::net::SAY_EVERY.as_secs_f64();
            let waiting: Vec<String> = vehicles
                .iter()
                .enumerate()
                .filter(|(_, v)| v.px4.setpoints_received() == 0)
                .map(|(i, _)| ls.world().mission().uavs[i].id.to_string())
                .collect();
            if !waiting.is_empty() {
                info!(
                    "mission time 0 in {:.1} s; no setpoints yet for UAV {}: start their agents with --vehicle mavlink:udpin:0.0.0.0:PORT",
                    -t,
                    waiting.join(", ")
                );
            }
        }
        if !going {
            break;
        }
        std::thread::sleep(TICK);
    }
    let mission = ls.world().mission().clone();
    let sim_time = ls.time();
    let links: Vec<LinkStats> =
        vehicles.iter().enumerate().map(|(i, v)| link_stats(mission.uavs[i].id, v, sim_time)).collect();
    let mut result = ls.finish(RunMode::MultiProcess, wall0.elapsed().as_secs_f64());
    let m = &mut result.metrics;
    m.setup.clock = results::ClockMode::RealTime { speed: 1.0 };
    m.setup.vehicles = results::Vehicles::Mavlink;
    m.world_peak_rss_mb = app::usage::peak_rss_mb();
    m.links = links;
    store::write_run(out, &mission, m, &result.recorder.samples).context("writing the results")?;
    let all_flew = m.links.iter().all(|l| l.offboard_at_s.is_some() && l.offboard_lost == 0);
    info!(
        "completed at t = {:.1} s; collisions {} UAV-UAV, {} UAV-building; min separation {:.3} m; setpoints {:.1} Hz (largest gap {:.1} ms); results in {}",
        m.sim_time_s,
        m.collisions.uav_uav,
        m.collisions.uav_obstacle,
        m.min_separation_m.unwrap_or(f64::INFINITY),
        m.links.iter().map(|l| l.rate_hz).fold(f64::INFINITY, f64::min),
        m.links.iter().map(|l| l.gap_max_ms).fold(0.0, f64::max),
        out.display()
    );
    for l in &m.links {
        if l.offboard_at_s.is_none() {
            error!("UAV {}: never flew in OFFBOARD (no agent on its port?)", l.uav);
        }
    }
    Ok(m.safe() && all_flew)
}

fn link_stats(uav: u32, v: &Vehicle, mission_s: f64) -> LinkStats {
    let mut gaps: Vec<f64> = v.received.windows(2).map(|w| (w[1] - w[0]) * 1e3).collect();
    gaps.sort_by(f64::total_cmp);
    let at =
        |q: f64| -> f64 { if gaps.is_empty() { 0.0 } else { gaps[((gaps.len() - 1) as f64 * q).round() as usize] } };
    LinkStats {
        uav,
        setpoints: v.received.len() as u64,
        rate_hz: if mission_s > 0.0 { v.received.len() as f64 / mission_s } else { 0.0 },
        gap_median_ms: at(0.5),
        gap_p99_ms: at(0.99),
        gap_max_ms: gaps.last().copied().unwrap_or(0.0),
        offboard_at_s: v.offboard_at,
        offboard_lost: v.lost,
    }
}

fn print_progress(ls: &Lockstep) {
    if let Ok(line) = serde_json::to_string(&ls.progress()) {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
    }
}

/// Exit status for the flight's outcome.
pub fn exit(ok: bool) -> ExitCode {
    if ok { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}
