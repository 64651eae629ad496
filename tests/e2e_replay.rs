//! `swarm replay RUN_DIR --live ADDR`: a recorded run served to a Foxglove WebSocket client,
//! every pose of a vehicle in simulated-time order; every recorded channel advertised (those
//! without messages too) and every message valid by Foxglove's own packages; and a clear error
//! for a directory without a recording.

mod common;

use std::net::TcpListener;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{FOUR, OutDir, swarm_run};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;

/// `swarm replay DIR --live ADDR --speed SPEED` on a free port; the process and the address.
fn start_replay(dir: &std::path::Path, speed: &str) -> (std::process::Child, String) {
    let address = {
        let l = TcpListener::bind("127.0.0.1:0").expect("a free port");
        l.local_addr().expect("address").to_string()
    };
    let replay = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["replay"])
        .arg(dir)
        .args(["--live", &address, "--speed", speed])
        .stdout(Stdio::null())
        .spawn()
        .expect("swarm replay");
    (replay, address)
}

#[test]
fn a_recorded_run_replays_to_a_foxglove_client() {
    let out = OutDir::new("replay");
    let r = swarm_run(FOUR, &out.0, &[]);
    assert_eq!(r.status.code(), Some(0));
    let (mut replay, address) = start_replay(&out.0, "20");
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut socket = loop {
        let mut request = format!("ws://{address}").into_client_request().expect("request");
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.websocket.v1".parse().expect("header"),
        );
        match tungstenite::connect(request) {
            Ok((s, _)) => break s,
            Err(_) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(100)),
            Err(e) => panic!("no replay server: {e}"),
        }
    };
    let mut pose_channel = None;
    while pose_channel.is_none() {
        if let Message::Text(t) = socket.read().expect("a message") {
            let v: serde_json::Value = serde_json::from_str(&t).expect("JSON");
            if v["op"] == "advertise" {
                pose_channel = v["channels"]
                    .as_array()
                    .expect("channels")
                    .iter()
                    .find(|c| c["topic"] == "/uav/0/pose")
                    .map(|c| c["id"].clone());
            }
        }
    }
    let subscribe =
        serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": pose_channel}]});
    socket
        .send(Message::text(subscribe.to_string()))
        .expect("subscribe");
    let mut times = Vec::new();
    while let Ok(m) = socket.read() {
        match m {
            Message::Binary(b) => times.push(u64::from_le_bytes(b[5..13].try_into().expect("8 bytes"))),
            Message::Close(_) => break,
            _ => {}
        }
    }
    let status = replay.wait().expect("replay ends");
    assert_eq!(status.code(), Some(0));
    assert!(times.len() > 100, "{} poses", times.len());
    assert!(
        times.windows(2).all(|w| w[0] < w[1]),
        "poses in simulated-time order"
    );
    let flight = std::fs::read_to_string(out.0.join("flight.csv")).expect("flight.csv");
    let rows = flight
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(1) == Some("0"))
        .count();
    assert!(times.len() <= rows, "{} poses against {rows} rows", times.len());
}

#[test]
fn a_replay_advertises_every_recorded_channel_and_validates_with_foxglove() {
    let out = OutDir::new("replay-foxglove");
    let r = swarm_run(FOUR, &out.0, &[]);
    assert_eq!(r.status.code(), Some(0));
    let bytes = std::fs::read(out.0.join("flight.mcap")).expect("flight.mcap");
    let summary = mcap::Summary::read(&bytes).expect("MCAP").expect("a summary");
    let mut recorded: Vec<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
    recorded.sort();
    assert!(recorded.iter().any(|t| t == "/scene/obstacles"), "{recorded:?}");
    let (mut replay, address) = start_replay(&out.0, "2");
    let check = common::foxglove_check(&["ws", &format!("ws://{address}"), "--seconds", "2"]);
    let _ = replay.kill();
    let _ = replay.wait();
    assert_eq!(check["exit"], 0, "{check}");
    // Every channel the live run advertised (the recording's), those without messages too.
    let advertised: Vec<String> = serde_json::from_value(check["topics"].clone()).expect("topics");
    assert_eq!(advertised, recorded);
    assert!(
        check["messages"].as_u64() > Some(100),
        "messages were checked: {check}"
    );
    assert_eq!(check["close_code"], 1000, "{check}");
}

#[test]
fn a_directory_without_a_recording_is_one_line_and_exit_2() {
    let out = OutDir::new("replay-empty");
    std::fs::create_dir_all(&out.0).expect("dir");
    let r = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["replay"])
        .arg(&out.0)
        .output()
        .expect("swarm replay");
    assert_eq!(r.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("flight.mcap"), "{stderr}");
}
