//! `bridge-in`: the cell's states from Zenoh, republished into the same cell of domain B.
//!
//! Zenoh delivers on its own threads and iceoryx2 ports cannot leave the thread that made
//! them, so samples cross a bounded channel to the main thread, which publishes them.

use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::config::EndPoint;
use zenoh::handlers::FifoChannel;

use crate::domain::{Cell, Domain, send_state};
use crate::error::BridgeError;
use crate::link_wire::{Payload, read_payload};
use crate::stats::Span;
use crate::zenoh_link::{LinkEnd, cell_key, open_session};

/// Zenoh samples held between its threads and the publisher: a second of 10 kHz and more.
const CHANNEL_CAPACITY: usize = 16_384;

/// Wrong-length payloads reported one by one; later ones are only counted.
const REPORTED_REJECTIONS: u64 = 5;

/// What one `bridge-in` run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeInSummary {
    /// Zenoh samples received.
    pub received: u64,
    /// States published into the cell.
    pub republished: u64,
    /// Payloads refused for their type, version or length.
    pub rejected: u64,
    /// Wall time from the first Zenoh sample to the last (s).
    pub span_s: f64,
}

/// Republishes the states reaching the Zenoh key of `cell` from `connect` into `cell` of
/// domain `domain`, for `seconds`.
pub fn run(
    domain: &str,
    cell: Cell,
    connect: EndPoint,
    seconds: f64,
) -> Result<BridgeInSummary, BridgeError> {
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let domain = Domain::join(domain, "radio-bridge-in")?;
    let publisher = domain.transport().publisher(&domain.radio_cell(cell))?;
    let session = open_session(&LinkEnd::Connect(connect.clone()))?;
    println!("bridge-in: connected to {connect}");
    let key = cell_key(cell);
    let subscriber = session
        .declare_subscriber(key.clone())
        .with(FifoChannel::new(CHANNEL_CAPACITY))
        .wait()
        .map_err(|e| BridgeError::zenoh(format!("subscriber on {key}"), e))?;
    let mut summary = BridgeInSummary {
        received: 0,
        republished: 0,
        rejected: 0,
        span_s: 0.0,
    };
    let mut span = Span::default();
    while let Some(sample) = subscriber
        .recv_deadline(end)
        .map_err(|e| BridgeError::zenoh(format!("receive on {key}"), e))?
    {
        summary.received += 1;
        span.mark();
        let payload = sample.payload().to_bytes();
        let state = match read_payload(sample.encoding(), &payload) {
            Ok(Payload::State(state)) => state,
            // One-way: `bridge-out` sends no fences; a peer that does is not this prototype's.
            Ok(Payload::Fence(_)) => {
                summary.rejected += 1;
                continue;
            }
            Err(refusal) => {
                summary.rejected += 1;
                if summary.rejected <= REPORTED_REJECTIONS {
                    eprintln!("bridge-in: refused a payload on {key}: {refusal}");
                }
                continue;
            }
        };
        send_state(&publisher, state)?;
        summary.republished += 1;
    }
    summary.span_s = span.seconds();
    drop(subscriber);
    session
        .close()
        .wait()
        .map_err(|e| BridgeError::zenoh("close", e))?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link_wire::state_encoding;
    use crate::state_bytes::as_bytes;
    use crate::zenoh_link::parse_tcp_endpoint;

    #[test]
    fn a_payload_of_the_wrong_length_or_version_is_refused_and_the_bridge_goes_on() {
        let pid = std::process::id();
        let domain = format!("bbt{pid}-in");
        let endpoint = parse_tcp_endpoint(&format!("tcp/127.0.0.1:{}", 40_000 + pid % 20_000)).unwrap();
        let cell = Cell { ix: 0, iy: 0 };
        let peer = open_session(&LinkEnd::Listen(endpoint.clone())).expect("a free test port");
        let publisher = peer.declare_publisher(cell_key(cell)).wait().unwrap();
        let bridge = {
            let (domain, endpoint) = (domain.clone(), endpoint.clone());
            std::thread::spawn(move || run(&domain, cell, endpoint, 3.0))
        };
        let deadline = Instant::now() + Duration::from_secs(5);
        while !publisher.matching_status().wait().unwrap().matching() {
            assert!(Instant::now() < deadline, "bridge-in never subscribed");
            std::thread::sleep(Duration::from_millis(10));
        }
        publisher
            .put(vec![0u8; 100])
            .encoding(state_encoding())
            .wait()
            .unwrap();
        let state = crate::publish::blank_state(2);
        // The right bytes from a peer that names no type, or another version, are refused.
        publisher.put(as_bytes(&state).to_vec()).wait().unwrap();
        let old = zenoh::bytes::Encoding::APPLICATION_OCTET_STREAM.with_schema("urban_swarm::VehicleState@2");
        publisher
            .put(as_bytes(&state).to_vec())
            .encoding(old)
            .wait()
            .unwrap();
        publisher
            .put(as_bytes(&state).to_vec())
            .encoding(state_encoding())
            .wait()
            .unwrap();
        let summary = bridge.join().unwrap().expect("the bridge ends by itself");
        crate::domain::clean(&domain).unwrap();
        assert_eq!(
            (summary.received, summary.rejected, summary.republished),
            (4, 3, 1)
        );
    }
}
