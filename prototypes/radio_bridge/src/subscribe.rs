//! `subscribe`: one receiver on a radio cell that measures each sample's one-way latency.
//!
//! The cell's subscriber is polled: iceoryx2 cannot wake a process on data without a paired
//! event service, and the project's agents read the radio once a tick anyway. A poll costs up
//! to `poll_us` of latency; the figures include it.

use std::io::Write;
use std::time::{Duration, Instant};

use config::transport::{Sub, TransportError};
use config::wire::VehicleState;

use crate::clock::monotonic_ns;
use crate::domain::{Cell, Domain};
use crate::error::BridgeError;
use crate::stats::{LatencySummary, Reception, summarise};

/// Receptions kept without growing the buffer: 20 s at 10 kHz.
const RESERVED_RECEPTIONS: usize = 200_000;

/// Subscribes to `cell` of domain `domain` for `seconds`, writes one CSV row per sample to
/// `out` and returns the summary.
pub fn run(
    domain: &str,
    cell: Cell,
    seconds: f64,
    poll_us: u64,
    out: &str,
) -> Result<LatencySummary, BridgeError> {
    let domain = Domain::join(domain, "radio-bridge-subscribe")?;
    let subscriber = domain.transport().subscriber(&domain.radio_cell(cell))?;
    // Fail on an unwritable output now, not after the measurement.
    let file = std::fs::File::create(out).map_err(|source| io_error(out, source))?;
    println!("subscribe: ready");
    let receptions = receive_for(&subscriber, Duration::from_secs_f64(seconds), poll_us)?;
    write_csv(file, &receptions).map_err(|source| io_error(out, source))?;
    Ok(summarise(&receptions))
}

/// Polls `subscriber` until `duration` has passed, stamping each sample on arrival.
pub fn receive_for(
    subscriber: &Sub<VehicleState>,
    duration: Duration,
    poll_us: u64,
) -> Result<Vec<Reception>, BridgeError> {
    let end = Instant::now() + duration;
    let mut receptions = Vec::with_capacity(RESERVED_RECEPTIONS);
    while Instant::now() < end {
        let mut got = false;
        while let Some(sample) = subscriber
            .receive()
            .map_err(|e| TransportError::receive("radio state", e))?
        {
            let received_ns = monotonic_ns();
            let state = sample.payload();
            receptions.push(Reception {
                sequence: state.sequence,
                latency_ns: received_ns.saturating_sub(state.tick),
                received_ns,
            });
            got = true;
        }
        if !got {
            pause(poll_us);
        }
    }
    Ok(receptions)
}

/// Waits between two polls: `poll_us` µs, or only yields the core when 0.
pub fn pause(poll_us: u64) {
    if poll_us == 0 {
        std::thread::yield_now();
    } else {
        std::thread::sleep(Duration::from_micros(poll_us));
    }
}

fn write_csv(file: std::fs::File, receptions: &[Reception]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "sequence,latency_ns")?;
    for r in receptions {
        writeln!(w, "{},{}", r.sequence, r.latency_ns)?;
    }
    w.flush()
}

fn io_error(path: &str, source: std::io::Error) -> BridgeError {
    BridgeError::Io {
        path: path.to_string(),
        source,
    }
}
