//! Watching the vehicles' processes for their end without reading iceoryx2's node files.
//!
//! iceoryx2 tells a dead node from a live one by reading every node's files of the run
//! (`Node::list`), most of it parsing and formatting each node's configuration, at a cost that
//! grows with the swarm (docs/PERFORMANCE.md, "The world's cost"). The world used to pay for
//! that every time a lockstep tick was slow, which in a large swarm is every tick. A pidfd (Linux 5.3 and later) becomes readable
//! when its process ends, zombie or reaped, and is never confused by a reused PID, so one `poll`
//! over the swarm's pidfds says whether any vehicle has ended; only then does the world list
//! the nodes, to learn which one and to clean up after it.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

/// One pidfd per vehicle id, for those whose process is watched.
pub struct ProcessWatch {
    fds: Vec<Option<OwnedFd>>,
    /// Reused by every poll: the watched fds in id order.
    polled: Vec<libc::pollfd>,
}

impl ProcessWatch {
    /// A watch over `vehicles` ids, none watched yet.
    pub fn new(vehicles: usize) -> ProcessWatch {
        ProcessWatch {
            fds: (0..vehicles).map(|_| None).collect(),
            polled: Vec::with_capacity(vehicles),
        }
    }

    /// Starts watching vehicle `id`'s process `pid`; whether it could (not where the kernel has
    /// no pidfds, the process is already gone, or `id` is out of range).
    pub fn watch(&mut self, id: u32, pid: i32) -> bool {
        let Some(slot) = self.fds.get_mut(id as usize) else {
            return false;
        };
        *slot = pidfd_open(pid);
        slot.is_some()
    }

    /// Stops watching vehicle `id` (lost, or about to be replaced by a new process).
    pub fn forget(&mut self, id: u32) {
        if let Some(slot) = self.fds.get_mut(id as usize) {
            *slot = None;
        }
    }

    /// Whether vehicle `id`'s process is watched.
    pub fn is_watched(&self, id: u32) -> bool {
        self.fds.get(id as usize).is_some_and(Option::is_some)
    }

    /// Whether any watched process has ended (or the poll itself failed, so the caller looks
    /// the slow way).
    pub fn any_ended(&mut self) -> bool {
        self.polled.clear();
        self.polled
            .extend(self.fds.iter().flatten().map(|fd| libc::pollfd {
                fd: fd.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            }));
        if self.polled.is_empty() {
            return false;
        }
        // Safety: `polled` is a valid array of `len` pollfds, each naming an fd this watch owns;
        // a zero timeout makes poll return at once.
        let ready = unsafe { libc::poll(self.polled.as_mut_ptr(), self.polled.len() as libc::nfds_t, 0) };
        ready != 0
    }
}

/// Whether process `pid` has ended or is ending: gone, reaped or not, or its main thread has
/// exited while other threads still run down (a process killed with SIGKILL, seen mid-exit).
///
/// A child started with `PR_SET_PDEATHSIG` is signalled when the *thread* that started it
/// exits, and is handed to another thread of the same process if one is still alive, so
/// `getppid` can still name a parent that is already dying. Our processes start their children
/// from the main thread, and in Rust the main thread ends only with the whole process, so a
/// main thread that has exited (the kernel shows it as a zombie) is a parent that is going.
pub fn is_ending(pid: i32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The command name in parentheses may hold spaces and ')': the state follows the last.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_none_or(|state| state == "Z" || state == "X"),
        Err(_) => true,
    }
}

/// A pidfd for `pid`, or `None` where the kernel has none or the process is gone.
fn pidfd_open(pid: i32) -> Option<OwnedFd> {
    if pid <= 0 {
        return None;
    }
    // Safety: pidfd_open takes a pid and flags and returns a new fd or -1; nothing is borrowed.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid, 0) };
    let fd = i32::try_from(fd).ok().filter(|&fd| fd >= 0)?;
    // Safety: `fd` was just returned by pidfd_open, so it is open and owned by no one else.
    Some(unsafe { OwnedFd::from_raw_fd(fd) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::{Child, Command, Stdio};

    /// A child that lives 30 s unless killed.
    fn sleeper() -> Child {
        Command::new("sleep")
            .arg("30")
            .stdin(Stdio::null())
            .spawn()
            .unwrap()
    }

    /// Waits until `pid` has exited and is not yet reaped.
    fn wait_until_zombie(pid: u32) {
        while std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| !s.contains(") Z ")) {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }

    #[test]
    fn a_process_that_ends_is_seen_ended_and_a_live_one_is_not() {
        let mut live = sleeper();
        let mut short = Command::new("true").spawn().unwrap();
        let mut watch = ProcessWatch::new(3);
        assert!(watch.watch(0, live.id() as i32));
        assert!(!watch.any_ended(), "a sleeping process is not ended");
        assert!(watch.watch(2, short.id() as i32));
        assert!(watch.is_watched(2) && !watch.is_watched(1));
        // Not reaped yet: a zombie has ended too.
        wait_until_zombie(short.id());
        assert!(
            watch.any_ended(),
            "an exited process is ended before it is reaped"
        );
        short.wait().unwrap();
        assert!(watch.any_ended(), "and after");
        watch.forget(2);
        assert!(!watch.any_ended(), "forgotten, only the live one is watched");
        live.kill().unwrap();
        live.wait().unwrap();
        assert!(watch.any_ended(), "a killed process is ended");
    }

    #[test]
    fn a_live_process_is_not_ending_and_a_dead_or_unknown_one_is() {
        let mut child = sleeper();
        let pid = child.id() as i32;
        assert!(!is_ending(pid), "a sleeping process is not ending");
        assert!(!is_ending(std::process::id() as i32), "nor is this one");
        child.kill().unwrap();
        // Not reaped yet: a zombie is ending.
        wait_until_zombie(child.id());
        assert!(is_ending(pid), "a zombie is ending");
        child.wait().unwrap();
        assert!(is_ending(pid), "a reaped process is gone");
        assert!(is_ending(-1) && is_ending(i32::MAX), "no such process");
    }

    #[test]
    fn nothing_watched_is_nothing_ended_and_bad_ids_are_refused() {
        let mut watch = ProcessWatch::new(1);
        assert!(!watch.any_ended());
        assert!(!watch.watch(5, std::process::id() as i32), "an id past the swarm");
        assert!(!watch.watch(0, i32::MAX), "no such process");
        assert!(!watch.watch(0, 0), "not a process");
        assert!(!watch.is_watched(0));
    }
}
