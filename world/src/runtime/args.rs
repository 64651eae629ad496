//! What the launcher tells the world process.

use std::path::PathBuf;

use config::Scenario;
use config::ipc::RunTimeouts;

use super::AgentOrder;

/// How the launcher started the world.
#[derive(Debug, Clone)]
pub struct WorldArgs {
    /// The run's effective scenario (file plus command-line overrides), already validated.
    pub scenario: Scenario,
    /// Run id.
    pub run: String,
    /// iceoryx2 root directory of the run.
    pub root: String,
    /// Where the flight log and summary go.
    pub out_dir: PathBuf,
    /// Lockstep pacing: at most this many simulated seconds per wall second.
    pub speed: Option<f64>,
    /// How long to wait with no agent joining before the join fails (`join`), and how long a
    /// live agent may stay silent before it is declared lost (`silence`).
    pub timeouts: RunTimeouts,
    /// The kills and restarts to inject.
    pub faults: FaultOrders,
    /// Whether to write `flight.mcap` beside the CSV logs.
    pub mcap: bool,
    /// Serve the recording's channels live to Foxglove on this address (needs `mcap`).
    pub live: Option<String>,
    /// Lockstep: issue windows of ticks where no input can arrive between them (the default),
    /// instead of a barrier at every tick; the flight is the same either way.
    pub lookahead: bool,
    /// Vehicles that fly on other hosts (a run across hosts, docs/SCALING.md): the world hears
    /// of their end from its relay's departures, not from this host's node list.
    pub remote_agents: Vec<u32>,
}

/// The faults a run injects, each at a simulated time.
#[derive(Debug, Clone, Default)]
pub struct FaultOrders {
    /// Scheduled kills (SIGKILL).
    pub kills: Vec<AgentOrder>,
    /// Scheduled restarts: a replacement vehicle from the start area.
    pub restarts: Vec<AgentOrder>,
}
