//! What a bridge's threads share: the domain they work in, their start and stop, and how a
//! bundle is put and taken on a link.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use config::ipc::RunLimits;
use zenoh::Wait;

use crate::control::LinkCounts;
use crate::frame::{Bundle, Frame, check_encoding, now_ns, read_bundle};
use crate::link_stats::LinkStats;

/// Bundles held between Zenoh's threads and a bridge's loop.
pub(crate) const CHANNEL_CAPACITY: usize = 8_192;

/// The iceoryx2 domain a bridge works in: a run id (its services' prefix), root and limits.
#[derive(Debug, Clone)]
pub struct Domain {
    /// The domain's run id.
    pub run: String,
    /// Its iceoryx2 root.
    pub root: String,
    /// The limits its services are made with (the world's, so a bridge never runs short).
    pub limits: RunLimits,
}

/// One thread's work: given the stop flag, the link's counts and a channel to say it is
/// ready (or why it could not start).
pub(crate) type BridgeJob = Box<
    dyn FnOnce(Arc<AtomicBool>, LinkStats, mpsc::Sender<Result<(), String>>) -> Result<(), String> + Send,
>;

/// A bridge's threads and their counts.
pub struct BridgeThreads {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<Result<(), String>>>,
    stats: LinkStats,
}

impl BridgeThreads {
    /// Starts `jobs` (each given the stop flag, the stats and a channel to say it is ready or
    /// why it could not start) and waits until every one is ready.
    pub(crate) fn start(jobs: Vec<BridgeJob>) -> Result<BridgeThreads, String> {
        let stop = Arc::new(AtomicBool::new(false));
        let stats = LinkStats::default();
        let (tx, rx) = mpsc::channel();
        let mut threads = Vec::new();
        let count = jobs.len();
        for job in jobs {
            let (stop, stats, tx) = (stop.clone(), stats.clone(), tx.clone());
            threads.push(std::thread::spawn(move || {
                let said = tx.clone();
                let result = job(stop, stats, tx);
                if let Err(e) = &result {
                    let _ = said.send(Err(e.clone()));
                }
                result
            }));
        }
        let mut bridge = BridgeThreads { stop, threads, stats };
        for _ in 0..count {
            match rx.recv_timeout(Duration::from_secs(30)) {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    bridge.stop();
                    return Err(e);
                }
                Err(_) => {
                    bridge.stop();
                    return Err("a bridge thread did not start within 30 s".into());
                }
            }
        }
        Ok(bridge)
    }

    /// Stops the threads; what crossed, and the first error a thread ended with.
    pub fn stop(&mut self) -> (LinkCounts, Option<String>) {
        self.stop.store(true, Ordering::Relaxed);
        let mut first = None;
        for t in self.threads.drain(..) {
            match t.join() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    first.get_or_insert(e);
                }
                Err(_) => {
                    first.get_or_insert("a bridge thread panicked".to_string());
                }
            }
        }
        (self.stats.counts(), first)
    }

    /// Why a thread has stopped by itself (an error, a panic), if one has; the bridge no longer
    /// carries everything once one has.
    pub fn failed(&mut self) -> Option<String> {
        let i = self.threads.iter().position(JoinHandle::is_finished)?;
        let why = match self.threads.swap_remove(i).join() {
            Ok(Ok(())) => "a bridge thread ended".to_string(),
            Ok(Err(e)) => e,
            Err(_) => "a bridge thread panicked".to_string(),
        };
        Some(why)
    }

    /// What crossed so far.
    pub fn counts(&self) -> LinkCounts {
        self.stats.counts()
    }
}

impl Drop for BridgeThreads {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The frames of a received bundle, checked and counted; `None` (counted, said once in the
/// log) for a bundle of another version, cut short or forged.
pub(crate) fn checked_frames<'a>(
    sample: &zenoh::sample::Sample,
    bytes: &'a [u8],
    stats: &LinkStats,
    from: &str,
) -> Option<Vec<Frame<'a>>> {
    match check_encoding(sample.encoding()).and_then(|()| read_bundle(bytes)) {
        Ok((sent_ns, frames)) => {
            stats.received(frames.len(), bytes.len(), sent_ns);
            Some(frames)
        }
        Err(e) => {
            stats.refused();
            tracing::warn!("refused a bundle from {from}: {e}");
            None
        }
    }
}

/// Puts `bundle` on `publisher` if it holds a frame, stamped with the time, and counts it.
pub(crate) fn put_bundle(
    publisher: &zenoh::pubsub::Publisher<'_>,
    bundle: &mut Bundle,
    stats: &LinkStats,
) -> Result<(), String> {
    if bundle.is_empty() {
        return Ok(());
    }
    let frames = bundle.len();
    let bytes = bundle.seal(now_ns());
    let n = bytes.len();
    publisher
        .put(bytes.to_vec())
        .wait()
        .map_err(|e| format!("Zenoh: cannot put on {}: {e}", publisher.key_expr()))?;
    stats.sent(frames, n);
    Ok(())
}
