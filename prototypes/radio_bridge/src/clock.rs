//! The stamp every sample carries: CLOCK_MONOTONIC, shared by every process of one host.

/// Nanoseconds of CLOCK_MONOTONIC now (since boot; comparable between processes of a host).
pub fn monotonic_ns() -> u64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // Safety: `t` is a valid, writable timespec; CLOCK_MONOTONIC exists on every Linux, so the
    // call cannot fail (it would return -1 only for an invalid clock id or pointer).
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}
