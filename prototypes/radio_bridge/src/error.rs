//! Why a subcommand failed: one variant per kind of failure, each printed as one line.

use std::fmt;

use config::transport::TransportError;

/// Why a subcommand of `radio-bridge` failed.
#[derive(Debug)]
pub enum BridgeError {
    /// iceoryx2: the domain's node, the cell's service or a port, a send or a receive.
    Transport(TransportError),
    /// Zenoh: opening the session, declaring a port, or a put.
    Zenoh {
        /// What was being done.
        what: String,
        /// What Zenoh said.
        source: zenoh::Error,
    },
    /// A window service (`bridge/window-done`, `bridge/peer-done`) or one of its ports.
    Window(String),
    /// A file could not be written.
    Io {
        /// The file.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
}

impl BridgeError {
    /// A Zenoh failure while doing `what`.
    pub fn zenoh(what: impl Into<String>, source: zenoh::Error) -> BridgeError {
        BridgeError::Zenoh {
            what: what.into(),
            source,
        }
    }
}

impl From<TransportError> for BridgeError {
    fn from(e: TransportError) -> BridgeError {
        BridgeError::Transport(e)
    }
}

impl fmt::Display for BridgeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let line = match self {
            BridgeError::Transport(e) => match std::error::Error::source(e) {
                Some(source) => format!("{e} ({source})"),
                None => e.to_string(),
            },
            BridgeError::Zenoh { what, source } => format!("zenoh: {what}: {source}"),
            BridgeError::Window(what) => format!("window service {what}"),
            BridgeError::Io { path, source } => format!("{path}: {source}"),
        };
        // One line, whatever the library's message holds.
        f.write_str(&line.replace('\n', "; "))
    }
}

impl std::error::Error for BridgeError {}
