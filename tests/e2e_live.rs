//! `swarm run --live`: a WebSocket client speaking the Foxglove WebSocket protocol connects while
//! the default mission flies, is advertised the channels, subscribes to every vehicle's pose,
//! receives poses of all 16 vehicles and disconnects mid-run; a second viewer, Foxglove's own
//! packages with the standard WebSocket client, validates every message it gets and has its
//! close(1000) answered with 1000; the run completes, and its flight log is the same bytes as a
//! run without `--live`.

mod common;

use std::collections::BTreeMap;
use std::net::TcpListener;
use std::time::{Duration, Instant};

use common::{LiveRun, OutDir, swarm_run};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;

const DEFAULT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../config/scenarios/fort_benning.toml"
);

/// A port nobody listens on now.
fn free_address() -> String {
    let l = TcpListener::bind("127.0.0.1:0").expect("a free port");
    l.local_addr().expect("address").to_string()
}

type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>;

/// Connects to `address` with Foxglove's subprotocol, retrying while the world starts.
fn connect(address: &str, limit: Duration) -> Socket {
    let deadline = Instant::now() + limit;
    loop {
        let mut request = format!("ws://{address}")
            .into_client_request()
            .expect("a request");
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.websocket.v1".parse().expect("header"),
        );
        match tungstenite::connect(request) {
            Ok((socket, response)) => {
                let protocol = response
                    .headers()
                    .get("Sec-WebSocket-Protocol")
                    .map(|v| v.to_str().ok());
                assert_eq!(protocol, Some(Some("foxglove.websocket.v1")));
                return socket;
            }
            Err(e) if Instant::now() < deadline => {
                let _ = e;
                std::thread::sleep(Duration::from_millis(100));
            }
            Err(e) => panic!("no live view on {address}: {e}"),
        }
    }
}

fn text(socket: &mut Socket) -> serde_json::Value {
    loop {
        match socket.read().expect("a message") {
            Message::Text(t) => return serde_json::from_str(&t).expect("JSON"),
            Message::Ping(_) | Message::Pong(_) => {}
            other => panic!("expected text, got {other:?}"),
        }
    }
}

#[test]
fn a_foxglove_client_gets_every_pose_and_leaving_mid_run_changes_nothing() {
    let address = free_address();
    let out = OutDir::new("live");
    common::foxglove_packages();
    let mut run = LiveRun::start_with(DEFAULT, &out.0, &["--live", &address, "--speed", "4"]);
    // A second viewer with Foxglove's packages and the standard WebSocket client: subscribes to
    // everything, validates what it gets, then closes with 1000.
    let url = format!("ws://{address}");
    let foxglove = std::thread::spawn(move || {
        common::foxglove_check(&["ws", &url, "--seconds", "4", "--connect-s", "30"])
    });
    let mut socket = connect(&address, Duration::from_secs(30));
    let info = text(&mut socket);
    assert_eq!(info["op"], "serverInfo");
    let advertise = text(&mut socket);
    assert_eq!(advertise["op"], "advertise");
    let channels = advertise["channels"].as_array().expect("channels");
    // Subscribe to every pose channel: subscription id = vehicle id.
    let mut subscriptions = Vec::new();
    for c in channels {
        assert_eq!(c["encoding"], "json");
        let topic = c["topic"].as_str().expect("topic");
        if let Some(id) = topic.strip_prefix("/uav/").and_then(|t| t.strip_suffix("/pose")) {
            assert_eq!(c["schemaName"], "foxglove.PoseInFrame");
            subscriptions
                .push(serde_json::json!({"id": id.parse::<u32>().expect("id"), "channelId": c["id"]}));
        }
    }
    assert_eq!(subscriptions.len(), 16);
    let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
    socket
        .send(Message::text(subscribe.to_string()))
        .expect("subscribe");
    let mut seen: BTreeMap<u32, u64> = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    while seen.len() < 16 && Instant::now() < deadline {
        if let Message::Binary(bytes) = socket.read().expect("a message") {
            assert_eq!(bytes[0], 1, "a message data frame");
            let subscription = u32::from_le_bytes(bytes[1..5].try_into().expect("4 bytes"));
            let time_ns = u64::from_le_bytes(bytes[5..13].try_into().expect("8 bytes"));
            let pose: serde_json::Value = serde_json::from_slice(&bytes[13..]).expect("a JSON pose");
            assert!(pose["pose"]["position"]["x"].is_number());
            *seen.entry(subscription).or_default() = time_ns;
        }
    }
    assert_eq!(seen.len(), 16, "poses of every vehicle: {seen:?}");
    assert!(
        run.child.try_wait().expect("status").is_none(),
        "disconnecting mid-run"
    );
    drop(socket);
    let check = foxglove.join().expect("the Foxglove viewer");
    assert_eq!(check["exit"], 0, "{check}");
    assert_eq!(check["channels"], 55, "{check}");
    assert!(check["messages"].as_u64() > Some(1000), "{check}");
    assert_eq!(check["server_closed_first"], false, "{check}");
    assert_eq!(
        check["close_code"], 1000,
        "our close(1000) is answered in kind: {check}"
    );
    assert_eq!(run.wait(Duration::from_secs(120)), Some(0), "the run completes");

    // A replay of this run advertises what the live run did, channel for channel.
    let replay_address = free_address();
    let mut replay = std::process::Command::new(env!("CARGO_BIN_EXE_swarm"))
        .arg("replay")
        .arg(&out.0)
        .args(["--live", &replay_address, "--speed", "20"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("swarm replay");
    let replayed = common::foxglove_check(&["ws", &format!("ws://{replay_address}"), "--seconds", "1"]);
    let _ = replay.kill();
    let _ = replay.wait();
    assert_eq!(replayed["exit"], 0, "{replayed}");
    assert_eq!(
        replayed["topics"], check["topics"],
        "live and replay advertise the same channels"
    );

    let plain = OutDir::new("live-plain");
    let r = swarm_run(DEFAULT, &plain.0, &[]);
    assert_eq!(r.status.code(), Some(0));
    let flight = |dir: &std::path::Path| std::fs::read(dir.join("flight.csv")).expect("flight.csv");
    assert!(flight(&out.0) == flight(&plain.0), "--live changed the flight");
}

#[test]
fn live_without_the_recording_is_refused_in_one_line() {
    let out = OutDir::new("live-no-mcap");
    let r = swarm_run(common::FOUR, &out.0, &["--live", "127.0.0.1:1", "--no-mcap"]);
    assert_eq!(r.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        stderr.contains("--no-mcap") && stderr.contains("--live"),
        "{stderr}"
    );
}
