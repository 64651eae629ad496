//! Where lockstep agents meet each other at a broadcast tick inside a window of ticks, without
//! the world (docs/ARCHITECTURE.md, "Windows: fewer barriers, the same flight").
//!
//! A state broadcast at tick b is heard from tick b + 1 on, so no vehicle may step b + 1 before
//! every live vehicle has stepped b. The world's window used to end at every broadcast tick for
//! that; now a window may span several, and at each one inside it the agents wait for each other
//! here. The board is one shared file in the run's iceoryx2 root (memory on Linux, removed with
//! the root): a futex word holding the last tick every live vehicle has reached, and one slot per
//! vehicle with the last tick it stepped, or [`WITHDRAWN`] once the world has lost it.
//!
//! Every slot is read and written sequentially consistent: of two vehicles finishing a tick at
//! once, the later store's reader sees the earlier, so the last one in always sees everyone
//! there and wakes the others; a waiter reads the futex word before it looks, so a release in
//! between makes its futex wait return at once.

use std::fs::OpenOptions;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::ptr::NonNull;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// A slot the world has withdrawn: its vehicle is lost, and no one waits for it.
pub const WITHDRAWN: u64 = u64::MAX;

/// The board's first bytes: "usmeet" and a layout version.
const MAGIC: u64 = u64::from_le_bytes(*b"usmeet\x00\x01");

/// The board's layout in memory; the slots follow it.
#[repr(C)]
struct Header {
    magic: u64,
    slots: u64,
    /// The last tick every live vehicle has stepped (the futex word the waiters sleep on).
    released: AtomicU32,
    reserved: u32,
}

/// Why the board could not be created or opened.
#[derive(Debug, thiserror::Error)]
#[error("peer barrier {path}: {reason}")]
pub struct PeerBarrierError {
    /// The board's file.
    pub path: PathBuf,
    /// What went wrong.
    pub reason: String,
}

/// The run's peer barrier, mapped into this process.
pub struct PeerBarrier {
    base: NonNull<Header>,
    len: usize,
    slots: usize,
}

// Safety: the mapping is shared memory used only through atomics.
unsafe impl Send for PeerBarrier {}
unsafe impl Sync for PeerBarrier {}

impl PeerBarrier {
    /// The board's file in the run's iceoryx2 root `root`.
    pub fn path(root: &str) -> PathBuf {
        Path::new(root).join("peer_barrier")
    }

    /// Creates the board for `slots` vehicles, each at tick 0 (the world, before the swarm joins).
    pub fn create(root: &str, slots: usize) -> Result<PeerBarrier, PeerBarrierError> {
        let path = Self::path(root);
        let fail = |reason: String| PeerBarrierError {
            path: path.clone(),
            reason,
        };
        let len = Self::len_for(slots);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .map_err(|e| fail(format!("cannot create: {e}")))?;
        file.set_len(len as u64)
            .map_err(|e| fail(format!("cannot size to {len} bytes: {e}")))?;
        let board = Self::map(&file, len, slots).map_err(fail)?;
        // Fresh file pages are zero: every slot at tick 0, nothing released.
        let header = board.header();
        // Safety: nobody else maps the file before the world has written its header: agents
        // open it only once the world has briefed them.
        unsafe {
            let h = board.base.as_ptr();
            std::ptr::addr_of_mut!((*h).slots).write(slots as u64);
            std::ptr::addr_of_mut!((*h).magic).write(MAGIC);
        }
        header.released.store(0, Ordering::SeqCst);
        Ok(board)
    }

    /// Opens the board the world created (an agent).
    pub fn open(root: &str) -> Result<PeerBarrier, PeerBarrierError> {
        let path = Self::path(root);
        let fail = |reason: String| PeerBarrierError {
            path: path.clone(),
            reason,
        };
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| fail(format!("cannot open: {e}")))?;
        let file_len = file
            .metadata()
            .map_err(|e| fail(format!("cannot read its size: {e}")))?
            .len() as usize;
        if file_len < size_of::<Header>() {
            return Err(fail(format!("{file_len} bytes, shorter than its header")));
        }
        let head = Self::map(&file, size_of::<Header>(), 0).map_err(&fail)?;
        let (magic, slots) = (head.header().magic, head.header().slots as usize);
        drop(head);
        if magic != MAGIC {
            return Err(fail("not a peer barrier of this version".into()));
        }
        let len = Self::len_for(slots);
        if file_len < len {
            return Err(fail(format!("{file_len} bytes, too short for its {slots} slots")));
        }
        Self::map(&file, len, slots).map_err(fail)
    }

    fn len_for(slots: usize) -> usize {
        size_of::<Header>() + slots * size_of::<AtomicU64>()
    }

    fn map(file: &std::fs::File, len: usize, slots: usize) -> Result<PeerBarrier, String> {
        // Safety: a shared read-write mapping of a file this process has open; the length is
        // checked against the file's before any slot is read.
        let p = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                0,
            )
        };
        if p == libc::MAP_FAILED {
            return Err(format!("cannot map: {}", std::io::Error::last_os_error()));
        }
        let base = NonNull::new(p.cast::<Header>()).ok_or("mapped at address 0")?;
        Ok(PeerBarrier { base, len, slots })
    }

    fn header(&self) -> &Header {
        // Safety: the mapping holds a header and lives as long as `self`.
        unsafe { self.base.as_ref() }
    }

    fn slot_array(&self) -> &[AtomicU64] {
        // Safety: the mapping holds `slots` u64 right after the 8-aligned header.
        unsafe {
            let first = self.base.as_ptr().add(1).cast::<AtomicU64>();
            std::slice::from_raw_parts(first, self.slots)
        }
    }

    /// How many vehicles the board has a slot for.
    pub fn slots(&self) -> usize {
        self.slots
    }

    /// The last tick vehicle `id` stepped, [`WITHDRAWN`] if it is lost; `None` past the swarm.
    pub fn done(&self, id: usize) -> Option<u64> {
        self.slot_array().get(id).map(|s| s.load(Ordering::SeqCst))
    }

    /// The earliest tick a live vehicle has stepped ([`WITHDRAWN`] when none is live).
    pub fn slowest(&self) -> u64 {
        self.slot_array()
            .iter()
            .map(|s| s.load(Ordering::SeqCst))
            .min()
            .unwrap_or(WITHDRAWN)
    }

    /// Vehicle `id` has stepped `tick`; no effect on a withdrawn slot (a vehicle the world lost
    /// that goes on stepping is no longer waited for).
    pub fn step_done(&self, id: usize, tick: u64) {
        if let Some(s) = self.slot_array().get(id) {
            let _ = s.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |v| {
                (v != WITHDRAWN).then_some(tick)
            });
        }
    }

    /// Wakes the waiters when every live vehicle has stepped `tick`.
    pub fn release_if_all_reached(&self, tick: u64) {
        if self.slowest() < tick {
            return;
        }
        let t = tick.min(u64::from(u32::MAX - 1)) as u32;
        if self.header().released.fetch_max(t, Ordering::SeqCst) < t {
            self.wake_all();
        }
    }

    /// The world lost vehicle `id`: no one waits for it any more.
    pub fn withdraw(&self, id: usize) {
        if let Some(s) = self.slot_array().get(id) {
            s.store(WITHDRAWN, Ordering::SeqCst);
            let slowest = self.slowest();
            if slowest != WITHDRAWN {
                self.release_if_all_reached(slowest);
            }
        }
    }

    /// A replacement for vehicle `id` joins, having stepped (as it were) up to `tick`.
    pub fn rejoin(&self, id: usize, tick: u64) {
        if let Some(s) = self.slot_array().get(id) {
            s.store(tick, Ordering::SeqCst);
        }
    }

    /// Waits at most `timeout` until every live vehicle has stepped `tick`; whether they have.
    pub fn wait(&self, tick: u64, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        let released = &self.header().released;
        loop {
            let seen = released.load(Ordering::SeqCst);
            if u64::from(seen) >= tick || self.slowest() >= tick {
                return true;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            let ts = libc::timespec {
                tv_sec: left.as_secs() as libc::time_t,
                tv_nsec: left.subsec_nanos() as libc::c_long,
            };
            // Safety: a futex wait on a 4-aligned word of the shared mapping, with a timeout;
            // it returns at once when the word is no longer `seen`.
            unsafe {
                libc::syscall(
                    libc::SYS_futex,
                    released.as_ptr(),
                    libc::FUTEX_WAIT,
                    seen,
                    &ts as *const libc::timespec,
                    std::ptr::null::<u32>(),
                    0u32,
                );
            }
        }
    }

    fn wake_all(&self) {
        // Safety: a futex wake on a word of the shared mapping.
        unsafe {
            libc::syscall(
                libc::SYS_futex,
                self.header().released.as_ptr(),
                libc::FUTEX_WAKE,
                i32::MAX,
                std::ptr::null::<libc::timespec>(),
                std::ptr::null::<u32>(),
                0u32,
            );
        }
    }
}

impl std::fmt::Debug for PeerBarrier {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PeerBarrier").field("slots", &self.slots).finish()
    }
}

impl Drop for PeerBarrier {
    fn drop(&mut self) {
        // Safety: the mapping this value made, unmapped once.
        unsafe {
            libc::munmap(self.base.as_ptr().cast(), self.len);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root(name: &str) -> String {
        let dir = std::env::temp_dir().join(format!("peer-barrier-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.to_string_lossy().into_owned()
    }

    #[test]
    fn a_tick_is_reached_when_every_live_vehicle_has_stepped_it() {
        let r = root("reach");
        let world = PeerBarrier::create(&r, 3).unwrap();
        let agent = PeerBarrier::open(&r).unwrap();
        assert_eq!(agent.slots(), 3);
        for id in 0..3 {
            agent.step_done(id, 1);
        }
        agent.step_done(0, 2);
        agent.step_done(1, 2);
        assert!(!agent.wait(2, Duration::from_millis(1)));
        assert!(agent.wait(1, Duration::ZERO));
        // Lost: no longer waited for, and its stepping on changes nothing.
        world.withdraw(2);
        agent.step_done(2, 1);
        assert_eq!(world.done(2), Some(WITHDRAWN));
        assert!(agent.wait(2, Duration::ZERO));
        // A replacement is waited for again from where it joins.
        world.rejoin(2, 2);
        agent.step_done(0, 4);
        agent.step_done(1, 4);
        assert!(!agent.wait(4, Duration::from_millis(1)));
        agent.step_done(2, 4);
        assert!(agent.wait(4, Duration::ZERO));
        assert_eq!(agent.done(3), None);
        std::fs::remove_dir_all(&r).unwrap();
    }

    #[test]
    fn the_last_one_in_wakes_a_waiter_and_so_does_a_withdrawal() {
        let r = root("wake");
        let world = PeerBarrier::create(&r, 3).unwrap();
        let waiter = std::thread::spawn({
            let r = r.clone();
            move || {
                let b = PeerBarrier::open(&r).unwrap();
                b.step_done(0, 2);
                let first = b.wait(2, Duration::from_secs(60));
                b.step_done(0, 4);
                let second = b.wait(4, Duration::from_secs(60));
                (first, second)
            }
        });
        let other = PeerBarrier::open(&r).unwrap();
        other.step_done(1, 2);
        other.step_done(2, 2);
        other.release_if_all_reached(2);
        other.step_done(1, 4);
        other.release_if_all_reached(4);
        // Vehicle 2 never steps 4: the world loses it, which releases the others.
        world.withdraw(2);
        assert_eq!(waiter.join().unwrap(), (true, true));
        std::fs::remove_dir_all(&r).unwrap();
    }

    #[test]
    fn a_file_that_is_not_a_board_is_refused_with_its_path() {
        let r = root("bad");
        assert!(
            PeerBarrier::open(&r)
                .unwrap_err()
                .to_string()
                .contains("cannot open")
        );
        std::fs::write(PeerBarrier::path(&r), b"short").unwrap();
        let e = PeerBarrier::open(&r).unwrap_err().to_string();
        assert!(
            e.contains("peer_barrier") && e.contains("shorter than its header"),
            "{e}"
        );
        std::fs::write(PeerBarrier::path(&r), [7u8; 64]).unwrap();
        let e = PeerBarrier::open(&r).unwrap_err().to_string();
        assert!(e.contains("not a peer barrier"), "{e}");
        let mut header = Vec::from(MAGIC.to_le_bytes());
        header.extend(1000u64.to_le_bytes());
        header.extend([0u8; 8]);
        std::fs::write(PeerBarrier::path(&r), &header).unwrap();
        let e = PeerBarrier::open(&r).unwrap_err().to_string();
        assert!(e.contains("too short for its 1000 slots"), "{e}");
        std::fs::remove_dir_all(&r).unwrap();
    }
}
