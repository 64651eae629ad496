//! The CPU time the calling thread has used: what a computation costs on this machine, apart
//! from the time it waited for a core (16 vehicle processes share 2 cores in a local run, so a
//! solve's wall time is mostly the scheduler's).

/// CPU seconds the calling thread has used so far (`CLOCK_THREAD_CPUTIME_ID`); 0 where the
/// clock cannot be read.
pub fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thread_clock_advances_with_work_and_not_with_sleep() {
        let start = thread_cpu_s();
        let mut x = 0u64;
        for i in 0..20_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        let busy = thread_cpu_s() - start;
        assert!(busy > 0.0, "no CPU time counted for a busy loop");
        let before_sleep = thread_cpu_s();
        std::thread::sleep(std::time::Duration::from_millis(200));
        let slept = thread_cpu_s() - before_sleep;
        assert!(slept < 0.1, "{slept} s of CPU counted for a 0.2 s sleep");
    }
}
