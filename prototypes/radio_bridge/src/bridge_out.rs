//! `bridge-out`: the cell's states in domain A, out onto Zenoh, byte for byte.
//!
//! Every sample any publisher sends on the cell in A goes out, with its versioned type name as
//! the encoding's schema; nothing comes back, because this one-direction path has no
//! `bridge-in` into A (the two-way `bridge` drops its own publisher's samples instead).

use std::time::{Duration, Instant};

use config::transport::TransportError;
use zenoh::Wait;
use zenoh::config::EndPoint;
use zenoh::qos::CongestionControl;

use crate::domain::{Cell, Domain};
use crate::error::BridgeError;
use crate::link_wire::state_encoding;
use crate::state_bytes::as_bytes;
use crate::stats::Span;
use crate::subscribe::pause;
use crate::zenoh_link::{LinkEnd, cell_key, open_session};

/// What one `bridge-out` run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeOutSummary {
    /// States put on Zenoh.
    pub forwarded: u64,
    /// Wall time from the first put to the last (s).
    pub span_s: f64,
}

/// Forwards `cell` of domain `domain` to Zenoh peers reaching `listen`, for `seconds`.
pub fn run(
    domain: &str,
    cell: Cell,
    listen: EndPoint,
    seconds: f64,
    poll_us: u64,
) -> Result<BridgeOutSummary, BridgeError> {
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let domain = Domain::join(domain, "radio-bridge-out")?;
    let subscriber = domain.transport().subscriber(&domain.radio_cell(cell))?;
    let session = open_session(&LinkEnd::Listen(listen.clone()))?;
    println!("bridge-out: listening on {listen}");
    let key = cell_key(cell);
    let publisher = session
        .declare_publisher(key.clone())
        // TCP's back-pressure reaches the bridge instead of Zenoh dropping states.
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(|e| BridgeError::zenoh(format!("publisher on {key}"), e))?;
    // The script waits for this line: a bridge-in's subscriber has reached this publisher.
    publisher
        .matching_listener()
        .callback(|status| match status.matching() {
            true => println!("bridge-out: matched"),
            false => println!("bridge-out: unmatched"),
        })
        .background()
        .wait()
        .map_err(|e| BridgeError::zenoh("matching listener", e))?;
    let mut forwarded = 0u64;
    let mut span = Span::default();
    while Instant::now() < end {
        let mut got = false;
        while let Some(sample) = subscriber
            .receive()
            .map_err(|e| TransportError::receive("radio state", e))?
        {
            // The only copy on this side: shared memory into Zenoh's buffer.
            publisher
                .put(as_bytes(sample.payload()).to_vec())
                .encoding(state_encoding())
                .wait()
                .map_err(|e| BridgeError::zenoh(format!("put on {key}"), e))?;
            forwarded += 1;
            span.mark();
            got = true;
        }
        if !got {
            pause(poll_us);
        }
    }
    drop(publisher);
    session
        .close()
        .wait()
        .map_err(|e| BridgeError::zenoh("close", e))?;
    Ok(BridgeOutSummary {
        forwarded,
        span_s: span.seconds(),
    })
}
