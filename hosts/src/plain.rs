//! The wire types as the bytes that cross a host border: their `repr(C)` layout, as is.
//!
//! Zero-copy ends at the host border: a bridge copies a sample's bytes out of shared memory
//! into a Zenoh buffer, and back into a loaned sample on the far side. Both ends are assumed
//! little-endian with the same layout (x86-64 and AArch64 Linux both are); the link's encoding
//! names every type's version ([`crate::frame::link_schema`]), so a peer built with another
//! layout is refused by name, not misread.

use config::wire::{
    ClockTick, ObstacleReport, PredictionSample, ReplanRequest, StepReport, TelemetrySample, Uplink,
    VehicleState,
};

/// A wire type whose every bit pattern is a valid value and that has no implicit padding.
///
/// # Safety
/// Only for `repr(C)` types made of integers and floats (arrays and structs of them) with
/// explicit padding fields, as every type of `config::wire` is (its layout test pins each).
pub unsafe trait Plain: Copy + 'static {}

// Safety: each is repr(C), numbers only, padding explicit (config/tests/wire.rs pins sizes).
unsafe impl Plain for VehicleState {}
// Safety: as above.
unsafe impl Plain for ClockTick {}
// Safety: as above.
unsafe impl Plain for ObstacleReport {}
// Safety: as above.
unsafe impl Plain for Uplink {}
// Safety: as above.
unsafe impl Plain for StepReport {}
// Safety: as above.
unsafe impl Plain for TelemetrySample {}
// Safety: as above.
unsafe impl Plain for PredictionSample {}
// Safety: as above.
unsafe impl Plain for ReplanRequest {}

/// The bytes of `value`.
pub fn bytes_of<T: Plain>(value: &T) -> &[u8] {
    // Safety: T is Plain: no padding, so every byte is initialised; the slice lives as long as
    // the borrow of `value`.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), size_of::<T>()) }
}

/// A value read from exactly `size_of::<T>()` bytes; `None` for any other length.
pub fn read<T: Plain>(bytes: &[u8]) -> Option<T> {
    if bytes.len() != size_of::<T>() {
        return None;
    }
    // Safety: the length is T's, any bit pattern is a valid T (Plain), and read_unaligned
    // needs no alignment of the network buffer.
    Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_survives_its_bytes_and_a_wrong_length_is_refused() {
        let state = VehicleState {
            sequence: 9,
            tick: 40,
            id: 3,
            position_m: [1.5, -2.0, 4.25],
            ..VehicleState::plain(3, 40, 0.8, [0.0; 3], [0.0; 3])
        };
        let back: VehicleState = read(bytes_of(&state)).expect("152 bytes");
        assert_eq!(back, state);
        assert!(read::<VehicleState>(&bytes_of(&state)[1..]).is_none());
        assert!(read::<ClockTick>(bytes_of(&state)).is_none());
    }
}
