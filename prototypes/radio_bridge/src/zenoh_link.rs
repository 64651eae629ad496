//! The Zenoh side of a bridge: a peer session on one TCP endpoint, and the key of a cell.
//!
//! Peer mode, multicast scouting off: the two bridges find each other only through the
//! endpoint on the command line, so two benchmark runs side by side never meet.

use zenoh::config::EndPoint;
use zenoh::{Config, Session, Wait};

use crate::domain::Cell;
use crate::error::BridgeError;

/// How long `bridge-in` tries to reach its `bridge-out` before giving up (ms).
pub const CONNECT_TIMEOUT_MS: u64 = 5_000;

/// Which end of the link this session is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkEnd {
    /// Listens on the endpoint (`bridge-out`).
    Listen(EndPoint),
    /// Connects to the endpoint (`bridge-in`).
    Connect(EndPoint),
}

/// Parses a TCP endpoint such as `tcp/127.0.0.1:7447` for the command line.
pub fn parse_tcp_endpoint(text: &str) -> Result<EndPoint, String> {
    if !text.starts_with("tcp/") {
        return Err(format!(
            "endpoint '{text}' must be tcp/HOST:PORT (only TCP is built in)"
        ));
    }
    text.parse::<EndPoint>()
        .map_err(|e| format!("endpoint '{text}': {e}"))
}

/// The Zenoh key a cell's states travel on between hosts.
pub fn cell_key(cell: Cell) -> String {
    format!("urban-swarm/radio/cell/{}/{}", cell.ix, cell.iy)
}

/// Opens a peer session at `end`; fails when the endpoint cannot be listened on (port in
/// use) or reached within [`CONNECT_TIMEOUT_MS`].
pub fn open_session(end: &LinkEnd) -> Result<Session, BridgeError> {
    let config = session_config(end).map_err(|e| BridgeError::zenoh("configuration", e))?;
    let what = match end {
        LinkEnd::Listen(ep) => format!("cannot listen on {ep}"),
        LinkEnd::Connect(ep) => format!("cannot connect to {ep} within {CONNECT_TIMEOUT_MS} ms"),
    };
    zenoh::open(config)
        .wait()
        .map_err(|e| BridgeError::zenoh(what, e))
}

fn session_config(end: &LinkEnd) -> zenoh::Result<Config> {
    let mut config = Config::default();
    config.insert_json5("mode", "\"peer\"")?;
    config.insert_json5("scouting/multicast/enabled", "false")?;
    let quoted = |ep: &EndPoint| format!("[\"{ep}\"]");
    match end {
        LinkEnd::Listen(ep) => {
            config.insert_json5("listen/endpoints", &quoted(ep))?;
            // Port in use: fail now, do not retry in the background.
            config.insert_json5("listen/exit_on_failure", "true")?;
            config.insert_json5("listen/timeout_ms", "0")?;
        }
        LinkEnd::Connect(ep) => {
            config.insert_json5("listen/endpoints", "[]")?;
            config.insert_json5("connect/endpoints", &quoted(ep))?;
            // open() returns only once connected, or fails after the timeout.
            config.insert_json5("connect/timeout_ms", &CONNECT_TIMEOUT_MS.to_string())?;
            config.insert_json5("connect/exit_on_failure", "true")?;
        }
    }
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_tcp_endpoints_are_taken_and_keys_name_the_cell() {
        assert!(parse_tcp_endpoint("tcp/127.0.0.1:7447").is_ok());
        assert!(parse_tcp_endpoint("udp/127.0.0.1:7447").is_err());
        assert!(parse_tcp_endpoint("127.0.0.1:7447").is_err());
        assert_eq!(cell_key(Cell { ix: 3, iy: -1 }), "urban-swarm/radio/cell/3/-1");
        let listen = LinkEnd::Listen(parse_tcp_endpoint("tcp/127.0.0.1:7447").unwrap());
        assert!(session_config(&listen).is_ok());
    }
}
