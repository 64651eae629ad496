//! `bridge`: one radio cell bridged both ways between this host's domain and a peer's, with an
//! end-of-window fence for lockstep (docs/SCALING.md).
//!
//! Both directions run on one thread, polled in turn, as iceoryx2 ports cannot leave the
//! thread that made them:
//! - **Out.** Every state a local publisher sends on the cell goes onto the cell's Zenoh key.
//!   The bridge's own publisher on the cell is skipped (`Sample::origin`), so a state that came
//!   in from the peer never goes back out, and the Zenoh publisher reaches remote subscribers
//!   only, so the bridge never hears its own puts.
//! - **Fence out.** When the host ends window w (a `ClockTick { tick: w }` on the domain's
//!   `window-done` service), the bridge drains the cell once more (every state sent before the
//!   window ended is in its buffer by then: an iceoryx2 send is done when it returns) and puts a
//!   fence {w, states put for w} on the same key, behind them.
//! - **In.** Each state from the peer goes into the cell; each fence from the peer, once the
//!   number of states it announces has arrived, becomes a `ClockTick { tick: w }` on the
//!   domain's `peer-done` service: every state of the peer's window w is now in the cell, so
//!   the host may start window w + 1.
//! - Payloads are checked by their versioned encoding (`link_wire`); a refused one is reported
//!   on one line (the first few) and counted, and the bridge goes on.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::transport::{Pub, Sub, TransportError};
use config::wire::{ClockTick, VehicleState};
use zenoh::Wait;
use zenoh::handlers::FifoChannel;
use zenoh::qos::CongestionControl;
use zenoh::sample::Locality;

use crate::domain::{Cell, Domain, send_state};
use crate::error::BridgeError;
use crate::link_wire::{Fence, Payload, fence_encoding, read_payload, state_encoding};
use crate::state_bytes::as_bytes;
use crate::subscribe::pause;
use crate::zenoh_link::{LinkEnd, cell_key, open_session};

/// Zenoh samples held between its threads and the bridge's loop.
const CHANNEL_CAPACITY: usize = 16_384;

/// Refused payloads reported one by one; later ones are only counted.
const REPORTED_REFUSALS: u64 = 5;

/// What one `bridge` run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BridgeSummary {
    /// Local states put on the link.
    pub states_out: u64,
    /// Samples of the bridge's own publisher skipped (states from the peer, not sent back).
    pub echoes_skipped: u64,
    /// Fences put on the link.
    pub fences_out: u64,
    /// States from the peer published into the cell.
    pub states_in: u64,
    /// Fences from the peer passed on as `peer-done`.
    pub fences_in: u64,
    /// Fences from the peer that announced a different number of states than had arrived.
    pub fence_mismatches: u64,
    /// Payloads refused for their type, version or length.
    pub refused: u64,
}

/// The domain side of the bridge: the cell both ways and the two window services.
struct DomainPorts {
    cell_in: Sub<VehicleState>,
    cell_out: Pub<VehicleState>,
    window_done: Sub<ClockTick>,
    peer_done: Pub<ClockTick>,
}

/// The Zenoh side: the cell's key, both ways, remote peers only.
struct LinkPorts<'s> {
    key: String,
    out: zenoh::pubsub::Publisher<'s>,
    inbound: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
}

/// One bridge at work: its ports and what it has done.
struct Bridge<'s> {
    domain: DomainPorts,
    link: LinkPorts<'s>,
    summary: BridgeSummary,
    /// States put for the current local window.
    out_in_window: u64,
    /// States received in the peer's current window.
    in_in_window: u64,
}

/// Bridges `cell` of domain `domain` with the peer at `end` for `seconds`.
pub fn run(
    domain: &str,
    cell: Cell,
    end: LinkEnd,
    seconds: f64,
    poll_us: u64,
) -> Result<BridgeSummary, BridgeError> {
    let stop = Instant::now() + Duration::from_secs_f64(seconds);
    let domain = Domain::join(domain, "radio-bridge")?;
    let t = domain.transport();
    let ports = DomainPorts {
        cell_in: t.subscriber(&domain.radio_cell(cell))?,
        cell_out: t.publisher(&domain.radio_cell(cell))?,
        window_done: domain.window_subscriber("window-done")?,
        peer_done: domain.window_publisher("peer-done")?,
    };
    let session = open_session(&end)?;
    let mut bridge = Bridge {
        domain: ports,
        link: open_link(&session, cell)?,
        summary: BridgeSummary::default(),
        out_in_window: 0,
        in_in_window: 0,
    };
    let interrupted = stop_on_signal();
    while Instant::now() < stop && !interrupted.load(Ordering::Relaxed) {
        let busy = bridge.states_out()? | bridge.fences_out()? | bridge.link_in()?;
        if !busy {
            pause(poll_us);
        }
    }
    let summary = bridge.summary;
    drop(bridge);
    session
        .close()
        .wait()
        .map_err(|e| BridgeError::zenoh("close", e))?;
    Ok(summary)
}

/// Declares the cell's key both ways on `session`, and announces when the peer matches.
fn open_link(session: &zenoh::Session, cell: Cell) -> Result<LinkPorts<'static>, BridgeError> {
    let key = cell_key(cell);
    let out = session
        .declare_publisher(key.clone())
        .congestion_control(CongestionControl::Block)
        // The peer's bridge only: this session's own subscriber never hears what it puts.
        .allowed_destination(Locality::Remote)
        .wait()
        .map_err(|e| BridgeError::zenoh(format!("publisher on {key}"), e))?;
    let inbound = session
        .declare_subscriber(key.clone())
        .allowed_origin(Locality::Remote)
        .with(FifoChannel::new(CHANNEL_CAPACITY))
        .wait()
        .map_err(|e| BridgeError::zenoh(format!("subscriber on {key}"), e))?;
    // The script starts the hosts' steppers only after both bridges print this.
    out.matching_listener()
        .callback(|status| match status.matching() {
            true => println!("bridge: matched"),
            false => println!("bridge: unmatched"),
        })
        .background()
        .wait()
        .map_err(|e| BridgeError::zenoh("matching listener", e))?;
    Ok(LinkPorts { key, out, inbound })
}

impl Bridge<'_> {
    /// Puts every state waiting on the cell onto the link, but the bridge's own; whether any
    /// sample was waiting.
    fn states_out(&mut self) -> Result<bool, BridgeError> {
        let own = self.domain.cell_out.id();
        let mut got = false;
        while let Some(sample) = self
            .domain
            .cell_in
            .receive()
            .map_err(|e| TransportError::receive("radio state", e))?
        {
            got = true;
            if sample.origin() == own {
                self.summary.echoes_skipped += 1;
                continue;
            }
            self.put(as_bytes(sample.payload()).to_vec(), state_encoding(), "put")?;
            self.summary.states_out += 1;
            self.out_in_window += 1;
        }
        Ok(got)
    }

    /// Puts a fence behind the states of every window the host has ended; whether it had.
    fn fences_out(&mut self) -> Result<bool, BridgeError> {
        let mut got = false;
        while let Some(done) = self
            .domain
            .window_done
            .receive()
            .map_err(|e| TransportError::receive("window-done", e))?
        {
            got = true;
            // Every state of the window was sent before the host ended it: drain them first.
            self.states_out()?;
            let fence = Fence {
                window: done.payload().tick,
                states: self.out_in_window,
            };
            self.put(fence.to_bytes().to_vec(), fence_encoding(), "fence")?;
            self.summary.fences_out += 1;
            self.out_in_window = 0;
        }
        Ok(got)
    }

    /// Takes what the peer sent: states into the cell, fences on as `peer-done`, the rest
    /// refused; whether anything came.
    fn link_in(&mut self) -> Result<bool, BridgeError> {
        let mut got = false;
        while let Ok(Some(sample)) = self.link.inbound.try_recv() {
            got = true;
            let bytes = sample.payload().to_bytes();
            match read_payload(sample.encoding(), &bytes) {
                Ok(Payload::State(state)) => {
                    send_state(&self.domain.cell_out, state)?;
                    self.summary.states_in += 1;
                    self.in_in_window += 1;
                }
                Ok(Payload::Fence(fence)) => {
                    if fence.states != self.in_in_window {
                        self.summary.fence_mismatches += 1;
                        eprintln!(
                            "bridge: the peer's fence of window {} announced {} states, {} arrived",
                            fence.window, fence.states, self.in_in_window
                        );
                    }
                    send_window(&self.domain.peer_done, fence.window)?;
                    self.summary.fences_in += 1;
                    self.in_in_window = 0;
                }
                Err(refusal) => {
                    self.summary.refused += 1;
                    if self.summary.refused <= REPORTED_REFUSALS {
                        eprintln!("bridge: refused a payload on {}: {refusal}", self.link.key);
                    }
                }
            }
        }
        Ok(got)
    }

    /// Puts `bytes` with `encoding` on the link.
    fn put(&self, bytes: Vec<u8>, encoding: zenoh::bytes::Encoding, what: &str) -> Result<(), BridgeError> {
        self.link
            .out
            .put(bytes)
            .encoding(encoding)
            .wait()
            .map_err(|e| BridgeError::zenoh(format!("{what} on {}", self.link.key), e))
    }
}

/// Set by SIGINT or SIGTERM: the bridge ends its loop and still prints its summary.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn note_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::Relaxed);
}

/// Makes SIGINT and SIGTERM end the bridge's loop instead of the process, so that a script
/// stopping it still gets its counts.
fn stop_on_signal() -> &'static AtomicBool {
    let handler = note_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // Safety: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
    &INTERRUPTED
}

/// Publishes `ClockTick { tick: window }` on a window service.
pub fn send_window(publisher: &Pub<ClockTick>, window: u64) -> Result<(), TransportError> {
    publisher
        .loan_uninit()
        .map_err(|e| TransportError::send("window loan", e))?
        .write_payload(ClockTick {
            tick: window,
            until: window,
            time_s: 0.0,
            command: 0,
            reserved: 0,
        })
        .send()
        .map_err(|e| TransportError::send("window", e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link_wire::{Fence, fence_encoding, state_encoding};
    use crate::publish::blank_state;
    use crate::zenoh_link::parse_tcp_endpoint;
    use zenoh::bytes::Encoding;

    #[test]
    fn the_bridge_passes_states_and_fences_both_ways_refuses_other_versions_and_echoes_nothing() {
        let pid = std::process::id();
        let name = format!("bbt{pid}-br");
        let endpoint = parse_tcp_endpoint(&format!("tcp/127.0.0.1:{}", 40_000 + (pid + 7) % 20_000)).unwrap();
        let cell = Cell { ix: 1, iy: 2 };
        // This host: a vehicle's ports on the cell and the host's window services.
        let host = Domain::join(&name, "test-host").unwrap();
        let vehicle = host.transport().publisher(&host.radio_cell(cell)).unwrap();
        let listener = host.transport().subscriber(&host.radio_cell(cell)).unwrap();
        let window_done = host.window_publisher("window-done").unwrap();
        let peer_done = host.window_subscriber("peer-done").unwrap();
        // The peer host's bridge, played by a bare Zenoh session.
        let peer = open_session(&LinkEnd::Listen(endpoint.clone())).expect("a free test port");
        // Remote only, as the bridge's own ports: the peer must not match itself.
        let peer_out = peer
            .declare_publisher(cell_key(cell))
            .allowed_destination(Locality::Remote)
            .wait()
            .unwrap();
        let peer_in = peer
            .declare_subscriber(cell_key(cell))
            .allowed_origin(Locality::Remote)
            .wait()
            .unwrap();
        let bridge = {
            let (name, endpoint) = (name.clone(), endpoint.clone());
            std::thread::spawn(move || run(&name, cell, LinkEnd::Connect(endpoint), 3.0, 100))
        };
        let deadline = Instant::now() + Duration::from_secs(5);
        while !peer_out.matching_status().wait().unwrap().matching() {
            assert!(Instant::now() < deadline, "the bridge never subscribed");
            std::thread::sleep(Duration::from_millis(10));
        }
        // In: one state of another version (refused), one state, the fence of window 1.
        let theirs = blank_state(9);
        let old = Encoding::APPLICATION_OCTET_STREAM.with_schema("urban_swarm::VehicleState@2");
        peer_out
            .put(as_bytes(&theirs).to_vec())
            .encoding(old)
            .wait()
            .unwrap();
        peer_out
            .put(as_bytes(&theirs).to_vec())
            .encoding(state_encoding())
            .wait()
            .unwrap();
        let fence = Fence { window: 1, states: 1 };
        peer_out
            .put(fence.to_bytes().to_vec())
            .encoding(fence_encoding())
            .wait()
            .unwrap();
        // Out: one state of this host's vehicle, then the end of window 1.
        let ours = blank_state(4);
        send_state(&vehicle, ours).unwrap();
        send_window(&window_done, 1).unwrap();

        let (mut heard, mut ended) = (Vec::new(), None);
        let mut from_link = Vec::new();
        let hear = |heard: &mut Vec<u32>| {
            while let Some(s) = listener.receive().unwrap() {
                if s.origin() != vehicle.id() {
                    heard.push(s.payload().id);
                }
            }
        };
        while Instant::now() < deadline && (ended.is_none() || from_link.len() < 2) {
            if let Some(w) = peer_done.receive().unwrap() {
                ended = Some(w.payload().tick);
            }
            // After the end is seen: what the bridge published before it is in the cell.
            hear(&mut heard);
            while let Ok(Some(s)) = peer_in.try_recv() {
                from_link.push((s.encoding().clone(), s.payload().to_bytes().len()));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let summary = bridge.join().unwrap().expect("the bridge ends by itself");
        crate::domain::clean(&name).unwrap();
        // The peer's state reached this host once, and its fence after it.
        assert_eq!(heard, vec![9]);
        assert_eq!(ended, Some(1));
        // This host's state went out, then its fence: the peer's state was not sent back.
        assert_eq!(from_link, vec![(state_encoding(), 152), (fence_encoding(), 16)]);
        assert_eq!(
            (
                summary.refused,
                summary.states_in,
                summary.fences_in,
                summary.fence_mismatches
            ),
            (1, 1, 1, 0)
        );
        assert_eq!(
            (summary.states_out, summary.fences_out, summary.echoes_skipped),
            (1, 1, 1)
        );
    }
}
