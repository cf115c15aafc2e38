//! What the programs share about Zenoh: its usual command-line flags, sessions, subscriptions
//! forwarded into an event loop, and publishers that block rather than drop.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};

/// Zenoh's errors are boxed trait objects; this turns them into anyhow errors with their text.
pub trait ZenohResult<T> {
    fn or_anyhow(self) -> Result<T>;
}

impl<T> ZenohResult<T> for zenoh::Result<T> {
    fn or_anyhow(self) -> Result<T> {
        self.map_err(|e| anyhow::anyhow!("{}", crate::log::strip_build_paths(&e.to_string())))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Mode {
    Router,
    Peer,
    Client,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Router => "router",
            Mode::Peer => "peer",
            Mode::Client => "client",
        }
    }
}

/// Zenoh's own conventions: `-m`, `-e`, `-l`, `--no-multicast-scouting`, `-c`.
#[derive(Debug, Clone, Args)]
pub struct ZenohArgs {
    /// Zenoh mode (default: router for world-sim, client for agents).
    #[arg(short = 'm', long = "mode", value_enum)]
    pub mode: Option<Mode>,
    /// Endpoint(s) to connect to, e.g. tcp/192.168.1.10:7447.
    #[arg(short = 'e', long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoint(s) to listen on, e.g. tcp/0.0.0.0:7447.
    #[arg(short = 'l', long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Do not discover peers by multicast (use explicit endpoints).
    #[arg(long)]
    pub no_multicast_scouting: bool,
    /// A Zenoh configuration file (json5); the flags above override it.
    #[arg(short = 'c', long = "config", value_name = "FILE", id = "zenoh_config")]
    pub zenoh_config: Option<PathBuf>,
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", quoted.join(","))
}

impl ZenohArgs {
    pub fn config(&self, default_mode: Mode) -> Result<zenoh::Config> {
        let mut c = match &self.zenoh_config {
            Some(path) => zenoh::Config::from_file(path)
                .or_anyhow()
                .with_context(|| format!("-c {}: not a usable Zenoh configuration", path.display()))?,
            None => zenoh::Config::default(),
        };
        let set = |c: &mut zenoh::Config, key: &str, value: String| {
            c.insert_json5(key, &value).map_err(|e| anyhow::anyhow!("Zenoh setting {key} = {value}: {e}"))
        };
        set(&mut c, "mode", format!("{:?}", self.mode.unwrap_or(default_mode).as_str()))?;
        if !self.connect.is_empty() {
            set(&mut c, "connect/endpoints", json_list(&self.connect))?;
        }
        if !self.listen.is_empty() {
            set(&mut c, "listen/endpoints", json_list(&self.listen))?;
        }
        if self.no_multicast_scouting {
            set(&mut c, "scouting/multicast/enabled", "false".to_string())?;
        }
        Ok(c)
    }

    /// How the program will reach the network, read back from the configuration it opens.
    pub fn link(&self, default_mode: Mode) -> Result<Link> {
        let c = self.config(default_mode)?;
        let mode = self.mode.unwrap_or(default_mode);
        let get = |key: &str| c.get_json(key).ok().and_then(|j| serde_json::from_str::<serde_json::Value>(&j).ok());
        // A list, or Zenoh's default per mode ({"router": [...], "peer": [...]}).
        let endpoints = |key: &str| -> Vec<String> {
            let v = match get(key) {
                Some(serde_json::Value::Object(by_mode)) => by_mode.get(mode.as_str()).cloned(),
                other => other,
            };
            match v {
                Some(serde_json::Value::Array(items)) => {
                    items.iter().filter_map(|i| i.as_str().map(str::to_string)).collect()
                }
                _ => Vec::new(),
            }
        };
        let listen = if mode == Mode::Client { Vec::new() } else { endpoints("listen/endpoints") };
        let multicast = !matches!(get("scouting/multicast/enabled"), Some(serde_json::Value::Bool(false)));
        Ok(Link { mode, listen, connect: endpoints("connect/endpoints"), multicast })
    }

    pub async fn open(&self, default_mode: Mode) -> Result<zenoh::Session> {
        let config = self.config(default_mode)?;
        zenoh::open(config).await.or_anyhow().with_context(|| {
            format!("opening the Zenoh session (listen {:?}, connect {:?})", self.listen, self.connect)
        })
    }

    /// Opens the session, retrying until `within` has passed: a client may start before the
    /// router it connects to listens. The waits grow from `first` to `RETRY_CAP`, each drawn
    /// between half and one and a half times its nominal length from `jitter` (a UAV's id), so
    /// that hundreds of agents started together do not knock in step. A configuration error
    /// fails at once.
    pub async fn open_retrying(
        &self,
        default_mode: Mode,
        within: Duration,
        first: Duration,
        jitter: u64,
    ) -> Result<zenoh::Session> {
        let config = self.config(default_mode)?;
        let link = self.link(default_mode)?;
        let start = Instant::now();
        let give_up = start + within;
        let mut next_word = start + SAY_EVERY;
        let mut draw = scenario::SplitMix::new(jitter);
        let mut wait = first;
        loop {
            match zenoh::open(config.clone()).await.or_anyhow() {
                Ok(s) => return Ok(s),
                Err(e) if Instant::now() >= give_up => {
                    return Err(e).with_context(|| {
                        format!("{} within {} s: {}", link.unreached(), within.as_secs_f64(), link.ask())
                    });
                }
                Err(_) => {
                    if Instant::now() >= next_word {
                        next_word += SAY_EVERY;
                        tracing::info!(
                            "still {} after {:.0} s (giving up after {} s): {}",
                            link.unreached(),
                            start.elapsed().as_secs_f64(),
                            within.as_secs_f64(),
                            link.ask()
                        );
                    }
                    tokio::time::sleep(wait.mul_f64(draw.range(0.5, 1.5))).await;
                    wait = (wait * 2).min(RETRY_CAP);
                }
            }
        }
    }
}

/// How often a program that waits for another says so again.
pub const SAY_EVERY: Duration = Duration::from_secs(5);

/// How a program reaches the network: its Zenoh mode and endpoints, and whether it scouts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Link {
    pub mode: Mode,
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    pub multicast: bool,
}

impl Link {
    /// Whether it listens in plain TCP on every interface (anyone who reaches the machine joins).
    pub fn open_to_all(&self) -> bool {
        self.listen.iter().any(|e| {
            let e = e.split('#').next().unwrap_or(e);
            e.starts_with("tcp/0.0.0.0:") || e.starts_with("tcp/[::]:")
        })
    }

    /// The question a client that reaches no router puts to its user.
    pub fn ask(&self) -> &'static str {
        if self.connect.is_empty() {
            "is world-sim (or the mission's Zenoh router) running on this network, with multicast scouting on?"
        } else {
            "is world-sim (or the mission's Zenoh router) running there, listening on that endpoint?"
        }
    }

    /// What a client failed to do, for its waiting words and its error.
    pub fn unreached(&self) -> String {
        if self.connect.is_empty() {
            "no Zenoh router found by multicast scouting (give world-sim's or the router's endpoint with -e tcp/HOST:7447)".into()
        } else {
            format!("no Zenoh router reached at {}", self.connect.join(", "))
        }
    }
}

impl std::fmt::Display for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let scouting = if self.multicast { "multicast scouting on" } else { "multicast scouting off" };
        let kind = |e: &String| {
            if e.starts_with("tls/") {
                "TLS"
            } else if e.starts_with("tcp/") {
                "plain TCP"
            } else {
                ""
            }
        };
        let list = |v: &[String]| v.iter().map(|e| format!("{e} ({})", kind(e))).collect::<Vec<_>>().join(", ");
        write!(f, "Zenoh {}", self.mode.as_str())?;
        if !self.listen.is_empty() {
            write!(f, " listening on {}", list(&self.listen))?;
        }
        if !self.connect.is_empty() {
            write!(f, " connecting to {}", list(&self.connect))?;
        } else if self.mode == Mode::Client {
            write!(f, " looking for a router by multicast scouting")?;
        }
        write!(f, ", {scouting}")
    }
}

/// The longest nominal wait between two attempts to open a session.
pub const RETRY_CAP: Duration = Duration::from_secs(1);

/// A subscriber callback that sends `wrap(sample)` into `tx`; a closed channel drops the sample.
fn into_channel<E: Send + 'static>(
    tx: &tokio::sync::mpsc::UnboundedSender<E>,
    wrap: impl Fn(&zenoh::sample::Sample) -> E + Send + Sync + 'static,
) -> impl Fn(zenoh::sample::Sample) + Send + Sync + 'static {
    let tx = tx.clone();
    move |s| {
        let _ = tx.send(wrap(&s));
    }
}

/// Subscribes to `key` and sends `wrap(sample)` into `tx` for each sample: the programs handle every
/// input in one event loop.
pub async fn forward<E: Send + 'static>(
    session: &zenoh::Session,
    key: String,
    tx: &tokio::sync::mpsc::UnboundedSender<E>,
    wrap: impl Fn(&zenoh::sample::Sample) -> E + Send + Sync + 'static,
) -> Result<zenoh::pubsub::Subscriber<()>> {
    session
        .declare_subscriber(key.clone())
        .callback(into_channel(tx, wrap))
        .await
        .or_anyhow()
        .with_context(|| format!("subscribing to {key}"))
}

/// The same for liveliness tokens on `key`, the ones already alive included.
pub async fn forward_liveliness<E: Send + 'static>(
    session: &zenoh::Session,
    key: String,
    tx: &tokio::sync::mpsc::UnboundedSender<E>,
    wrap: impl Fn(&zenoh::sample::Sample) -> E + Send + Sync + 'static,
) -> Result<zenoh::pubsub::Subscriber<()>> {
    session
        .liveliness()
        .declare_subscriber(key.clone())
        .history(true)
        .callback(into_channel(tx, wrap))
        .await
        .or_anyhow()
        .with_context(|| format!("watching liveliness on {key}"))
}

/// A publisher on `key` that blocks rather than drops when the network is congested: lockstep
/// needs every message.
pub async fn publisher(session: &zenoh::Session, key: String) -> Result<zenoh::pubsub::Publisher<'static>> {
    session
        .declare_publisher(key.clone())
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .or_anyhow()
        .with_context(|| format!("publishing on {key}"))
}

/// Puts `payload` on `publisher`'s key.
pub async fn put(publisher: &zenoh::pubsub::Publisher<'_>, payload: Vec<u8>) -> Result<()> {
    publisher.put(payload).await.or_anyhow().with_context(|| format!("putting on {}", publisher.key_expr()))
}

/// Puts `payload` on `key` without a publisher (a key used for a while only, as a UAV's cell's),
/// blocking rather than dropping as `publisher`'s do.
pub async fn put_on(session: &zenoh::Session, key: String, payload: Vec<u8>) -> Result<()> {
    session
        .put(key.clone(), payload)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .or_anyhow()
        .with_context(|| format!("putting on {key}"))
}

/// A liveliness token on `key`: the others see this program as alive while it is held.
pub async fn token(session: &zenoh::Session, key: String) -> Result<zenoh::liveliness::LivelinessToken> {
    session.liveliness().declare_token(key.clone()).await.or_anyhow().with_context(|| format!("declaring {key}"))
}

/// Whether some program holds a liveliness token on `key` now, as the network answers within
/// `wait`.
pub async fn is_alive(session: &zenoh::Session, key: &str, wait: std::time::Duration) -> Result<bool> {
    let replies = session
        .liveliness()
        .get(key)
        .timeout(wait)
        .await
        .or_anyhow()
        .with_context(|| format!("asking who is alive on {key}"))?;
    while let Ok(reply) = replies.recv_async().await {
        if reply.result().is_ok() {
            return Ok(true);
        }
    }
    Ok(false)
}
