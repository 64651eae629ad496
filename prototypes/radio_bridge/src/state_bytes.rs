//! A `VehicleState` as the bytes that cross the host border: its `repr(C)` layout, as is.
//!
//! Both ends are assumed little-endian (x86-64 and AArch64 Linux both are); a big-endian
//! host would need a field-by-field conversion.

use config::wire::VehicleState;

/// Bytes of one `VehicleState` on the wire.
pub const STATE_BYTES: usize = std::mem::size_of::<VehicleState>();

// The project pins the size in config's tests; the bridge relies on it too.
const _: () = assert!(STATE_BYTES == 152);

/// The state's bytes, borrowed (from iceoryx2's shared memory when `state` is a sample's payload).
pub fn as_bytes(state: &VehicleState) -> &[u8] {
    // Safety: VehicleState is repr(C) with no padding (8-byte fields first, 152 = 19 × 8 bytes,
    // pinned above), so every one of its bytes is initialised; the slice borrows `state`.
    unsafe { std::slice::from_raw_parts((state as *const VehicleState).cast::<u8>(), STATE_BYTES) }
}

/// The state in `bytes`, or `None` when they are not exactly one state long.
pub fn from_bytes(bytes: &[u8]) -> Option<VehicleState> {
    if bytes.len() != STATE_BYTES {
        return None;
    }
    // Safety: the length is checked; every field is an integer or a float, for which every
    // bit pattern is a valid value; read_unaligned needs no alignment of the buffer.
    Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<VehicleState>()) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_survives_its_bytes_and_a_wrong_length_is_refused() {
        let mut state = crate::publish::blank_state(7);
        state.sequence = 42;
        state.tick = 123_456_789;
        state.position_m = [1.0, -2.0, 3.5];
        state.mouth_plan_s = -1.0;
        let bytes = as_bytes(&state).to_vec();
        assert_eq!(bytes.len(), 152);
        assert_eq!(from_bytes(&bytes), Some(state));
        assert_eq!(from_bytes(&bytes[..151]), None);
        assert_eq!(from_bytes(&[0; 153]), None);
    }
}
