//! Counting what crosses a link, shared by a bridge's two threads.

use std::sync::{Arc, Mutex};

use crate::control::LinkCounts;
use crate::frame::now_ns;

/// Latencies kept per side: enough for percentiles of a long run, bounded in memory.
const LATENCIES_KEPT: usize = 1 << 20;

/// Counts and latencies of one side of a link, behind a lock (a bridge's threads update them
/// once per bundle, not per frame).
#[derive(Debug, Default, Clone)]
pub struct LinkStats {
    inner: Arc<Mutex<(LinkCounts, Vec<f64>)>>,
}

impl LinkStats {
    /// A bundle of `frames` frames, `bytes` long, put.
    pub fn sent(&self, frames: u32, bytes: usize) {
        if let Ok(mut g) = self.inner.lock() {
            g.0.frames_out += u64::from(frames);
            g.0.bundles_out += 1;
            g.0.bytes_out += bytes as u64;
        }
    }

    /// A bundle of `frames` frames, `bytes` long, sent at `sent_ns`, received now.
    pub fn received(&self, frames: usize, bytes: usize, sent_ns: u64) {
        let latency_us = now_ns().saturating_sub(sent_ns) as f64 / 1e3;
        if let Ok(mut g) = self.inner.lock() {
            g.0.frames_in += frames as u64;
            g.0.bundles_in += 1;
            g.0.bytes_in += bytes as u64;
            if g.1.len() < LATENCIES_KEPT {
                g.1.push(latency_us);
            }
        }
    }

    /// A bundle refused.
    pub fn refused(&self) {
        if let Ok(mut g) = self.inner.lock() {
            g.0.refused += 1;
        }
    }

    /// The counts so far, with the latencies' percentiles.
    pub fn counts(&self) -> LinkCounts {
        match self.inner.lock() {
            Ok(mut g) => {
                let counts = g.0;
                counts.with_latencies(&mut g.1)
            }
            Err(_) => LinkCounts::default(),
        }
    }
}
