//! The live view: one page (compiled in, no CDN) and a websocket that sends it the run's map and
//! then the newest snapshot, at most every [`SEND_EVERY`]; replay's commands come back the same way.
//!
//! The run never waits for a browser: `publish` replaces the newest snapshot and returns; each
//! browser has its own thread that sends what is newest when it can, and one that does not take
//! a message within [`WRITE_TIMEOUT`] is dropped.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

use results::scene::{SceneMap, Snapshot, ViewCommand, ViewMessage};
use tungstenite::{Message, WebSocket};

/// The page, its script and style inline.
const PAGE: &str = include_str!("view/index.html");
/// How often a browser gets a snapshot at most (20 Hz).
pub const SEND_EVERY: Duration = Duration::from_millis(50);
/// A browser that takes longer than this for one message is dropped.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(2);
/// How long a request's head may take to arrive.
const READ_TIMEOUT: Duration = Duration::from_secs(5);
/// Connections served at once (each has a thread); more are closed at once.
pub const MAX_CONNECTIONS: usize = 32;

#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("--view {addr}: {source}")]
    Bind { addr: String, source: std::io::Error },
}

#[derive(Default)]
struct Latest {
    map: Option<Arc<str>>,
    /// The newest snapshot and its number (0: none yet).
    snapshot: Option<Arc<str>>,
    seq: u64,
}

#[derive(Default)]
struct Hub {
    latest: Mutex<Latest>,
    changed: Condvar,
    commands: Mutex<Vec<ViewCommand>>,
    clients: AtomicUsize,
    connections: AtomicUsize,
}

/// A view being served.
pub struct View {
    addr: SocketAddr,
    hub: Arc<Hub>,
    last_publish: Option<Instant>,
}

impl View {
    /// Serves the page at `addr` (`host:port`; port 0 picks one) from a thread of its own.
    pub fn serve(addr: &str) -> Result<View, ViewError> {
        let listener = TcpListener::bind(addr).map_err(|source| ViewError::Bind { addr: addr.to_string(), source })?;
        let local = listener.local_addr().map_err(|source| ViewError::Bind { addr: addr.to_string(), source })?;
        let hub = Arc::new(Hub::default());
        let h = hub.clone();
        std::thread::Builder::new()
            .name("view".into())
            .spawn(move || accept(listener, h))
            .map_err(|source| ViewError::Bind { addr: addr.to_string(), source })?;
        Ok(View { addr: local, hub, last_publish: None })
    }

    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// How many browsers are connected.
    pub fn clients(&self) -> usize {
        self.hub.clients.load(Ordering::Relaxed)
    }

    /// Whether a snapshot is worth building now (someone watches and the last is old enough).
    pub fn wants(&self) -> bool {
        self.clients() > 0 && self.last_publish.is_none_or(|t| t.elapsed() >= SEND_EVERY)
    }

    pub fn publish_map(&mut self, map: &SceneMap) {
        let text = to_json(&ViewMessage::Map(map.clone()));
        lock(&self.hub.latest).map = Some(text.into());
    }

    /// Replaces the newest snapshot; never waits for a browser.
    pub fn publish(&mut self, snapshot: Snapshot) {
        self.last_publish = Some(Instant::now());
        let text: Arc<str> = to_json(&ViewMessage::Snapshot(Box::new(snapshot))).into();
        let mut l = lock(&self.hub.latest);
        l.snapshot = Some(text);
        l.seq += 1;
        drop(l);
        self.hub.changed.notify_all();
    }

    /// What the browsers asked for since the last call (replay's controls).
    pub fn commands(&self) -> Vec<ViewCommand> {
        std::mem::take(&mut *lock(&self.hub.commands))
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A browser thread that panicked leaves plain data behind: still usable.
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn to_json(msg: &ViewMessage) -> String {
    serde_json::to_string(msg).unwrap_or_default()
}

fn accept(listener: TcpListener, hub: Arc<Hub>) {
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        if hub.connections.load(Ordering::Relaxed) >= MAX_CONNECTIONS {
            tracing::debug!("view: {MAX_CONNECTIONS} connections already; one more closed");
            continue;
        }
        hub.connections.fetch_add(1, Ordering::Relaxed);
        let h = hub.clone();
        let spawned = std::thread::Builder::new().name("view-client".into()).spawn(move || {
            if let Err(e) = client(stream, &h) {
                tracing::debug!("view: a browser left: {e}");
            }
            h.connections.fetch_sub(1, Ordering::Relaxed);
        });
        if spawned.is_err() {
            hub.connections.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

/// The head of the request, read without taking it off the socket (the websocket handshake reads
/// it again).
fn peek_head(stream: &TcpStream) -> std::io::Result<String> {
    let mut buf = vec![0u8; 8192];
    let deadline = Instant::now() + READ_TIMEOUT;
    loop {
        let n = stream.peek(&mut buf)?;
        let text = String::from_utf8_lossy(&buf[..n]);
        if text.contains("\r\n\r\n") || n == buf.len() {
            return Ok(text.into_owned());
        }
        if n == 0 || Instant::now() > deadline {
            return Err(std::io::Error::new(std::io::ErrorKind::UnexpectedEof, "incomplete request"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn client(mut stream: TcpStream, hub: &Hub) -> anyhow::Result<()> {
    stream.set_read_timeout(Some(READ_TIMEOUT))?;
    stream.set_write_timeout(Some(WRITE_TIMEOUT))?;
    let head = peek_head(&stream)?;
    let first = head.lines().next().unwrap_or_default().to_string();
    let path = first.split_whitespace().nth(1).unwrap_or("/");
    if head.to_ascii_lowercase().contains("upgrade: websocket") {
        let ws = tungstenite::accept(stream)?;
        hub.clients.fetch_add(1, Ordering::Relaxed);
        let r = websocket(ws, hub);
        hub.clients.fetch_sub(1, Ordering::Relaxed);
        return r;
    }
    // Take the head off the socket, then answer.
    let mut sink = vec![0u8; head.len()];
    stream.read_exact(&mut sink)?;
    let (status, kind, body) = match path {
        "/" | "/index.html" => ("200 OK", "text/html; charset=utf-8", PAGE),
        _ => ("404 Not Found", "text/plain", "not found\n"),
    };
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )?;
    stream.flush()?;
    Ok(())
}

fn websocket(mut ws: WebSocket<TcpStream>, hub: &Hub) -> anyhow::Result<()> {
    // Short reads: the loop alternates between sending the newest snapshot and taking commands.
    ws.get_mut().set_read_timeout(Some(Duration::from_millis(20)))?;
    let mut sent_map = None::<Arc<str>>;
    let mut seq = 0;
    loop {
        let (map, snapshot) = {
            let mut l = lock(&hub.latest);
            if l.seq == seq {
                l = hub.changed.wait_timeout(l, SEND_EVERY).unwrap_or_else(PoisonError::into_inner).0;
            }
            let fresh = (l.seq != seq).then(|| l.snapshot.clone()).flatten();
            seq = l.seq;
            (l.map.clone(), fresh)
        };
        if let Some(map) = map
            && sent_map.as_ref().is_none_or(|m| !Arc::ptr_eq(m, &map))
        {
            ws.send(Message::text(map.to_string()))?;
            sent_map = Some(map);
        }
        if let Some(s) = snapshot {
            ws.send(Message::text(s.to_string()))?;
        }
        match ws.read() {
            Ok(Message::Text(text)) => match serde_json::from_str::<ViewCommand>(text.as_str()) {
                Ok(cmd) => lock(&hub.commands).push(cmd),
                Err(e) => tracing::debug!("view: a browser sent what is no command ({e}): {}", text.as_str()),
            },
            Ok(Message::Close(_)) => return Ok(()),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(e) => return Err(e.into()),
        }
    }
}
