//! `lockstep`: one host's side of a lockstep run across two hosts, reduced to its barrier.
//!
//! Window after window, the host's vehicles (one publisher standing for them) send `states`
//! radio states on the cell, the host ends the window (`ClockTick { tick: w }` on
//! `bridge/<fence-out>`), and it starts window w + 1 only when the peer's end of window w has
//! come back (`bridge/<fence-in>`). By then every state the peer sent in window w must be in
//! the cell: the run counts any that come later (the fence broken), any of its own that come
//! back (an echo), and how long each window took (the barrier across the hosts).
//!
//! Through `bridge` the ends travel as fences over Zenoh; two steppers in one domain, each
//! waiting for the other's end directly, give the in-host figure to compare with.

use std::io::Write;
use std::time::{Duration, Instant};

use config::transport::{Sub, TransportError};
use config::wire::{ClockTick, VehicleState};

use crate::bridge::send_window;
use crate::clock::monotonic_ns;
use crate::domain::{Cell, Domain, send_state};
use crate::error::BridgeError;
use crate::publish::blank_state;
use crate::stats::quantile;
use crate::subscribe::pause;

/// How long a host waits for the peer's end of a window before it gives up.
pub const PEER_TIMEOUT_S: f64 = 5.0;

/// What one host's `lockstep` run measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LockstepSummary {
    /// Windows run.
    pub windows: u64,
    /// States this host sent.
    pub sent: u64,
    /// States of the peer received in the window they were sent in (before its end).
    pub peer_states: u64,
    /// States of the peer that came after the peer's end of their window: the fence broken.
    pub late: u64,
    /// States of the peer missing at the end of their window.
    pub missing: u64,
    /// This host's own states that came back to it from the peer's side.
    pub echoes: u64,
    /// Median wall time of one window, from its first send to the peer's end of it (µs).
    pub window_p50_us: f64,
    /// 99th percentile of the same (µs).
    pub window_p99_us: f64,
    /// Largest window (µs).
    pub window_max_us: f64,
    /// Windows per second over the run.
    pub windows_per_s: f64,
}

/// What the stepper is told on its command line.
pub struct LockstepPlan<'a> {
    /// The domain and cell.
    pub domain: &'a str,
    /// The cell both hosts' vehicles publish on.
    pub cell: Cell,
    /// The vehicle id this host's states carry; the peer's must differ.
    pub sender: u32,
    /// Windows to run.
    pub windows: u64,
    /// States sent per window.
    pub states: u64,
    /// Service this host ends its windows on.
    pub fence_out: &'a str,
    /// Service the peer's window ends arrive on.
    pub fence_in: &'a str,
    /// Sleep between empty polls (µs); 0 only yields.
    pub poll_us: u64,
    /// CSV of window,wall_ns, one row per window.
    pub out: &'a str,
}

/// The tally of the peer's states, by the window they were sent in.
struct Tally {
    own: iceoryx2::identifiers::UniquePublisherId,
    sender: u32,
    /// Peer states received per window, for windows not yet closed.
    per_window: Vec<u64>,
    /// Windows before this one are closed: a state of theirs now is late.
    closed_below: u64,
    late: u64,
    echoes: u64,
}

impl Tally {
    /// Takes every state waiting on the cell.
    fn drain(&mut self, cell: &Sub<VehicleState>) -> Result<(), TransportError> {
        while let Some(sample) = cell
            .receive()
            .map_err(|e| TransportError::receive("radio state", e))?
        {
            if sample.origin() == self.own {
                continue;
            }
            let state = sample.payload();
            if state.id == self.sender {
                self.echoes += 1;
            } else if state.tick < self.closed_below {
                self.late += 1;
            } else if let Some(n) = self.per_window.get_mut(state.tick as usize) {
                *n += 1;
            }
        }
        Ok(())
    }
}

/// Runs `plan`; fails when the peer's end of a window does not come within [`PEER_TIMEOUT_S`].
pub fn run(plan: &LockstepPlan) -> Result<LockstepSummary, BridgeError> {
    let domain = Domain::join(plan.domain, "radio-bridge-lockstep")?;
    let t = domain.transport();
    let publisher = t.publisher(&domain.radio_cell(plan.cell))?;
    let cell = t.subscriber(&domain.radio_cell(plan.cell))?;
    let fence_out = domain.window_publisher(plan.fence_out)?;
    let fence_in: Sub<ClockTick> = domain.window_subscriber(plan.fence_in)?;
    // Fail on an unwritable output now, not after the measurement.
    let file = std::fs::File::create(plan.out).map_err(|source| io_error(plan.out, source))?;
    println!("lockstep: ready");
    let mut tally = Tally {
        own: publisher.id(),
        sender: plan.sender,
        per_window: vec![0; plan.windows as usize + 1],
        closed_below: 0,
        late: 0,
        echoes: 0,
    };
    let mut window_ns = Vec::with_capacity(plan.windows as usize);
    let mut state = blank_state(plan.sender);
    let (mut sent, mut missing) = (0u64, 0u64);
    let mut peer_done = handshake(&fence_out, &fence_in, plan.fence_in)?;
    tally.closed_below = 1;
    let start = Instant::now();
    for w in 1..=plan.windows {
        let t0 = monotonic_ns();
        for _ in 0..plan.states {
            state.sequence = sent;
            state.tick = w;
            send_state(&publisher, state)?;
            sent += 1;
        }
        send_window(&fence_out, w)?;
        peer_done = wait_for_peer(w, peer_done, &fence_in, &cell, &mut tally, plan)?;
        // The peer's end may have come before this window started (in the handshake, or with
        // an earlier end): what it sent before it is in the cell all the same.
        tally.drain(&cell)?;
        window_ns.push(monotonic_ns() - t0);
        let got = tally.per_window[w as usize];
        missing += plan.states.saturating_sub(got);
        tally.closed_below = w + 1;
    }
    let elapsed_s = start.elapsed().as_secs_f64();
    // A state still on its way after the last window is late too.
    std::thread::sleep(Duration::from_millis(50));
    tally.drain(&cell)?;
    write_csv(file, &window_ns).map_err(|source| io_error(plan.out, source))?;
    let peer_states: u64 = tally.per_window.iter().sum();
    let mut sorted = window_ns.clone();
    sorted.sort_unstable();
    let us = |ns: u64| ns as f64 / 1e3;
    Ok(LockstepSummary {
        windows: plan.windows,
        sent,
        peer_states,
        late: tally.late,
        missing,
        echoes: tally.echoes,
        window_p50_us: us(quantile(&sorted, 0.50)),
        window_p99_us: us(quantile(&sorted, 0.99)),
        window_max_us: us(sorted.last().copied().unwrap_or(0)),
        windows_per_s: if elapsed_s > 0.0 {
            plan.windows as f64 / elapsed_s
        } else {
            0.0
        },
    })
}

/// Waits until the peer has ended window `w`, taking the cell's states meanwhile; returns the
/// latest window the peer has ended. Fails after [`PEER_TIMEOUT_S`] without it.
fn wait_for_peer(
    w: u64,
    mut peer_done: u64,
    fence_in: &Sub<ClockTick>,
    cell: &Sub<VehicleState>,
    tally: &mut Tally,
    plan: &LockstepPlan,
) -> Result<u64, BridgeError> {
    let deadline = Instant::now() + Duration::from_secs_f64(PEER_TIMEOUT_S);
    while peer_done < w {
        let mut got = false;
        while let Some(end) = fence_in
            .receive()
            .map_err(|e| TransportError::receive("peer window end", e))?
        {
            peer_done = peer_done.max(end.payload().tick);
            got = true;
        }
        // After the peer's end is seen: everything it sent before is in the cell now.
        tally.drain(cell)?;
        if got {
            continue;
        }
        if Instant::now() > deadline {
            return Err(BridgeError::Window(format!(
                "{}: no end of window {w} from the peer within {PEER_TIMEOUT_S} s",
                plan.fence_in
            )));
        }
        pause(plan.poll_us);
    }
    Ok(peer_done)
}

/// Window 0, with no states: both hosts are up. The end of window 0 goes out again every
/// [`HANDSHAKE_EVERY_MS`] until the peer's comes back, as the peer may not be listening yet.
/// Returns the latest window the peer has ended.
fn handshake(
    fence_out: &config::transport::Pub<ClockTick>,
    fence_in: &Sub<ClockTick>,
    fence_in_name: &str,
) -> Result<u64, BridgeError> {
    let deadline = Instant::now() + Duration::from_secs_f64(PEER_TIMEOUT_S);
    loop {
        send_window(fence_out, 0)?;
        let resend = Instant::now() + Duration::from_millis(HANDSHAKE_EVERY_MS);
        while Instant::now() < resend {
            if let Some(end) = fence_in
                .receive()
                .map_err(|e| TransportError::receive("peer window end", e))?
            {
                return Ok(end.payload().tick);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        if Instant::now() > deadline {
            return Err(BridgeError::Window(format!(
                "{fence_in_name}: the peer did not answer within {PEER_TIMEOUT_S} s"
            )));
        }
    }
}

/// How often the end of the handshake window goes out again (ms).
const HANDSHAKE_EVERY_MS: u64 = 100;

fn write_csv(file: std::fs::File, window_ns: &[u64]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "window,wall_ns")?;
    for (i, ns) in window_ns.iter().enumerate() {
        writeln!(w, "{},{ns}", i + 1)?;
    }
    w.flush()
}

fn io_error(path: &str, source: std::io::Error) -> BridgeError {
    BridgeError::Io {
        path: path.to_string(),
        source,
    }
}
