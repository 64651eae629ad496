//! What the launcher and a host's daemon say to each other: JSON on the host's two keys
//! (`session::host_commands_key`, `session::host_reports_key`). Sent a few times a run, never
//! on a hot path.

use serde::{Deserialize, Serialize};

/// A command to a host's daemon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum HostCommand {
    /// Open a domain for a run and start its vehicles.
    Start(RunOrder),
    /// SIGKILL vehicle `id`'s process (a scheduled fault).
    Kill {
        /// The run.
        run: String,
        /// The vehicle.
        id: u32,
    },
    /// Start a replacement process for vehicle `id`.
    Restart {
        /// The run.
        run: String,
        /// The vehicle.
        id: u32,
    },
    /// The world has ended: let the vehicles stop, end what did not, clean the domain.
    End {
        /// The run.
        run: String,
    },
}

/// What a host needs to fly its share of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunOrder {
    /// The run's id (the same on every host).
    pub run: String,
    /// The host's name in the run.
    pub host: String,
    /// Vehicles in the whole run.
    pub agents: u32,
    /// The scenario's radio-cell density limit.
    pub cell_capacity: u32,
    /// `lockstep` or `wall`.
    pub clock: String,
    /// The vehicles this host flies, with their start positions (m).
    pub vehicles: Vec<PlacedVehicle>,
    /// The radio cell's side: the sensing range (m).
    pub radio_side_m: f64,
    /// The launcher's link schema (`frame::link_schema`): a host of another build refuses the
    /// run at once instead of refusing every bundle.
    pub link: String,
}

/// A vehicle of a host and where it starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlacedVehicle {
    /// The vehicle.
    pub id: u32,
    /// Its start position (m, ENU).
    pub start_m: [f64; 3],
}

/// A host daemon's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum HostReport {
    /// The run's domain is open and its vehicles started.
    Started {
        /// The run.
        run: String,
        /// The host.
        host: String,
        /// Each vehicle's process id.
        pids: Vec<(u32, u32)>,
    },
    /// The run could not start here.
    Refused {
        /// The run.
        run: String,
        /// The host.
        host: String,
        /// Why, in one line.
        reason: String,
    },
    /// Something a command did (a kill, a restart) or failed to do.
    Said {
        /// The run.
        run: String,
        /// The host.
        host: String,
        /// One line for the launcher's log.
        line: String,
    },
    /// The run has ended on this host.
    Ended(HostEnding),
}

/// What a host reports when its share of a run has ended.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct HostEnding {
    /// The run.
    pub run: String,
    /// The host.
    pub host: String,
    /// Every process it started: role, pid, exit status.
    pub processes: Vec<ProcessRow>,
    /// Shared-memory files of the run's domain left after the clean-up (should be 0).
    pub files_left: usize,
    /// What crossed its link.
    pub link: LinkCounts,
}

/// One process a host started.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ProcessRow {
    /// `agent ID`.
    pub role: String,
    /// Process id.
    pub pid: u32,
    /// Exit status, as `std::process::ExitStatus` prints it.
    pub exit: String,
}

/// What crossed one side of a link, and how long bundles took to come.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LinkCounts {
    /// Frames sent.
    pub frames_out: u64,
    /// Bundles sent.
    pub bundles_out: u64,
    /// Bytes sent (bundles, as put).
    pub bytes_out: u64,
    /// Frames received.
    pub frames_in: u64,
    /// Bundles received.
    pub bundles_in: u64,
    /// Bytes received.
    pub bytes_in: u64,
    /// Bundles refused (another version, cut short, forged).
    pub refused: u64,
    /// Latency of received bundles, from the sender's clock to this one's (µs): median.
    pub latency_p50_us: f64,
    /// The same, 99th percentile.
    pub latency_p99_us: f64,
}

impl LinkCounts {
    /// Both sides' counts added up, latencies from `latencies_us` (all received bundles).
    pub fn with_latencies(mut self, latencies_us: &mut [f64]) -> LinkCounts {
        latencies_us.sort_by(f64::total_cmp);
        let at = |q: f64| {
            if latencies_us.is_empty() {
                f64::NAN
            } else {
                latencies_us[((latencies_us.len() - 1) as f64 * q).round() as usize]
            }
        };
        self.latency_p50_us = at(0.5);
        self.latency_p99_us = at(0.99);
        self
    }
}
