//! One vehicle as an OS process: join the run, get the brief, the plan and the assignment from
//! the world over iceoryx2, then step plant and replanner on the world's clock (lockstep) or on
//! its own (wall), broadcasting on the radio and reporting ground truth on telemetry.
//!
//! Files: [`link`] opens the ports and waits for the brief; [`flying`] is the vehicle in
//! flight, one [`FlyingAgent::step`] per tick; [`clock`] runs the ticks on the world's clock or
//! on the agent's own.

mod clock;
mod flying;
mod link;

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use config::scenario::ClockMode;
use plumbing::transport::{Transport, TransportError};

use crate::radio::link::RadioLinkError;
pub use flying::FlyingAgent;
use link::{Ports, wait_for_brief};

/// How the launcher started this agent.
#[derive(Debug, Clone)]
pub struct AgentArgs {
    /// Run id.
    pub run: String,
    /// iceoryx2 root directory of the run.
    pub root: String,
    /// Vehicle id.
    pub id: u32,
    /// Vehicles in the run (sizes every service's limits; must match the world's).
    pub agents: usize,
    /// Vehicles one radio cell may hold (sizes the radio services; must match the world's).
    pub cell_capacity: usize,
    /// The run's clock mode (sizes the radio buffers; must be the brief's).
    pub clock: ClockMode,
    /// How long to wait with no word from the world for its brief, plan and assignment, and
    /// then for its first tick.
    pub join_timeout: Duration,
    /// How long the world may stay silent before this agent holds and exits.
    pub world_timeout: Duration,
}

/// How an agent's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentExit {
    /// The world said stop.
    Stopped,
    /// The world went silent; the vehicle held position and exited.
    WorldLost,
    /// A termination signal arrived.
    Interrupted,
}

/// Why an agent could not run.
#[derive(Debug, thiserror::Error)]
pub enum AgentRunError {
    /// An iceoryx2 port or node failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The radio could not be opened.
    #[error(transparent)]
    Radio(#[from] RadioLinkError),
    /// The world never sent what the agent needs, nor word that it is still planning.
    #[error("agent {id}: no {what} from the world, and no word from it for {seconds:.0} s")]
    JoinTimeout {
        /// Vehicle id.
        id: u32,
        /// What was missing.
        what: &'static str,
        /// How long it waited.
        seconds: f64,
    },
    /// The agent was started for another clock mode than the run's.
    #[error("agent {id}: started with --clock {given}, but the run's clock is {run}")]
    ClockMismatch {
        /// Vehicle id.
        id: u32,
        /// The mode the agent was started for.
        given: &'static str,
        /// The brief's mode.
        run: &'static str,
    },
    /// A blob from the world did not decode.
    #[error("agent {id}: the world's {what} does not decode: {reason}")]
    BadBlob {
        /// Vehicle id.
        id: u32,
        /// Which blob.
        what: &'static str,
        /// The decoder's message.
        reason: String,
    },
    /// The vehicle itself failed.
    #[error("agent {id}: {source}")]
    Vehicle {
        /// Vehicle id.
        id: u32,
        /// The vehicle's error.
        source: crate::AgentError,
    },
}

/// Runs vehicle `args.id` until the world stops the run, the world is lost, or `stop` is set.
pub fn run_agent(args: &AgentArgs, stop: &AtomicBool) -> Result<AgentExit, AgentRunError> {
    let limits = config::ipc::RunLimits::for_run(args.agents, args.cell_capacity, args.clock);
    let transport = Transport::join_with(&args.run, &args.root, limits, &format!("agent-{}", args.id))?;
    let ports = Ports::open(&transport, args.id)?;
    let Some(brief) = wait_for_brief(args, &transport, &ports, stop)? else {
        return Ok(AgentExit::Interrupted);
    };
    if brief.scenario.clock.mode != args.clock {
        // Its radio cells would be sized for the other mode, and refuse the swarm's ports.
        return Err(AgentRunError::ClockMismatch {
            id: args.id,
            given: args.clock.name(),
            run: brief.scenario.clock.mode.name(),
        });
    }
    let mut agent = FlyingAgent::new(args, transport, ports, brief)?;
    // Ready: the world starts the clock when every agent has reported tick 0.
    agent.report(0, None)?;
    match agent.clock_mode() {
        ClockMode::Lockstep => agent.run_lockstep(stop),
        ClockMode::Wall => agent.run_wall(stop),
    }
}
