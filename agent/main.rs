//! `agent --id N CONFIG`: one UAV's DRHO planner as its own process, talking over Zenoh.

#[path = "../common/choices.rs"]
mod choices;
#[path = "../common/cli.rs"]
mod cli;
#[path = "../common/net.rs"]
mod net;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use choices::{PlannerArg, SolverArg};
use clap::Parser;
use glam::DVec3;
use proto::{Body, Control, Counts, Done, Ready, Sense, Solve, decode, encode};
use tokio::sync::mpsc;
use world::{Brain, Broadcast, Clock, Sensed};
use zenoh::sample::SampleKind;

/// One UAV of a tauswarm mission: plans with improved tau-G DRHO, hears only neighbours within R_c.
#[derive(Debug, Parser)]
#[command(name = "agent", version, about, long_about = None)]
struct Args {
    /// The UAV's id in the config.
    #[arg(long)]
    id: u32,
    /// The mission config (TOML), the same file world-sim flies.
    config: PathBuf,
    /// Names this mission's Zenoh keys (as world-sim's).
    #[arg(long, default_value = "default")]
    mission_id: String,
    /// Override the config's solver.
    #[arg(long, value_enum)]
    solver: Option<SolverArg>,
    /// The planner: improved tau-G DRHO or the DMPC baseline.
    #[arg(long, value_enum, default_value_t = PlannerArg::Taug)]
    planner: PlannerArg,
    #[arg(long)]
    seed: Option<u64>,
    /// Leave with an error when world-sim has been silent (or gone) this long, s.
    #[arg(long, default_value_t = 15.0)]
    world_timeout: f64,
    #[command(flatten)]
    zenoh: net::ZenohArgs,
}

enum Event {
    Sense(Vec<u8>),
    Plan(String, Vec<u8>),
    Control(Vec<u8>),
    WorldAlive(bool),
    Interrupted,
}

fn main() -> ExitCode {
    let args: Args = match cli::parse() {
        Ok(a) => a,
        Err(code) => return code,
    };
    let prog = format!("agent {}", args.id);
    cli::run_main(&prog, 1, run(args))
}

async fn run(args: Args) -> Result<ExitCode> {
    let id = args.id;
    let shown = args.config.display().to_string();
    let prog = format!("agent {id}");
    let mission = match cli::mission_or_exit(&prog, &args.config) {
        Ok(m) => m,
        Err(code) => return Ok(code),
    };
    let Some(index) = mission.uavs.iter().position(|u| u.id == id) else {
        let known: Vec<u32> = mission.uavs.iter().map(|u| u.id).collect();
        eprintln!("agent {id}: error: --id {id}: {shown} defines no UAV with this id (it has {known:?})");
        return Ok(ExitCode::from(2));
    };
    let keys = match cli::keys_or_exit(&prog, &args.mission_id) {
        Ok(k) => k,
        Err(code) => return Ok(code),
    };
    let solver = args.solver.map(SolverArg::kind);
    let seed = args.seed.unwrap_or(mission.config.mission.seed);
    let mut brain = Brain::new(args.planner.kind(), &mission, index, solver, seed);

    // World-sim may still be starting its router: retry for as long as we would wait for it anyway.
    let give_up = Instant::now() + Duration::from_secs_f64(args.world_timeout);
    let session = loop {
        match args.zenoh.open(net::Mode::Client).await {
            Ok(s) => break s,
            Err(e) if Instant::now() >= give_up => return Err(e),
            Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
        }
    };
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let (tx, mut rx) = mpsc::unbounded_channel::<Event>();
    let _sense =
        net::forward(&session, keys.sense(id), &tx, |s| Event::Sense(s.payload().to_bytes().into_owned())).await?;
    let _plans = net::forward(&session, keys.plans(), &tx, |s| {
        Event::Plan(s.key_expr().to_string(), s.payload().to_bytes().into_owned())
    })
    .await?;
    let _control =
        net::forward(&session, keys.control(), &tx, |s| Event::Control(s.payload().to_bytes().into_owned())).await?;
    let _world =
        net::forward_liveliness(&session, keys.alive_world(), &tx, |s| Event::WorldAlive(s.kind() == SampleKind::Put))
            .await?;
    let t5 = tx.clone();
    tokio::spawn(async move {
        if tokio::signal::ctrl_c().await.is_ok() {
            let _ = t5.send(Event::Interrupted);
        }
    });
    let plan_pub = net::publisher(&session, keys.plan(id)).await?;
    let done_pub = net::publisher(&session, keys.done(id)).await?;
    let _token = session.liveliness().declare_token(keys.alive(id)).await.map_err(z)?;

    let ready = encode(&Body::Ready(Ready { id, pid: std::process::id() }));
    done_pub.put(ready.clone()).await.map_err(z)?;
    let mut started = false;
    let mut last_ready = Instant::now();
    let mut heard_world = Instant::now();
    let silence = Duration::from_secs_f64(args.world_timeout);
    // Plans heard, by (sender, instant time bits): the lockstep inbox of the next instant.
    let mut heard: BTreeMap<(u32, u64), Broadcast> = BTreeMap::new();
    let mut counts = Counts::default();
    let mut prev_t: Option<f64> = None;
    let mut pending: Option<Sense> = None;
    loop {
        // A Sense is processed once every plan it says to expect has arrived.
        if let Some(s) = pending.take() {
            let missing: Vec<u32> = match prev_t {
                Some(pt) => {
                    s.expect.iter().copied().filter(|j| *j != id && !heard.contains_key(&(*j, pt.to_bits()))).collect()
                }
                None => Vec::new(),
            };
            if missing.is_empty() || heard_world.elapsed() > Duration::from_secs(5) {
                if !missing.is_empty() {
                    eprintln!(
                        "agent {id}: warning: plans of {missing:?} did not arrive for t = {:.1} s; ticking without them",
                        s.t
                    );
                }
                step(&mut brain, &s, prev_t, &mut heard, &mut counts, &plan_pub, &done_pub).await?;
                prev_t = Some(s.t);
                heard_world = Instant::now();
            } else {
                pending = Some(s);
            }
        }
        let wait = if pending.is_some() { Duration::from_millis(20) } else { Duration::from_millis(200) };
        let event = tokio::time::timeout(wait, rx.recv()).await;
        match event {
            Ok(Some(Event::Sense(bytes))) => match decode(&bytes) {
                Ok(Body::Sense(s)) => {
                    started = true;
                    heard_world = Instant::now();
                    pending = Some(s);
                }
                Ok(_) | Err(_) => {
                    counts.malformed += 1;
                    eprintln!("agent {id}: warning: dropped a malformed message on {}", keys.sense(id));
                }
            },
            Ok(Some(Event::Plan(key, bytes))) => match decode(&bytes) {
                Ok(Body::Plan(m)) if keys.uav_of(&key) == Some(m.id) => {
                    heard.insert((m.id, m.t.to_bits()), Broadcast::Plan(m));
                }
                Ok(Body::Prediction(m)) if keys.uav_of(&key) == Some(m.id) => {
                    heard.insert((m.id, m.t.to_bits()), Broadcast::Prediction(m));
                }
                Ok(_) | Err(_) => {
                    counts.malformed += 1;
                    eprintln!("agent {id}: warning: dropped a malformed message on {key}");
                }
            },
            Ok(Some(Event::Control(bytes))) => match decode(&bytes) {
                Ok(Body::Control(Control::Shutdown { reason })) => {
                    eprintln!("agent {id}: world-sim ended the mission ({reason}); leaving");
                    let _ = session.close().await;
                    return Ok(ExitCode::SUCCESS);
                }
                Ok(_) => {}
                Err(_) => counts.malformed += 1,
            },
            Ok(Some(Event::WorldAlive(true))) => heard_world = Instant::now(),
            Ok(Some(Event::WorldAlive(false))) => {
                if started {
                    let _ = session.close().await;
                    bail!("world-sim is gone (its liveliness token disappeared)");
                }
            }
            Ok(Some(Event::Interrupted)) => {
                eprintln!("agent {id}: interrupted; leaving");
                let _ = session.close().await;
                return Ok(ExitCode::from(130));
            }
            Ok(None) => bail!("the event channel closed"),
            Err(_) => {}
        }
        if !started && last_ready.elapsed() > Duration::from_millis(250) {
            // World-sim may have subscribed after our first Ready.
            done_pub.put(ready.clone()).await.map_err(z)?;
            last_ready = Instant::now();
        }
        if heard_world.elapsed() > silence {
            let _ = session.close().await;
            bail!(
                "world-sim has been silent for {} s ({}); is it running with the same --mission-id {}?",
                args.world_timeout,
                if started { "mid-mission" } else { "never heard" },
                args.mission_id
            );
        }
    }
}

/// The process's wall clock, for solve times.
struct WallClock(Instant);

impl Clock for WallClock {
    fn now(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}

/// One lockstep instant: feed the planner, tick, publish, report.
async fn step(
    brain: &mut Brain,
    s: &Sense,
    prev_t: Option<f64>,
    heard: &mut BTreeMap<(u32, u64), Broadcast>,
    counts: &mut Counts,
    plan_pub: &zenoh::pubsub::Publisher<'_>,
    done_pub: &zenoh::pubsub::Publisher<'_>,
) -> Result<()> {
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    // The inbox: what was broadcast at the previous instant, in sender order, as in process.
    let inbox: Vec<Broadcast> = match prev_t {
        Some(pt) => heard.iter().filter(|((_, b), _)| *b == pt.to_bits()).map(|(_, m)| m.clone()).collect(),
        None => Vec::new(),
    };
    heard.retain(|(_, b), _| f64::from_bits(*b) > s.t - 1.0);
    let sensed = Sensed {
        t: s.t,
        p: DVec3::from_array(s.p),
        v: DVec3::from_array(s.v),
        target: s.target.map(|(task, p, v)| (task as usize, DVec3::from_array(p), DVec3::from_array(v))),
        points: s.points.iter().map(|p| DVec3::from_array(*p)).collect(),
    };
    let (outcome, sent) = brain.step(&sensed, &inbox, &WallClock(Instant::now()));
    let m = outcome.messages;
    let mut done = Done {
        id: brain.id(),
        step: s.step,
        plan: None,
        dmpc: outcome.dmpc,
        published: None,
        solves: outcome.solves.iter().map(|x| Solve { report: x.report, wall_ms: x.wall_ms }).collect(),
        unresolved: outcome.unresolved as u32,
        counts: Counts {
            sent: m.sent,
            received: m.received,
            out_of_range: m.out_of_range,
            malformed: m.malformed + counts.malformed,
        },
    };
    counts.malformed = 0;
    match sent {
        Some(Broadcast::Plan(msg)) => {
            done.plan = Some(msg.segments.clone());
            done.published = Some(msg.version);
            plan_pub.put(encode(&Body::Plan(msg))).await.map_err(z)?;
        }
        Some(Broadcast::Prediction(msg)) => {
            done.published = Some(0);
            plan_pub.put(encode(&Body::Prediction(msg))).await.map_err(z)?;
        }
        None => {}
    }
    done_pub.put(encode(&Body::Done(done))).await.map_err(z)?;
    Ok(())
}
