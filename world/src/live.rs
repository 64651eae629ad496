//! `swarm run --live`: a Foxglove WebSocket server (protocol `foxglove.websocket.v1`) in the
//! world process, streaming the recording's channels while the swarm flies (docs/VIEWING.md).
//!
//! The world never waits for a viewer: each client has its own thread and a bounded queue, and
//! a message that finds a client's queue full is dropped for that client and counted. The
//! scene channels (map, bodies) are latched: a client subscribing late gets their last message.

use std::collections::BTreeMap;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use serde_json::json;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::protocol::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket};

/// The WebSocket subprotocol Foxglove speaks.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// Messages a client may have waiting before the newest are dropped for it.
pub const CLIENT_QUEUE: usize = 4096;

/// One channel the server advertises.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveChannel {
    /// Channel id (the recording's).
    pub id: u32,
    /// Topic.
    pub topic: String,
    /// Schema name (`foxglove.PoseInFrame`, …).
    pub schema_name: String,
    /// JSON Schema text.
    pub schema: String,
    /// Whether a late subscriber gets the channel's last message.
    pub latched: bool,
}

/// One message for the clients.
#[derive(Debug, Clone)]
struct Outgoing {
    channel: u32,
    time_ns: u64,
    payload: Arc<[u8]>,
}

/// Subscription id by channel id, of one viewer.
type Subscriptions = Arc<Mutex<BTreeMap<u32, u32>>>;

/// One connected viewer as the world sees it: its queue and what it subscribed to.
struct Client {
    tx: SyncSender<Outgoing>,
    subscribed: Subscriptions,
}

/// State shared by the world and the client threads.
#[derive(Default)]
struct Shared {
    clients: Mutex<Vec<Client>>,
    latched: Mutex<BTreeMap<u32, Outgoing>>,
    dropped: AtomicU64,
    viewers: AtomicU64,
    stop: AtomicBool,
}

/// The running server.
pub struct LiveServer {
    address: SocketAddr,
    channels: Arc<Vec<LiveChannel>>,
    shared: Arc<Shared>,
    accept: Option<JoinHandle<()>>,
}

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
#[error("--live {address}: {source}")]
pub struct LiveError {
    /// The address asked for.
    pub address: String,
    /// The operating system's reason.
    pub source: std::io::Error,
}

impl LiveServer {
    /// Listens on `address` and serves `channels` to every client that connects.
    pub fn start(address: &str, channels: Vec<LiveChannel>) -> Result<LiveServer, LiveError> {
        let err = |source| LiveError {
            address: address.to_string(),
            source,
        };
        let listener = TcpListener::bind(address).map_err(err)?;
        listener.set_nonblocking(true).map_err(err)?;
        let bound = listener.local_addr().map_err(err)?;
        let shared = Arc::new(Shared::default());
        let channels = Arc::new(channels);
        let accept = {
            let (shared, channels) = (shared.clone(), channels.clone());
            std::thread::Builder::new()
                .name("live-accept".into())
                .spawn(move || accept_loop(listener, &shared, &channels))
                .map_err(err)?
        };
        Ok(LiveServer {
            address: bound,
            channels,
            shared,
            accept: Some(accept),
        })
    }

    /// The address it listens on.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Messages dropped for clients whose queue was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Viewers that connected so far.
    pub fn viewers(&self) -> u64 {
        self.shared.viewers.load(Ordering::Relaxed)
    }

    /// Offers a message of `channel` at `time_ns` to every client subscribed to it; never
    /// blocks on one. A client that has gone is forgotten.
    pub fn publish(&self, channel: u32, time_ns: u64, payload: &[u8]) {
        let latched = self.channels.iter().any(|c| c.id == channel && c.latched);
        let mut clients = self.shared.clients.lock().unwrap_or_else(|e| e.into_inner());
        let wants = |c: &Client| {
            c.subscribed
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .contains_key(&channel)
        };
        if !latched && !clients.iter().any(wants) {
            return;
        }
        let message = Outgoing {
            channel,
            time_ns,
            payload: payload.into(),
        };
        clients.retain(|c| {
            if !wants(c) {
                // Its thread holds the other reference while it serves; alone, it has gone.
                return Arc::strong_count(&c.subscribed) > 1;
            }
            match c.tx.try_send(message.clone()) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    self.shared.dropped.fetch_add(1, Ordering::Relaxed);
                    true
                }
                Err(TrySendError::Disconnected(_)) => false,
            }
        });
        drop(clients);
        if latched {
            let mut last = self.shared.latched.lock().unwrap_or_else(|e| e.into_inner());
            last.insert(channel, message);
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        self.shared
            .clients
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clear();
        if let Some(t) = self.accept.take() {
            let _ = t.join();
        }
    }
}

fn accept_loop(listener: TcpListener, shared: &Arc<Shared>, channels: &Arc<Vec<LiveChannel>>) {
    let mut threads = Vec::new();
    while !shared.stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                let (tx, rx) = sync_channel(CLIENT_QUEUE);
                let subscribed = Subscriptions::default();
                shared.viewers.fetch_add(1, Ordering::Relaxed);
                shared
                    .clients
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push(Client {
                        tx,
                        subscribed: subscribed.clone(),
                    });
                let (shared, channels) = (shared.clone(), channels.clone());
                if let Ok(t) = std::thread::Builder::new()
                    .name("live-client".into())
                    .spawn(move || serve_client(stream, rx, &subscribed, &shared, &channels))
                {
                    threads.push(t);
                }
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(20)),
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
    for t in threads {
        let _ = t.join();
    }
}

/// Accepts the WebSocket handshake with Foxglove's subprotocol.
fn handshake(stream: TcpStream) -> Option<WebSocket<TcpStream>> {
    stream.set_nonblocking(false).ok()?;
    let offer = |request: &Request, mut response: Response| -> Result<Response, ErrorResponse> {
        let asked = request
            .headers()
            .get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.split(',').any(|p| p.trim() == SUBPROTOCOL));
        if asked && let Ok(value) = SUBPROTOCOL.parse() {
            response.headers_mut().insert("Sec-WebSocket-Protocol", value);
        }
        Ok(response)
    };
    tungstenite::accept_hdr(stream, offer).ok()
}

fn serve_client(
    stream: TcpStream,
    rx: Receiver<Outgoing>,
    subscribed: &Subscriptions,
    shared: &Shared,
    channels: &[LiveChannel],
) {
    let Some(mut ws) = handshake(stream) else { return };
    let info = json!({"op": "serverInfo", "name": "urban-swarm", "capabilities": [],
        "supportedEncodings": ["json"], "metadata": {}});
    let advertise: Vec<_> = channels
        .iter()
        .map(|c| {
            json!({"id": c.id, "topic": c.topic, "encoding": "json", "schemaName": c.schema_name,
            "schema": c.schema, "schemaEncoding": "jsonschema"})
        })
        .collect();
    let advertise = json!({"op": "advertise", "channels": advertise});
    if ws.send(Message::text(info.to_string())).is_err()
        || ws.send(Message::text(advertise.to_string())).is_err()
    {
        return;
    }
    // Short reads, so the thread also drains its queue; writes block only this client.
    let _ = ws.get_ref().set_read_timeout(Some(Duration::from_millis(2)));
    while !shared.stop.load(Ordering::Relaxed) {
        match ws.read() {
            Ok(Message::Text(text)) => {
                let added = on_request(&text, &mut subscribed.lock().unwrap_or_else(|e| e.into_inner()));
                for (channel, subscription) in added {
                    let latched = shared
                        .latched
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get(&channel)
                        .cloned();
                    if let Some(m) = latched
                        && ws.send(frame(subscription, &m)).is_err()
                    {
                        return;
                    }
                }
            }
            Ok(Message::Close(_)) => {
                finish_closing(&mut ws);
                return;
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(_) => return,
        }
        loop {
            match rx.recv_timeout(Duration::from_millis(5)) {
                Ok(m) => {
                    // Unsubscribed since it was queued: the map decides at sending time too.
                    let subscription = subscribed
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get(&m.channel)
                        .copied();
                    if let Some(subscription) = subscription
                        && ws.send(frame(subscription, &m)).is_err()
                    {
                        return;
                    }
                }
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => {
                    close(&mut ws);
                    return;
                }
            }
        }
    }
    close(&mut ws);
}

/// Starts the closing handshake with a normal closure (1000) and completes it.
fn close(ws: &mut WebSocket<TcpStream>) {
    let frame = CloseFrame {
        code: CloseCode::Normal,
        reason: "the run ended".into(),
    };
    let _ = ws.close(Some(frame));
    finish_closing(ws);
}

/// Completes a closing handshake (RFC 6455 §5.5.1): on a client's Close, tungstenite has queued
/// the echo, which the flush sends; then reads until it reports the connection closed, so that
/// a client gets its close code back rather than a dropped connection (1006).
fn finish_closing(ws: &mut WebSocket<TcpStream>) {
    let _ = ws.flush();
    // Bounded: a client that never answers our Close is dropped after about a second.
    for _ in 0..500 {
        match ws.read() {
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(_) => return,
        }
    }
}

/// Applies a client's `subscribe` or `unsubscribe`; returns the new (channel, subscription)
/// pairs, for the latched messages to send.
fn on_request(text: &str, subscribed: &mut BTreeMap<u32, u32>) -> Vec<(u32, u32)> {
    let Ok(request) = serde_json::from_str::<serde_json::Value>(text) else {
        return Vec::new();
    };
    let mut added = Vec::new();
    match request["op"].as_str() {
        Some("subscribe") => {
            for s in request["subscriptions"].as_array().into_iter().flatten() {
                if let (Some(id), Some(channel)) = (s["id"].as_u64(), s["channelId"].as_u64()) {
                    subscribed.insert(channel as u32, id as u32);
                    added.push((channel as u32, id as u32));
                }
            }
        }
        Some("unsubscribe") => {
            for id in request["subscriptionIds"].as_array().into_iter().flatten() {
                subscribed.retain(|_, s| Some(u64::from(*s)) != id.as_u64());
            }
        }
        _ => {}
    }
    added
}

/// A binary message frame: opcode 1, subscription id, timestamp, payload.
fn frame(subscription: u32, m: &Outgoing) -> Message {
    let mut bytes = Vec::with_capacity(13 + m.payload.len());
    bytes.push(1);
    bytes.extend_from_slice(&subscription.to_le_bytes());
    bytes.extend_from_slice(&m.time_ns.to_le_bytes());
    bytes.extend_from_slice(&m.payload);
    Message::binary(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscribe_and_unsubscribe_requests_track_the_subscriptions() {
        let mut subs = BTreeMap::new();
        let added = on_request(
            r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":3},{"id":8,"channelId":4}]}"#,
            &mut subs,
        );
        assert_eq!(added, vec![(3, 7), (4, 8)]);
        on_request(r#"{"op":"unsubscribe","subscriptionIds":[7]}"#, &mut subs);
        assert_eq!(subs.into_iter().collect::<Vec<_>>(), vec![(4, 8)]);
        assert!(on_request("not json", &mut BTreeMap::new()).is_empty());
    }

    #[test]
    fn a_frame_is_opcode_subscription_time_payload() {
        let m = Outgoing {
            channel: 2,
            time_ns: 5,
            payload: Arc::from(&b"{}"[..]),
        };
        let Message::Binary(bytes) = frame(9, &m) else {
            panic!("binary")
        };
        assert_eq!(&bytes[..], &[1, 9, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0, b'{', b'}']);
    }

    #[test]
    fn an_address_in_use_is_a_clear_error() {
        let first = LiveServer::start("127.0.0.1:0", Vec::new()).expect("a free port");
        let taken = first.address().to_string();
        let e = LiveServer::start(&taken, Vec::new()).err().expect("in use");
        assert!(e.to_string().starts_with(&format!("--live {taken}: ")), "{e}");
    }

    /// Connects a standard client (tungstenite's) to `server` and reads the two greetings.
    fn viewer(server: &LiveServer) -> WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>> {
        use tungstenite::client::IntoClientRequest;
        let mut request = format!("ws://{}", server.address())
            .into_client_request()
            .expect("a request");
        request
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", SUBPROTOCOL.parse().expect("header"));
        let (mut ws, _) = tungstenite::connect(request).expect("the server accepts");
        for op in ["serverInfo", "advertise"] {
            let Message::Text(t) = ws.read().expect("a greeting") else {
                panic!("text")
            };
            assert!(t.contains(op), "{t}");
        }
        ws
    }

    #[test]
    fn a_ping_gets_its_pong_and_a_close_gets_the_same_code_back() {
        let server = LiveServer::start("127.0.0.1:0", Vec::new()).expect("a free port");
        let mut ws = viewer(&server);
        ws.send(Message::Ping(b"still there?"[..].into())).expect("ping");
        loop {
            match ws.read().expect("the pong") {
                Message::Pong(p) => {
                    assert_eq!(&p[..], b"still there?");
                    break;
                }
                other => assert!(other.is_text() || other.is_binary(), "{other:?}"),
            }
        }
        ws.close(Some(CloseFrame {
            code: CloseCode::Normal,
            reason: "done".into(),
        }))
        .expect("close");
        let echoed = loop {
            match ws.read() {
                Ok(Message::Close(frame)) => break frame,
                Ok(_) => {}
                Err(e) => panic!("the connection ended without a Close: {e}"),
            }
        };
        assert_eq!(echoed.map(|f| f.code), Some(CloseCode::Normal));
        // The handshake is complete: the library reports a clean close, not a dropped socket.
        assert!(matches!(ws.read(), Err(tungstenite::Error::ConnectionClosed)));
    }
}
