//! The operating-system plumbing every urban-swarm process shares, apart from the contract in
//! `config`: how a process takes part in a run, not what the run's messages mean.
//!
//! - [`transport`]: one run's iceoryx2 node and the ports of its services, opened with the
//!   settings `config::services` fixes for each kind;
//! - [`process_watch`]: a pidfd per vehicle process, so the world sees a process end without
//!   listing iceoryx2's node files;
//! - [`open_files`]: the open-file limit a run of N vehicles needs, and raising it;
//! - [`files`]: writing a file whole or not at all (a temporary file and a rename);
//! - [`cpu_time`]: the calling thread's CPU time, for costs measured apart from waiting.

pub mod cpu_time;
pub mod files;
pub mod open_files;
pub mod process_watch;
pub mod transport;
