//! The live view and replay in a real browser: headless Chromium (Debian's `chromium`, which
//! `.ci/run` installs) driven over the DevTools protocol opens the page while a mission flies and
//! after it, takes screenshots, reads the page's frame counter and what it shows, seeks.
//!
//! `TAUSWARM_SCREENSHOTS=DIR` keeps the screenshots there (the README's come from this test).

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::{Guard, free_port, root, scratch};
use serde_json::{Value, json};
use tungstenite::Message;
use tungstenite::stream::MaybeTlsStream;

fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return p.into();
    }
    for p in ["/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"] {
        if Path::new(p).exists() {
            return p.into();
        }
    }
    panic!("no Chromium: install it (`apt-get install -y chromium`, as .ci/run does) or set CHROMIUM");
}

/// Waits until something listens on `port`.
fn await_port(port: u16, limit: Duration, what: &str) {
    let t0 = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(t0.elapsed() < limit, "{what} did not listen on {port} within {limit:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A page of a headless Chromium, driven over the DevTools protocol.
struct Browser {
    _chromium: Guard,
    ws: tungstenite::WebSocket<MaybeTlsStream<TcpStream>>,
    id: u64,
}

impl Browser {
    fn open(url: &str, profile: &Path) -> Browser {
        let mut child = Guard::spawn(
            Command::new(chromium())
                .args([
                    "--headless=new",
                    "--no-sandbox",
                    "--disable-gpu",
                    "--no-first-run",
                    "--remote-debugging-port=0",
                    "--window-size=1400,1000",
                ])
                .arg(format!("--user-data-dir={}", profile.display()))
                .arg(url)
                .stdout(Stdio::null())
                .stderr(Stdio::piped()),
        );
        // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/..." names the port.
        let stderr = child.0.as_mut().unwrap().stderr.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(rest) = line.split("ws://127.0.0.1:").nth(1) {
                    let _ = tx.send(rest.split('/').next().unwrap_or_default().to_string());
                }
            }
        });
        let port: u16 = rx.recv_timeout(Duration::from_secs(30)).expect("Chromium's DevTools port").parse().unwrap();
        let t0 = Instant::now();
        let page = loop {
            let list = http_get(port, "/json/list");
            let targets: Vec<Value> = serde_json::from_str(&list).unwrap_or_default();
            if let Some(t) = targets.iter().find(|t| t["type"] == "page") {
                break t["webSocketDebuggerUrl"].as_str().unwrap().to_string();
            }
            assert!(t0.elapsed() < Duration::from_secs(30), "no page target: {list}");
            std::thread::sleep(Duration::from_millis(100));
        };
        let (mut ws, _) = tungstenite::connect(page.as_str()).expect("DevTools websocket");
        // Every wait bounded: a browser that stops answering fails the test.
        if let MaybeTlsStream::Plain(s) = ws.get_mut() {
            s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        }
        Browser { _chromium: child, ws, id: 0 }
    }

    fn call(&mut self, method: &str, params: Value) -> Value {
        self.id += 1;
        let id = self.id;
        self.ws.send(Message::text(json!({"id": id, "method": method, "params": params}).to_string())).unwrap();
        loop {
            let msg = self.ws.read().expect("DevTools reply");
            if let Message::Text(t) = msg {
                let v: Value = serde_json::from_str(t.as_str()).unwrap();
                if v["id"] == id {
                    assert!(v.get("error").is_none(), "{method}: {v}");
                    return v["result"].clone();
                }
            }
        }
    }

    fn eval(&mut self, expression: &str) -> Value {
        let r = self.call("Runtime.evaluate", json!({"expression": expression, "returnByValue": true}));
        r["result"]["value"].clone()
    }

    /// What the page says it shows: `window.tauswarm` (frames taken, sim time, UAV positions).
    fn state(&mut self) -> Value {
        self.eval("window.tauswarm")
    }

    /// Waits until the page's state passes `ok`.
    fn until(&mut self, limit: Duration, what: &str, ok: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        loop {
            let s = self.state();
            if ok(&s) {
                return s;
            }
            assert!(t0.elapsed() < limit, "{what} within {limit:?}; the page shows {s}");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn screenshot(&mut self, keep: &str) -> Image {
        let r = self.call("Page.captureScreenshot", json!({"format": "png"}));
        let bytes = base64(r["data"].as_str().unwrap());
        if let Some(dir) = std::env::var_os("TAUSWARM_SCREENSHOTS") {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(Path::new(&dir).join(keep), &bytes).unwrap();
        }
        Image::decode(&bytes)
    }
}

fn http_get(port: u16, path: &str) -> String {
    let Ok(mut s) = TcpStream::connect(("127.0.0.1", port)) else { return String::new() };
    let _ = s.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = write!(s, "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n");
    // Read up to the body's announced length (the server may keep the connection open).
    let mut bytes = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        if let Some((head, body)) = text.split_once("\r\n\r\n") {
            let length = head
                .lines()
                .find_map(|l| l.to_ascii_lowercase().strip_prefix("content-length:").map(|v| v.trim().to_string()))
                .and_then(|v| v.parse::<usize>().ok());
            if length.is_some_and(|n| body.len() >= n) {
                return body.to_string();
            }
        }
        match s.read(&mut buf) {
            Ok(0) | Err(_) => return text.split_once("\r\n\r\n").map(|(_, b)| b.to_string()).unwrap_or_default(),
            Ok(n) => bytes.extend_from_slice(&buf[..n]),
        }
    }
}

fn base64(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let digits: Vec<u8> = text.bytes().filter(|&c| c != b'=').map(value).collect();
    digits
        .chunks(4)
        .flat_map(|c| {
            let n = c.iter().enumerate().fold(0u32, |n, (i, &d)| n | u32::from(d) << (18 - 6 * i));
            let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
            bytes.into_iter().take(c.len() - 1)
        })
        .collect()
}

struct Image {
    width: u32,
    height: u32,
    rgba: Vec<u8>,
}

impl Image {
    fn decode(bytes: &[u8]) -> Image {
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::ALPHA);
        let mut reader = decoder.read_info().expect("a PNG");
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).expect("a decodable PNG");
        buf.truncate(info.buffer_size());
        Image { width: info.width, height: info.height, rgba: buf }
    }

    /// How many pixels differ between two screenshots of the same size.
    fn differing(&self, other: &Image) -> usize {
        assert_eq!((self.width, self.height), (other.width, other.height));
        self.rgba.chunks(4).zip(other.rgba.chunks(4)).filter(|(a, b)| a != b).count()
    }
}

fn positions(state: &Value) -> Vec<Vec<f64>> {
    state["uavs"].as_array().unwrap().iter().map(|u| serde_json::from_value(u["p"].clone()).unwrap()).collect()
}

fn launcher() -> Command {
    Command::new(env!("CARGO_BIN_EXE_launcher"))
}

#[test]
fn the_live_view_shows_a_flying_mission_and_replay_seeks_through_it() {
    let dir = scratch("browser");
    let out = dir.join("run");
    let port = free_port();
    let crossing = root().join("configs/crossing.toml");
    // As processes, paced to the wall clock so that the page sees it fly for the mission's 22 s.
    let mut mission = Guard::spawn(
        launcher()
            .args(["--uavs", "3", "--speed", "1", "--view", &format!("127.0.0.1:{port}")])
            .arg(&crossing)
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    await_port(port, Duration::from_secs(60), "world-sim's view");
    let mut b = Browser::open(&format!("http://127.0.0.1:{port}/"), &dir.join("profile"));
    let first = b.until(Duration::from_secs(30), "a first frame", |s| s["frames"].as_u64().unwrap_or(0) > 2);
    let shot1 = b.screenshot("view-live-1.png");
    let s1 = b.state();
    std::thread::sleep(Duration::from_secs(1));
    let shot2 = b.screenshot("view-live-2.png");
    let s2 = b.state();
    assert!(shot1.width > 800 && shot1.height > 600, "{}x{}", shot1.width, shot1.height);
    let counter: u64 = b.eval("document.getElementById('frames').textContent").as_str().unwrap().parse().unwrap();
    assert!(counter >= s2["frames"].as_u64().unwrap(), "the DOM counts the frames received ({counter})");
    assert!(
        s2["frames"].as_u64() > s1["frames"].as_u64() && s1["frames"].as_u64() >= first["frames"].as_u64(),
        "frames keep coming: {s1} then {s2}"
    );
    assert!(s2["t"].as_f64().unwrap() > s1["t"].as_f64().unwrap() + 0.5, "sim time went on: {s1} then {s2}");
    let (p1, p2) = (positions(&s1), positions(&s2));
    assert_eq!(p1.len(), 3);
    let moved = p1.iter().zip(&p2).filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| (x - y).abs() > 0.2)).count();
    assert!(moved > 0, "the UAVs moved between the screenshots: {p1:?} then {p2:?}");
    assert!(shot1.differing(&shot2) > 50, "the screenshots differ where the UAVs moved");
    let status = mission.wait(Duration::from_secs(120));
    assert!(status.success(), "the mission flew safely: {status}");
    assert!(out.join("run.mcap").exists() && out.join("metrics.json").exists());

    // Replay of the same run: seek, pause, seek again.
    let port = free_port();
    let mut replay = Guard::spawn(
        launcher()
            .arg("replay")
            .arg(&out)
            .args(["--view", &format!("127.0.0.1:{port}")])
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    await_port(port, Duration::from_secs(30), "replay's view");
    b.call("Page.navigate", json!({"url": format!("http://127.0.0.1:{port}/")}));
    b.until(Duration::from_secs(30), "a first replayed frame", |s| s["frames"].as_u64().unwrap_or(0) > 0);
    b.eval("document.getElementById('play').click()");
    b.eval("tauswarmSeek(15)");
    let at15 =
        b.until(Duration::from_secs(10), "the seek to 15 s", |s| (s["t"].as_f64().unwrap_or(-1.0) - 15.0).abs() < 0.06);
    std::thread::sleep(Duration::from_millis(500));
    let still = b.state();
    assert_eq!(still["t"], at15["t"], "paused: the time stays");
    let status = b.eval("document.getElementById('status').textContent");
    assert_eq!(status, "replay (paused)");
    let shot15 = b.screenshot("view-replay.png");
    b.eval("tauswarmSeek(3)");
    let at3 = b.until(Duration::from_secs(10), "the seek back to 3 s", |s| {
        (s["t"].as_f64().unwrap_or(-1.0) - 3.0).abs() < 0.06
    });
    let shot3 = b.screenshot("view-replay-3s.png");
    assert_ne!(positions(&at3), positions(&at15), "a seek shows the UAVs where they were");
    assert!(shot3.differing(&shot15) > 50);
    // Playing again moves on from where it was.
    b.eval("document.getElementById('play').click()");
    b.until(Duration::from_secs(10), "playing on", |s| s["t"].as_f64().unwrap_or(0.0) > 3.5);
    replay.kill();
    std::fs::remove_dir_all(&dir).ok();
}
