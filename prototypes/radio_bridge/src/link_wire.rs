//! What crosses the host border on a cell's Zenoh key, and how a peer's payload is checked.
//!
//! Two kinds of payload share one key, so that Zenoh keeps them in order (one publisher, one
//! reliable channel): a radio state, and the end-of-window fence. Each carries its versioned
//! type name as the schema of its Zenoh encoding, so a peer built with another layout is
//! refused by name instead of misread by length alone.

use config::wire::VehicleState;
use iceoryx2::prelude::ZeroCopySend;
use zenoh::bytes::Encoding;

use crate::state_bytes::{STATE_BYTES, from_bytes};

/// The type name of the fence, versioned like the project's wire types.
pub const FENCE_TYPE_NAME: &str = "urban_swarm::WindowFence@1";

/// Bytes of a fence on the wire: the window and the states sent in it, two little-endian u64.
pub const FENCE_BYTES: usize = 16;

/// The versioned type name of a radio state (`urban_swarm::VehicleState@N`).
pub fn state_type_name() -> &'static str {
    // Safety: type_name only returns the name the derive attached to the type; it is unsafe
    // to implement, not to call.
    unsafe { <VehicleState as ZeroCopySend>::type_name() }
}

/// The Zenoh encoding a radio state travels with.
pub fn state_encoding() -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(state_type_name())
}

/// The Zenoh encoding a fence travels with.
pub fn fence_encoding() -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(FENCE_TYPE_NAME)
}

/// End of window `window` on one host: every state its vehicles sent in it has gone before.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fence {
    /// The window that ended.
    pub window: u64,
    /// How many states the bridge put on the link for that window.
    pub states: u64,
}

impl Fence {
    /// The fence's bytes on the wire.
    pub fn to_bytes(self) -> [u8; FENCE_BYTES] {
        let mut b = [0u8; FENCE_BYTES];
        b[..8].copy_from_slice(&self.window.to_le_bytes());
        b[8..].copy_from_slice(&self.states.to_le_bytes());
        b
    }
}

/// One payload from the peer, checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Payload {
    /// A radio state of the peer's vehicles.
    State(VehicleState),
    /// The peer's end of a window.
    Fence(Fence),
}

/// Why a peer's payload was refused: one line each.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// The encoding names another type or version.
    Type(String),
    /// The right type, the wrong length.
    Length {
        /// The type it claimed.
        type_name: &'static str,
        /// Bytes it had.
        got: usize,
        /// Bytes that type has.
        expected: usize,
    },
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::Type(encoding) => write!(
                f,
                "encoding '{encoding}' is neither {} nor {FENCE_TYPE_NAME}: a peer of another version",
                state_encoding()
            ),
            Refusal::Length {
                type_name,
                got,
                expected,
            } => write!(f, "a {got}-byte {type_name}: it is {expected} bytes"),
        }
    }
}

/// Reads a peer's payload by its encoding.
pub fn read_payload(encoding: &Encoding, bytes: &[u8]) -> Result<Payload, Refusal> {
    if *encoding == state_encoding() {
        return from_bytes(bytes).map(Payload::State).ok_or(Refusal::Length {
            type_name: state_type_name(),
            got: bytes.len(),
            expected: STATE_BYTES,
        });
    }
    if *encoding == fence_encoding() {
        let Ok(b) = <[u8; FENCE_BYTES]>::try_from(bytes) else {
            return Err(Refusal::Length {
                type_name: FENCE_TYPE_NAME,
                got: bytes.len(),
                expected: FENCE_BYTES,
            });
        };
        let word = |i: usize| u64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
        return Ok(Payload::Fence(Fence {
            window: word(0),
            states: word(8),
        }));
    }
    Err(Refusal::Type(encoding.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state_bytes::as_bytes;

    #[test]
    fn states_and_fences_are_read_by_their_versioned_encoding() {
        assert_eq!(state_type_name(), "urban_swarm::VehicleState@3");
        let state = crate::publish::blank_state(4);
        assert_eq!(
            read_payload(&state_encoding(), as_bytes(&state)),
            Ok(Payload::State(state))
        );
        let fence = Fence { window: 7, states: 3 };
        assert_eq!(
            read_payload(&fence_encoding(), &fence.to_bytes()),
            Ok(Payload::Fence(fence))
        );
        // A state of the right length from a peer of another version is refused by name.
        let old = Encoding::APPLICATION_OCTET_STREAM.with_schema("urban_swarm::VehicleState@2");
        let refused = read_payload(&old, as_bytes(&state)).unwrap_err();
        assert!(matches!(refused, Refusal::Type(_)));
        assert!(refused.to_string().contains("VehicleState@2"), "{refused}");
        assert!(matches!(
            read_payload(&state_encoding(), &[0; 100]),
            Err(Refusal::Length {
                got: 100,
                expected: 152,
                ..
            })
        ));
        assert!(read_payload(&fence_encoding(), &[0; 15]).is_err());
    }
}
