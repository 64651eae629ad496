//! One urban-swarm run across several machines (docs/SCALING.md): each host has its own
//! iceoryx2 domain, and only what must cross a host border goes over Zenoh.
//!
//! Modules:
//! - [`session`]: Zenoh sessions (peers, TLS with mutual authentication, access control) and
//!   the run's keys;
//! - [`frame`] and [`plain`]: what crosses, in bundles that keep their order;
//! - [`host_bridge`]: a host's side of a run, in the host's domain;
//! - `interest`: who can hear what (radio cells near each vehicle's latest telemetry);
//! - [`link`]: what a bridge's threads share (their domain, start and stop, bundles put and taken);
//! - [`relay`]: the world's side, in the launcher;
//! - [`daemon`]: `swarm host`, one per machine: it opens a run's domain, starts, kills and
//!   restarts its vehicles, and holds their liveliness tokens;
//! - [`agent_process`]: a vehicle's process as every host (and a single-machine launcher) starts it;
//! - [`cluster`]: the launcher's view of the hosts of one run;
//! - [`control`]: what the launcher and a daemon say to each other;
//! - [`placement`]: which host flies which vehicle.

pub mod agent_process;
pub mod cluster;
pub mod control;
pub mod daemon;
pub mod frame;
pub mod host_bridge;
mod interest;
pub mod link;
mod link_stats;
pub mod placement;
pub mod plain;
pub mod relay;
pub mod session;
