//! The view's server over real sockets: the page, the map then snapshots on the websocket,
//! commands back; a browser that stops reading is dropped and never holds the run up.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use app::view::View;
use results::scene::{Frame, Scene, SceneMap, ViewCommand, ViewMessage};
use tungstenite::Message;

fn map() -> SceneMap {
    SceneMap {
        mission: "m".into(),
        r_safe: 1.5,
        r_collision: 1.0,
        r_comm: 40.0,
        buildings: vec![],
        uavs: vec![],
        end: 10.0,
    }
}

fn snapshot(t: f64) -> results::scene::Snapshot {
    let mut scene = Scene::new();
    scene.push(Frame {
        t,
        uavs: vec![],
        bodies: vec![],
        plans: vec![],
        links: None,
        conflicts: vec![],
        collisions: vec![],
        events: vec![],
    });
    scene.snapshot(None, None).unwrap()
}

fn get(addr: &str, path: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    text
}

fn until(limit: Duration, what: &str, mut ok: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !ok() {
        assert!(t0.elapsed() < limit, "{what} within {limit:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn the_page_then_the_map_and_snapshots_then_commands_back() {
    let mut view = View::serve("127.0.0.1:0").unwrap();
    let addr = view.url().trim_start_matches("http://").trim_end_matches('/').to_string();
    let page = get(&addr, "/");
    assert!(page.starts_with("HTTP/1.1 200 OK") && page.contains("<canvas id=\"top\""), "{page}");
    assert!(!page.contains("http://") && !page.contains("https://"), "no external assets");
    assert!(get(&addr, "/nothing").starts_with("HTTP/1.1 404"));

    view.publish_map(&map());
    let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/ws")).unwrap();
    until(Duration::from_secs(10), "the browser counted", || view.clients() == 1);
    assert!(view.wants());
    view.publish(snapshot(1.5));
    let mut read = || -> ViewMessage {
        match ws.read().unwrap() {
            Message::Text(t) => serde_json::from_str(t.as_str()).unwrap(),
            other => panic!("{other:?}"),
        }
    };
    assert_eq!(read(), ViewMessage::Map(map()));
    match read() {
        ViewMessage::Snapshot(s) => assert_eq!(s.frame.t, 1.5),
        other => panic!("{other:?}"),
    }
    ws.send(Message::text(r#"{"command":"seek","t":4.0}"#)).unwrap();
    ws.send(Message::text("garbage")).unwrap();
    ws.send(Message::text(r#"{"command":"pause"}"#)).unwrap();
    let mut got = Vec::new();
    until(Duration::from_secs(10), "the commands", || {
        got.extend(view.commands());
        got.len() >= 2
    });
    assert_eq!(got, vec![ViewCommand::Seek { t: 4.0 }, ViewCommand::Pause], "garbage is skipped");
    drop(ws);
    until(Duration::from_secs(10), "the browser gone", || view.clients() == 0);
    assert!(!view.wants(), "nobody watches: no snapshot is built");
}

#[test]
fn a_browser_that_stops_reading_is_dropped_and_publishing_never_waits() {
    let mut view = View::serve("127.0.0.1:0").unwrap();
    let addr = view.url().trim_start_matches("http://").trim_end_matches('/').to_string();
    view.publish_map(&map());
    // Handshake, then never read again.
    let (_stalled, _) = tungstenite::connect(format!("ws://{addr}/ws")).unwrap();
    until(Duration::from_secs(10), "the browser counted", || view.clients() == 1);
    // Snapshots of ~1 MB each: the socket's buffers fill within a few.
    let mut big = snapshot(0.0);
    big.trails = (0..20_000).map(|uav| results::scene::Trail { uav, points: vec![[1.25, 2.5, -3.75]; 4] }).collect();
    let t0 = Instant::now();
    let mut k = 0;
    while view.clients() == 1 {
        big.frame.t = k as f64;
        let before = Instant::now();
        view.publish(big.clone());
        assert!(before.elapsed() < Duration::from_millis(500), "publishing never waits for a browser");
        k += 1;
        assert!(t0.elapsed() < Duration::from_secs(60), "the stalled browser was not dropped");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_flood_of_idle_connections_is_bounded_and_the_page_comes_back() {
    let view = View::serve("127.0.0.1:0").unwrap();
    let addr = view.url().trim_start_matches("http://").trim_end_matches('/').to_string();
    let idle: Vec<TcpStream> =
        (0..app::view::MAX_CONNECTIONS + 8).map(|_| TcpStream::connect(&addr).unwrap()).collect();
    // Each idle connection gives up on its request within the read timeout; then the page is served.
    let t0 = Instant::now();
    loop {
        let mut s = TcpStream::connect(&addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let _ = write!(s, "GET / HTTP/1.1\r\nHost: {addr}\r\n\r\n");
        let mut text = String::new();
        let _ = s.read_to_string(&mut text);
        if text.starts_with("HTTP/1.1 200 OK") {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "the page did not come back");
        std::thread::sleep(Duration::from_millis(200));
    }
    drop(idle);
}
