//! The iceoryx2 configuration of one run: its own prefix and root, limits sized for the swarm.
//!
//! iceoryx2's defaults (2 publishers, 8 subscribers, 20 nodes per service, no history) are too
//! small for sixteen agents, and a service's limits are fixed by whoever creates it, so every
//! process of a run builds its configuration with [`run_config`] from the same inputs.

use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString};

use crate::scenario::ClockMode;

/// Extra processes beyond the agents that may join a run: world, launcher, restarted agents,
/// tools such as `swarm kill`, and test probes.
pub const EXTRA_PARTICIPANTS: usize = 16;

/// The limits every service of a run is created with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunLimits {
    /// Publishers per service.
    pub max_publishers: usize,
    /// Subscribers per service.
    pub max_subscribers: usize,
    /// Nodes per service.
    pub max_nodes: usize,
    /// Samples a subscriber buffers before the oldest is overwritten, on a service that sets
    /// none (every service of a run sets its own: `ServiceKind::settings`).
    pub subscriber_max_buffer_size: usize,
    /// Notifiers and listeners per event service.
    pub max_event_ports: usize,
    /// Publishers per radio-cell service: the density limit and room for extra ports.
    pub radio_publishers: usize,
    /// Subscribers per radio-cell service: the vehicles of the 3 × 3 cells around it, and room.
    pub radio_subscribers: usize,
    /// Broadcasts a radio subscriber buffers from one sender before the oldest is overwritten.
    pub radio_buffer: usize,
    /// Connections a subscriber keeps to publishers that left with samples it has not read
    /// (iceoryx2's expired connection buffer, one size for every subscriber of a process).
    pub expired_connections: usize,
}

/// Broadcasts a radio subscriber buffers from one sender in lockstep. A vehicle reads its cells
/// at every tick it steps, and no live vehicle starts a window before every other has ended the
/// one before, which holds at most one broadcast tick: so at most two broadcasts of one sender
/// wait between two reads of a live vehicle (the last of the window before and the one of this
/// window). Twice that.
pub const LOCKSTEP_RADIO_BUFFER: usize = 4;

/// Broadcasts a radio subscriber buffers from one sender in wall mode: a reader the machine
/// does not schedule for a while must not lose what was sent meanwhile, so a full second of
/// 40 ms broadcasts.
pub const WALL_RADIO_BUFFER: usize = 32;

impl RunLimits {
    /// Limits for a swarm of `agents` vehicles whose radio cells are unbounded, in wall mode:
    /// what a tool that opens no radio cell asks for.
    pub fn for_agents(agents: usize) -> RunLimits {
        RunLimits::for_run(agents, agents, ClockMode::Wall)
    }

    /// Limits for a swarm of `agents` vehicles whose radio cells hold at most `cell_capacity`
    /// each, under `clock`: a radio-cell service then costs what local density needs, whatever
    /// the swarm.
    ///
    /// In lockstep every vehicle reads its radio cells at every tick and no one runs more than
    /// a window ahead, so a radio subscriber needs only [`LOCKSTEP_RADIO_BUFFER`] broadcasts of
    /// a sender, and a sender that leaves a cell has nothing unread there (it keeps the cell's
    /// publisher until its next broadcast tick, `agent::radio::link`): only vehicles that die
    /// and tools leave with samples unread. In wall mode a reader may fall behind, so both are
    /// sized for the worst: a second of broadcasts, and every publisher of the busiest cell
    /// leaving between two reads.
    pub fn for_run(agents: usize, cell_capacity: usize, clock: ClockMode) -> RunLimits {
        let participants = agents + EXTRA_PARTICIPANTS;
        let radio_publishers = cell_capacity.min(agents) + EXTRA_PARTICIPANTS;
        let (radio_buffer, expired_connections) = match clock {
            ClockMode::Lockstep => (LOCKSTEP_RADIO_BUFFER, EXTRA_PARTICIPANTS),
            ClockMode::Wall => (WALL_RADIO_BUFFER, radio_publishers),
        };
        RunLimits {
            max_publishers: participants,
            max_subscribers: participants,
            max_nodes: participants,
            subscriber_max_buffer_size: WALL_RADIO_BUFFER,
            max_event_ports: participants,
            radio_publishers,
            radio_subscribers: (9 * cell_capacity).min(agents) + EXTRA_PARTICIPANTS,
            radio_buffer,
            expired_connections,
        }
    }

    /// Nodes a service with `ports` ports in all may hold: every process that opens a service
    /// holds one of its ports (a dead one's stay counted until it is cleaned up, as its node
    /// does), so a vehicle's own sensor does not keep a node list for the whole swarm.
    pub fn nodes_for(&self, ports: usize) -> usize {
        ports.min(self.max_nodes)
    }

    /// [`RunLimits::for_run`] for the world process, which reads no radio cell: room on its
    /// subscribers for as many vehicles to die with reports unread as a radio cell allows
    /// publishers, in either mode (one process, so the room costs little).
    pub fn for_world(agents: usize, cell_capacity: usize, clock: ClockMode) -> RunLimits {
        let limits = RunLimits::for_run(agents, cell_capacity, clock);
        RunLimits {
            expired_connections: limits.radio_publishers,
            ..limits
        }
    }
}

/// How long the processes of a run wait for each other; every process derives them from the
/// swarm size so that the world and the agents agree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunTimeouts {
    /// How long the world waits with no agent joining (it waits as long as they keep joining),
    /// an agent for its brief, and an agent with no word from the world before the clock's
    /// first tick (the world says it is still waiting every [`JOIN_HEARTBEAT`]).
    pub join: Duration,
    /// How long the world lets a live agent stay silent before declaring it lost.
    pub silence: Duration,
    /// How long a flying agent waits for the world's next tick before holding and exiting.
    pub world: Duration,
}

impl RunTimeouts {
    /// Timeouts for a swarm of `agents` vehicles.
    pub fn for_agents(agents: usize) -> RunTimeouts {
        let n = agents as f64;
        // Not a ceiling on the whole join, which grows with the swarm: a bound on a stall of it.
        let join = JOIN_STALL;
        // A live agent on an overloaded machine can go unscheduled for a while; dead ones are
        // found by iceoryx2's dead-node detection within milliseconds anyway.
        let silence = Duration::from_secs_f64(2.0 + 0.05 * n);
        // The world may itself wait a whole silence timeout on one slow agent before the next
        // tick, so an agent gives it that and more before deciding the world is gone.
        let world = 2 * silence + Duration::from_secs(3);
        RunTimeouts { join, silence, world }
    }
}

/// How long a join may make no progress: no agent joining for the world; for an agent, no
/// brief (the world plans before it briefs), or no word from the world before the first tick.
pub const JOIN_STALL: Duration = Duration::from_secs(60);

/// How often the world notifies the clock event while the agents wait on it before a tick:
/// from joining the run to the first tick (planning, opening every vehicle's services, waiting
/// for the swarm) and while it waits for a replacement, so that they know it is alive however
/// long that takes.
pub const JOIN_HEARTBEAT: Duration = Duration::from_secs(1);

/// Why a run's iceoryx2 configuration could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RunConfigError {
    /// The run id cannot be part of a file name.
    #[error("run id '{0}' must be 1-64 letters, digits, '-' or '_'")]
    InvalidRunId(String),
    /// The root directory cannot be an iceoryx2 path.
    #[error("iceoryx2 root '{0}' is not a valid absolute path")]
    InvalidRoot(String),
}

/// Whether `run` can serve as a run id (and so inside file and service names).
pub fn is_valid_run_id(run: &str) -> bool {
    (1..=64).contains(&run.len())
        && run
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// The iceoryx2 configuration shared by every process of run `run`.
///
/// The prefix isolates the run's shared memory from every other run; `root` (absolute, ends
/// with '/') holds its service and node files so a finished run can be cleaned by one removal.
pub fn run_config(run: &str, root: &str, limits: RunLimits) -> Result<Config, RunConfigError> {
    if !is_valid_run_id(run) {
        return Err(RunConfigError::InvalidRunId(run.to_string()));
    }
    let mut config = Config::default();
    let prefix = format!("us_{run}_");
    config.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|_| RunConfigError::InvalidRunId(run.to_string()))?;
    let root_path = Path::new(root.as_bytes()).map_err(|_| RunConfigError::InvalidRoot(root.to_string()))?;
    if !root.starts_with('/') {
        return Err(RunConfigError::InvalidRoot(root.to_string()));
    }
    config.global.set_root_path(&root_path);
    // An opener waits this long for a service another process is still creating; iceoryx2's
    // 1 s is too short when hundreds of agents start at once on two cores (HangsInCreation).
    config.global.creation_timeout = Duration::from_secs(30);
    // iceoryx2 by default scans for dead nodes whenever a node is created or dropped (every
    // node of the run) and whenever a service opens (every node of that service): the first
    // two made joining and stopping N agents cost N² node reads, the third a large share of an
    // agent's CPU in a large swarm, as every radio-cell change opens services
    // (docs/PERFORMANCE.md, "Dead-node scans", has the figure). The world removes a dead agent's resources
    // when it sees the node dead (`Transport::agent_nodes(true)`: on a slow lockstep tick,
    // every 100 ms in wall mode, at every kill), a radio publisher recounts after a cleanup
    // before it calls a cell full (`Transport::counted_publisher`), a port refused for a full
    // service is tried again after one (`transport::create_port`), and the launcher removes
    // what a run leaves.
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    config.global.service.cleanup_dead_nodes_on_open = false;

    let ps = &mut config.defaults.publish_subscribe;
    ps.max_publishers = limits.max_publishers;
    ps.max_subscribers = limits.max_subscribers;
    ps.max_nodes = limits.max_nodes;
    ps.subscriber_max_buffer_size = limits.subscriber_max_buffer_size;
    // History lets a late joiner (a restarted agent) read the map and its orders.
    ps.publisher_history_size = limits.subscriber_max_buffer_size;
    // A subscriber keeps the connections of publishers that left while it still had their
    // samples unread, and reserves heap for as many as this buffer allows on every port:
    // iceoryx2's default of 128 came to most of an agent's memory (docs/PERFORMANCE.md, "Memory
    // per agent"). How many can leave so between two reads is in `RunLimits::for_run`.
    ps.subscriber_expired_connection_buffer = limits.expired_connections.max(EXTRA_PARTICIPANTS);
    let ev = &mut config.defaults.event;
    ev.max_listeners = limits.max_event_ports;
    ev.max_notifiers = limits.max_event_ports;
    ev.max_nodes = limits.max_nodes;
    Ok(config)
}

/// Where this user's iceoryx2 roots of runs go: `/dev/shm/urban-swarm-<uid>` where `/dev/shm`
/// is a directory (memory), else `<temp dir>/urban-swarm`. Per user, as iceoryx2 makes the
/// directory owner-and-group only and another user could not add runs to it.
///
/// iceoryx2 keeps its service, node and port-tag files under the root, and creates and syncs
/// port tags whenever a port opens (a vehicle changing radio cell opens four). On a disk file
/// system each sync waits for the journal: thousands of them in the default mission stalled the
/// stepping agent, and with it the lockstep (docs/PERFORMANCE.md has the count). In memory they
/// cost nothing.
pub fn roots_dir() -> std::path::PathBuf {
    let shm = std::path::Path::new("/dev/shm");
    if shm.is_dir() {
        // Safety: getuid has no preconditions and cannot fail.
        let uid = unsafe { libc::getuid() };
        shm.join(format!("urban-swarm-{uid}"))
    } else {
        std::env::temp_dir().join("urban-swarm")
    }
}

/// The iceoryx2 root of run `run` (absolute, ending with '/').
pub fn run_root(run: &str) -> String {
    format!("{}/{run}/", roots_dir().display())
}

/// Removes every file run `run` left in shared memory and its iceoryx2 root directory;
/// returns how many shared-memory files were removed.
///
/// iceoryx2 removes a service's segments with its last port, but keeps a per-prefix
/// management segment; a run's prefix is its own, so everything under it can go once every
/// process of the run has ended (or died).
pub fn remove_run_files(run: &str, root: &str) -> std::io::Result<usize> {
    if !is_valid_run_id(run) {
        return Ok(0);
    }
    let prefix = format!("us_{run}_");
    let mut removed = 0;
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().starts_with(&prefix) {
                // Several orphaned processes of a run clean it at once: a file another has
                // just removed is no failure, and stopping here would leave the rest.
                match std::fs::remove_file(entry.path()) {
                    Ok(()) => removed += 1,
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(e),
                }
            }
        }
    }
    match std::fs::remove_dir_all(root) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
        _ => {}
    }
    Ok(removed)
}

/// Shared-memory files of run `run` that still exist.
pub fn leftover_run_files(run: &str) -> Vec<String> {
    let prefix = format!("us_{run}_");
    let mut left: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    left.retain(|n| n.starts_with(&prefix));
    left.sort();
    left
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_root_is_an_absolute_directory_of_its_own_under_the_roots() {
        let (a, b) = (run_root("r1-2"), run_root("r1-3"));
        assert!(
            a.starts_with('/') && a.ends_with('/'),
            "iceoryx2 wants {a} absolute, a directory"
        );
        assert!(a.starts_with(&format!("{}/", roots_dir().display())));
        assert_ne!(a, b);
        assert!(run_config("r1-2", &a, RunLimits::for_agents(4)).is_ok());
    }

    #[test]
    fn run_config_sets_prefix_root_and_limits_from_swarm_size() {
        let config = run_config("t-1", "/tmp/urban-swarm-test/", RunLimits::for_agents(16)).unwrap();
        assert_eq!(config.global.prefix.as_str(), "us_t-1_");
        assert_eq!(config.defaults.publish_subscribe.max_subscribers, 32);
        assert_eq!(config.defaults.publish_subscribe.max_nodes, 32);
        assert_eq!(config.defaults.event.max_listeners, 32);
        // Wall mode: room for every publisher of the busiest radio cell to leave between two
        // reads.
        let ps = &config.defaults.publish_subscribe;
        assert_eq!(ps.subscriber_expired_connection_buffer, 32);
        let expired = |clock| {
            let limits = RunLimits::for_run(1024, 73, clock);
            let c = run_config("t-2", "/tmp/urban-swarm-test/", limits).unwrap();
            (
                c.defaults.publish_subscribe.subscriber_expired_connection_buffer,
                limits.radio_buffer,
            )
        };
        assert_eq!(expired(ClockMode::Wall), (89, 32));
        // Lockstep: only the dead and tools leave a cell with samples unread.
        assert_eq!(expired(ClockMode::Lockstep), (16, 4));
    }

    /// Several orphaned processes of a run clean it at once: each must finish its pass (the
    /// others' removals are no failure), so nothing is left and every file is counted once.
    #[test]
    fn a_run_cleaned_by_several_processes_at_once_leaves_nothing() {
        const FILES: usize = 400;
        const CLEANERS: usize = 4;
        let run = format!("t-race-{}", std::process::id());
        let root = format!("{}/urban-swarm-test-{run}/", std::env::temp_dir().display());
        std::fs::create_dir_all(format!("{root}nodes")).unwrap();
        std::fs::write(format!("{root}nodes/n"), b"x").unwrap();
        for i in 0..FILES {
            std::fs::write(format!("/dev/shm/us_{run}_{i}"), b"x").unwrap();
        }
        let start = std::sync::Barrier::new(CLEANERS);
        let outcomes: Vec<std::io::Result<usize>> = std::thread::scope(|scope| {
            let cleaners: Vec<_> = (0..CLEANERS)
                .map(|_| {
                    scope.spawn(|| {
                        start.wait();
                        remove_run_files(&run, &root)
                    })
                })
                .collect();
            cleaners.into_iter().map(|c| c.join().unwrap()).collect()
        });
        let removed: usize = outcomes
            .iter()
            .map(|o| *o.as_ref().expect("no cleaner fails"))
            .sum();
        assert_eq!(removed, FILES);
        assert!(leftover_run_files(&run).is_empty());
        assert!(!std::path::Path::new(&root).exists());
    }

    #[test]
    fn run_ids_that_cannot_be_file_names_are_refused() {
        assert!(run_config("a/b", "/tmp/x/", RunLimits::for_agents(4)).is_err());
        assert!(run_config("", "/tmp/x/", RunLimits::for_agents(4)).is_err());
        assert!(run_config("ok", "relative/", RunLimits::for_agents(4)).is_err());
    }
}
