//! `agent --id N CONFIG`: one UAV's planner as its own process, talking over Zenoh.
//!
//! It links the planner, the protocol and the programs' boundary, not the simulator: this is
//! the program that would run on a UAV's own computer. world-sim is its sensors and its radio:
//! each `Sense` carries what the UAV senses and the broadcasts it heard, so an instant never
//! waits for a neighbour.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use app::choices::Planning;
use app::clock::WallClock;
use app::door::{Door, Refused};
use app::{cli, net};
use brain::Brain;
use clap::{Args as ClapArgs, Parser};
use proto::{Body, Channel, Control, Done, Keys, Ready, Sender, Sense, Stamp};
use tokio::sync::mpsc;
use tracing::{error, info};
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::SampleKind;

/// Between two attempts to reach world-sim's router while it starts.
const CONNECT_RETRY: Duration = Duration::from_millis(100);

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
    #[command(flatten)]
    planning: Planning,
    #[command(flatten)]
    timeouts: Timeouts,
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
    cli::run_main(&prog, args.verbosity, 1, run(args))
}

async fn run(args: Args) -> Result<ExitCode> {
    let id = args.id;
    if let Err(e) = args.timeouts.check() {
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
    let p = args.planning;
    let brain = Brain::new(p.planner(), &mission, index, p.solver(), p.seed.unwrap_or(mission.config.mission.seed));
    // World-sim may still be starting its router: retry for as long as we would wait for it anyway.
    let session =
        args.zenoh.open_retrying(net::Mode::Client, args.timeouts.world(), CONNECT_RETRY, u64::from(id)).await?;
    let (net, rx) = Net::open(session, &keys, id).await?;
    let mut agent = Agent {
        id,
        brain,
        malformed: 0,
        rejected: brain::Rejected::default(),
        net,
        stamp: Stamp::new(&args.mission_id, Sender::Uav(id), app::clock::first_sequence()),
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
        End::Interrupted => {
            info!("interrupted; leaving");
            Ok(ExitCode::from(130))
        }
        End::WorldGone => bail!("world-sim is gone (its liveliness token disappeared)"),
        End::WorldSilent { started } => bail!(
            "world-sim has been silent for {} s ({}); is it running with the same --mission-id {}?",
            args.timeouts.world_timeout,
            if started { "mid-mission" } else { "never heard" },
            args.mission_id
        ),
    }
}

/// What the agent keeps open on the network: the client session, the subscriptions feeding the
/// event loop, its publishers and its liveliness token.
struct Net {
    session: zenoh::Session,
    _subscribers: Vec<Subscriber<()>>,
    _token: zenoh::liveliness::LivelinessToken,
    done: Publisher<'static>,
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
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                let _ = tx.send(Event::Interrupted);
            }
        });
        let done = net::publisher(&session, keys.done(id)).await?;
        let token = net::token(&session, keys.alive(id)).await?;
        Ok((Net { session, _subscribers: subscribers, _token: token, done }, rx))
    }
}

/// Why the agent's loop ended.
enum End {
    Shutdown(String),
    Interrupted,
    WorldGone,
    WorldSilent { started: bool },
}

/// One UAV's planner on the network.
struct Agent {
    id: u32,
    brain: Brain,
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
        let ready = Body::Ready(Ready { id: self.id, pid: std::process::id() });
        net::put(&self.net.done, self.stamp.seal(0.0, ready.clone())).await?;
        let mut started = false;
        let mut next_ready = Instant::now() + limits.ready();
        let mut heard_world = Instant::now();
        let mut pending: Option<Sense> = None;
        loop {
            if rx.is_empty()
                && let Some(s) = pending.take()
            {
                self.step(s).await?;
                heard_world = Instant::now();
            }
            // Sleep until the next thing that can happen without an event.
            let mut wake = heard_world + limits.world();
            if !started {
                wake = wake.min(next_ready);
            }
            let timeout = wake.saturating_duration_since(Instant::now());
            match tokio::time::timeout(timeout, rx.recv()).await {
                Ok(Some(Event::Sense(bytes))) => {
                    let key = self.keys.sense(self.id);
                    // world-sim keeps the time: its instants are never "in the future".
                    if let Some(Body::Sense(mut s)) = self.admit(Channel::Sense, &key, &bytes, f64::INFINITY) {
                        started = true;
                        heard_world = Instant::now();
                        if let Some(old) = pending.take() {
                            // Heard is heard: the skipped instant's broadcasts go first.
                            s.heard = old.heard.into_iter().chain(s.heard).collect();
                        }
                        pending = Some(s);
                    }
                }
                Ok(Some(Event::Control(bytes))) => {
                    let key = self.keys.control();
                    if let Some(Body::Control(Control::Shutdown { reason })) =
                        self.admit(Channel::Control, &key, &bytes, f64::INFINITY)
                    {
                        return Ok(End::Shutdown(reason));
                    }
                }
                Ok(Some(Event::WorldAlive(true))) => heard_world = Instant::now(),
                Ok(Some(Event::WorldAlive(false))) if started => return Ok(End::WorldGone),
                Ok(Some(Event::WorldAlive(false))) => {}
                Ok(Some(Event::Interrupted)) => return Ok(End::Interrupted),
                Ok(None) => bail!("the event channel closed"),
                Err(_) => {}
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

    /// One instant: step the planner on what it senses and heard, report the outcome (its
    /// broadcast goes out on world-sim's radio).
    async fn step(&mut self, sense: Sense) -> Result<()> {
        self.brain.set_rebroadcast(sense.rebroadcast);
        let mut outcome = self.brain.step(&sense.sensed, &sense.heard, &WallClock::new());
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
        let done = Done { id: self.id, step: sense.step, outcome };
        net::put(&self.net.done, self.stamp.seal(sense.sensed.t, Body::Done(done))).await
    }
}
