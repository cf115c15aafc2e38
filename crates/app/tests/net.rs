//! Zenoh through the boundary: flags become settings, and a real router and client on 127.0.0.1
//! carry a forwarded subscription, a blocking publisher and a liveliness token.

use std::time::Duration;

use app::net::{self, Mode, ZenohArgs};
use tokio::sync::mpsc;
use zenoh::sample::SampleKind;

fn args(listen: &[String], connect: &[String]) -> ZenohArgs {
    ZenohArgs {
        mode: None,
        connect: connect.to_vec(),
        listen: listen.to_vec(),
        no_multicast_scouting: true,
        zenoh_config: None,
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

#[test]
fn flags_become_zenoh_settings() {
    let a = ZenohArgs { mode: Some(Mode::Peer), ..args(&["tcp/127.0.0.1:1".into()], &["tcp/10.0.0.1:7447".into()]) };
    let c = a.config(Mode::Router).unwrap();
    assert_eq!(c.get_json("mode").unwrap(), r#""peer""#);
    assert_eq!(c.get_json("connect/endpoints").unwrap(), r#"["tcp/10.0.0.1:7447"]"#);
    assert_eq!(c.get_json("listen/endpoints").unwrap(), r#"["tcp/127.0.0.1:1"]"#);
    assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
    assert_eq!(args(&[], &[]).config(Mode::Client).unwrap().get_json("mode").unwrap(), r#""client""#);
    let missing = ZenohArgs { zenoh_config: Some("no/such/zenoh.json5".into()), ..args(&[], &[]) };
    let e = format!("{:#}", missing.config(Mode::Client).unwrap_err());
    assert!(e.contains("-c no/such/zenoh.json5"), "{e}");
    let bad = ZenohArgs { connect: vec!["not an endpoint".into()], ..args(&[], &[]) };
    assert!(bad.config(Mode::Client).is_err());
}

#[test]
fn a_router_and_a_client_exchange_through_the_helpers() {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    rt.block_on(async {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let router = args(std::slice::from_ref(&endpoint), &[]).open(Mode::Router).await.unwrap();
        let client = args(&[], std::slice::from_ref(&endpoint))
            .open_retrying(Mode::Client, Duration::from_secs(10), Duration::from_millis(50), 1)
            .await
            .unwrap();
        let (tx, mut rx) = mpsc::unbounded_channel::<(String, Vec<u8>)>();
        let _sub = net::forward(&router, "test/data/*".to_string(), &tx, |s| {
            (s.key_expr().to_string(), s.payload().to_bytes().into_owned())
        })
        .await
        .unwrap();
        let (ltx, mut lrx) = mpsc::unbounded_channel::<bool>();
        let _alive =
            net::forward_liveliness(&router, "test/alive/*".to_string(), &ltx, |s| s.kind() == SampleKind::Put)
                .await
                .unwrap();
        let token = net::token(&client, "test/alive/1".to_string()).await.unwrap();
        let within = Duration::from_secs(10);
        assert!(tokio::time::timeout(within, lrx.recv()).await.unwrap().unwrap(), "the token appears");
        let publisher = net::publisher(&client, "test/data/7".to_string()).await.unwrap();
        // The subscription may take a moment to reach the client: repeat until one arrives.
        let got = loop {
            net::put(&publisher, b"hello".to_vec()).await.unwrap();
            match tokio::time::timeout(Duration::from_millis(200), rx.recv()).await {
                Ok(Some(x)) => break x,
                Ok(None) => panic!("channel closed"),
                Err(_) => {}
            }
        };
        assert_eq!(got, ("test/data/7".to_string(), b"hello".to_vec()));
        drop(token);
        assert!(!tokio::time::timeout(within, lrx.recv()).await.unwrap().unwrap(), "the token vanishes");
        let _ = client.close().await;
        let _ = router.close().await;
    });
}

#[test]
fn a_client_started_before_its_router_connects_once_it_listens() {
    // The agents' start: the client knocks (with growing, jittered waits) until the router is up.
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    rt.block_on(async {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let client_args = args(&[], std::slice::from_ref(&endpoint));
        let client = tokio::spawn(async move {
            client_args.open_retrying(Mode::Client, Duration::from_secs(20), Duration::from_millis(20), 7).await
        });
        tokio::time::sleep(Duration::from_millis(600)).await;
        assert!(!client.is_finished(), "no router yet: still knocking");
        let _router = args(std::slice::from_ref(&endpoint), &[]).open(Mode::Router).await.unwrap();
        let session = tokio::time::timeout(Duration::from_secs(15), client).await.expect("connected in time");
        session.unwrap().expect("a session once the router listens");
    });
}
