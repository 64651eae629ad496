//! `swarm replay RUN_DIR`: a recorded run's `flight.mcap` served to Foxglove through the live
//! view's server (docs/VIEWING.md), in simulated time scaled by a speed factor, so that any run
//! of a sweep can be looked at after the fact.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::live::{LiveChannel, LiveError, LiveServer};
use crate::recorder::recording::MCAP_FILE;

/// Why a replay could not run.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording could not be read.
    #[error("{path}: {reason}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The server could not start.
    #[error(transparent)]
    Live(#[from] LiveError),
}

/// What a replay served.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayStats {
    /// Messages published.
    pub messages: u64,
    /// Simulated time of the last one (s).
    pub sim_s: f64,
    /// Messages dropped for slow viewers.
    pub dropped: u64,
    /// Whether it was stopped before the end.
    pub interrupted: bool,
}

/// The recording of run directory `dir` (or `dir` itself when it names a file).
pub fn recording_path(dir: &Path) -> PathBuf {
    if dir.is_dir() {
        dir.join(MCAP_FILE)
    } else {
        dir.to_path_buf()
    }
}

/// The channels of a recording, as the live view advertises them: every channel record, with
/// or without messages, so that a replay advertises what the live run did. Records that cannot
/// be read (a file cut off by a hard kill) end the scan.
fn channels(bytes: &[u8], path: &Path) -> Result<Vec<LiveChannel>, ReplayError> {
    let records =
        mcap::read::ChunkFlattener::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
            .map_err(|e| ReplayError::Read {
                path: path.to_path_buf(),
                reason: format!("not an MCAP recording: {e}"),
            })?;
    let mut schemas = BTreeMap::new();
    let mut found = BTreeMap::new();
    for record in records {
        let Ok(record) = record else { break };
        match record {
            mcap::records::Record::Schema { header, data } => {
                schemas.insert(
                    header.id,
                    (header.name, String::from_utf8_lossy(&data).into_owned()),
                );
            }
            mcap::records::Record::Channel(c) => {
                let (schema_name, schema) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                found.entry(c.id).or_insert_with(|| LiveChannel {
                    id: u32::from(c.id),
                    latched: c.topic.starts_with("/scene/"),
                    topic: c.topic,
                    schema_name,
                    schema,
                });
            }
            _ => {}
        }
    }
    Ok(found.into_values().collect())
}

fn stream<'a>(bytes: &'a [u8], path: &Path) -> Result<mcap::MessageStream<'a>, ReplayError> {
    mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into()).map_err(|e| {
        ReplayError::Read {
            path: path.to_path_buf(),
            reason: format!("not an MCAP recording: {e}"),
        }
    })
}

/// Serves the recording of `dir` on `address` at `speed` × simulated time: waits until a
/// viewer connects (or `stop`), then publishes every message when its time comes. `ready` is
/// called with the address once the server listens.
pub fn replay(
    dir: &Path,
    address: &str,
    speed: f64,
    stop: &AtomicBool,
    ready: impl FnOnce(SocketAddr),
) -> Result<ReplayStats, ReplayError> {
    let path = recording_path(dir);
    let bytes = std::fs::read(&path).map_err(|e| ReplayError::Read {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    let server = LiveServer::start(address, channels(&bytes, &path)?)?;
    ready(server.address());
    while server.viewers() == 0 && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
    // Give the viewer a moment to subscribe after the advertisement.
    std::thread::sleep(Duration::from_millis(300));
    let start = Instant::now();
    let mut stats = ReplayStats {
        messages: 0,
        sim_s: 0.0,
        dropped: 0,
        interrupted: false,
    };
    for m in stream(&bytes, &path)? {
        let Ok(m) = m else { break };
        if stop.load(Ordering::Relaxed) {
            stats.interrupted = true;
            break;
        }
        let due = Duration::from_secs_f64(m.log_time as f64 / 1e9 / speed);
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        server.publish(u32::from(m.channel.id), m.log_time, &m.data);
        stats.messages += 1;
        stats.sim_s = m.log_time as f64 / 1e9;
    }
    // Let the viewers' queues drain before the server closes them.
    std::thread::sleep(Duration::from_millis(500));
    stats.dropped = server.dropped();
    Ok(stats)
}
