//! The open-file limit a run needs. iceoryx2 keeps a file open for every shared segment it maps
//! and for every service's config, dynamic and port-tag files, so the world, which holds ports
//! on every vehicle's services, keeps a number of open files that grows with the swarm, and one
//! more a vehicle for the pidfd it watches the vehicle's process by (`process_watch`). The
//! measured figures, and the swarm sizes at which the usual soft and hard limits are passed,
//! are in docs/PERFORMANCE.md, "Open files"; the constants below leave room above them.

/// Open files the world keeps per vehicle: the measured figure with some room, plus the pidfd.
pub const WORLD_FILES_PER_AGENT: u64 = 19;

/// Open files the world keeps whatever the swarm's size, with room: libraries, logs, its own
/// services.
pub const WORLD_FILES_BASE: u64 = 256;

/// The open files a run of `agents` vehicles needs in its largest process, the world.
pub fn files_needed(agents: usize) -> u64 {
    WORLD_FILES_BASE + WORLD_FILES_PER_AGENT * agents as u64
}

/// This process's open-file limits: (soft, hard).
pub fn open_file_limits() -> (u64, u64) {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // Safety: `limit` is a valid, writable rlimit; getrlimit only writes it.
    if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) } != 0 {
        return (0, 0);
    }
    (limit.rlim_cur, limit.rlim_max)
}

/// Raises this process's open-file limit to at least `needed`, so that the processes it starts
/// inherit it: the soft limit up to the hard one, and the hard one too where the process may
/// (as root). Returns the soft limit now in force, or one line naming both limits and what to
/// do when it cannot reach `needed`.
pub fn ensure_open_files(needed: u64) -> Result<u64, String> {
    let (soft, hard) = open_file_limits();
    if soft >= needed {
        return Ok(soft);
    }
    let wanted = libc::rlimit {
        rlim_cur: needed,
        rlim_max: hard.max(needed),
    };
    // Safety: `wanted` is a valid rlimit; setrlimit only reads it, and leaves the limits as they
    // were when it fails.
    if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &wanted) } == 0 {
        return Ok(needed);
    }
    Err(format!(
        "this run needs about {needed} open files (iceoryx2 keeps one per shared segment, about \
         {WORLD_FILES_PER_AGENT} a vehicle in the world), but the limit is {soft} (hard {hard}) and \
         cannot be raised from here: raise it with `ulimit -Hn {needed}` as root, or in \
         /etc/security/limits.conf"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_need_within_the_limits_is_met_and_one_past_any_limit_is_refused_by_name() {
        let (soft, hard) = open_file_limits();
        assert!(soft > 0 && hard >= soft, "limits {soft} / {hard}");
        assert_eq!(ensure_open_files(soft), Ok(soft));
        assert_eq!(ensure_open_files(16), Ok(soft), "never lowered");
        // 2^40 files is past the kernel's nr_open even for root: refused, limits unchanged.
        let e = ensure_open_files(1 << 40).unwrap_err();
        assert!(
            e.contains("1099511627776 open files") && e.contains(&format!("hard {hard}")),
            "{e}"
        );
        assert_eq!(open_file_limits(), (soft, hard));
        assert_eq!(files_needed(1024), 256 + 19 * 1024);
    }
}
