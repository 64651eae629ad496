//! The `swarm` command's library: argument handling and the commands it wires together.
//! The logic of each command lives in the crates it calls; this crate stays thin.

pub mod cli;
pub mod faults;
pub mod host_cmd;
pub mod outcome;
pub mod overrides;
pub mod plan_cmd;
pub mod process_cmds;
pub mod rogue;
pub mod run_cmd;
pub mod scenario_cmd;
pub mod scenario_table;
pub mod sweep;
