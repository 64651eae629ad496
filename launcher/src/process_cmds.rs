//! `swarm world` and `swarm agent`: the two kinds of process `swarm run` starts. A user rarely
//! starts them by hand, but can (to attach a debugger to one agent, say).

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use agent::runtime::{AgentArgs, AgentExit, run_agent};
use clap::Args;
use config::world_lines::WorldLine;
use world::runtime::{AgentOrder, FaultOrders, WorldArgs, WorldError, run_world};

use crate::outcome::{CliError, EXIT_BAD_INPUT, EXIT_MISSION_FAILED};
use crate::overrides::{Overrides, effective_scenario};

/// Flags of `swarm world`.
#[derive(Debug, Clone, Args)]
pub struct WorldFlags {
    /// The scenario file.
    #[arg(long)]
    pub scenario: PathBuf,
    /// Run id (letters, digits, '-', '_').
    #[arg(long)]
    pub run: String,
    /// iceoryx2 root directory of the run (absolute, ending in '/').
    #[arg(long)]
    pub root: String,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Lockstep pacing: at most X simulated seconds per wall second.
    #[arg(long, value_name = "X")]
    pub speed: Option<f64>,
    /// Scheduled kills, ID@T (T in simulated seconds), comma-separated.
    #[arg(long, value_delimiter = ',', value_parser = crate::faults::parse_kill)]
    pub kill: Vec<crate::faults::Kill>,
    /// Scheduled restarts, ID@T, comma-separated.
    #[arg(long, value_delimiter = ',', value_parser = crate::faults::parse_kill)]
    pub restart: Vec<crate::faults::Kill>,
    /// Do not write `flight.mcap`.
    #[arg(long)]
    pub no_mcap: bool,
    /// Serve the recording live to Foxglove on this address.
    #[arg(long, value_name = "ADDR")]
    pub live: Option<String>,
    /// Lockstep synchronisation (the flight is the same either way).
    #[arg(long, value_enum, default_value_t = BarrierFlag::Window)]
    pub barrier: BarrierFlag,
    /// Vehicles that fly on other hosts (`swarm run --hosts`): their departures come from the
    /// relay, not from this host's node list. Comma-separated ids.
    #[arg(long, value_delimiter = ',')]
    pub remote_agents: Vec<u32>,
    /// Scenario overrides.
    #[command(flatten)]
    pub overrides: Overrides,
}

/// How the lockstep world synchronises the agents (docs/ARCHITECTURE.md, "One lockstep tick").
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BarrierFlag {
    /// Windows of ticks up to the next tick at which anything sent could be heard.
    Window,
    /// A barrier at every tick: every agent waits for every other at every tick.
    PerTick,
}

/// Flags of `swarm agent`.
#[derive(Debug, Clone, Args)]
pub struct AgentFlags {
    /// Run id.
    #[arg(long)]
    pub run: String,
    /// iceoryx2 root directory of the run.
    #[arg(long)]
    pub root: String,
    /// Vehicle id.
    #[arg(long)]
    pub id: u32,
    /// Vehicles in the run.
    #[arg(long)]
    pub agents: usize,
    /// Vehicles one radio cell may hold (the scenario's density limit; default: no limit
    /// below the swarm).
    #[arg(long, value_name = "K")]
    pub cell_capacity: Option<usize>,
    /// The run's clock mode (sizes the radio buffers; the agent stops with an error if the
    /// run's is the other).
    #[arg(long, value_enum, default_value = "lockstep")]
    pub clock: crate::overrides::ClockFlag,
}

/// A flag set by SIGINT or SIGTERM (every `swarm` process installs it once).
pub fn stop_flag() -> Result<Arc<AtomicBool>, CliError> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)).map_err(|e| CliError {
        message: format!("cannot install the signal handler: {e}"),
        code: 1,
    })?;
    Ok(stop)
}

/// Runs the world process; progress goes to stdout as `progress` lines for the launcher.
pub fn world(flags: &WorldFlags) -> Result<(), CliError> {
    let scenario = effective_scenario(&flags.scenario, &flags.overrides).map_err(|e| CliError {
        message: e.to_string(),
        code: EXIT_BAD_INPUT,
    })?;
    if let Some(x) = flags.speed
        && !(x.is_finite() && x > 0.0)
    {
        return Err(CliError {
            message: format!("--speed {x}: must be a number greater than zero"),
            code: EXIT_BAD_INPUT,
        });
    }
    let stop = stop_flag()?;
    // Safety: getppid has no preconditions.
    let parent = unsafe { libc::getppid() };
    let args = world_args(flags, scenario);
    let outcome = run_world(
        &args,
        &stop,
        |p| {
            // The launcher reads these; if it is gone the run goes on and ends cleanly.
            let _ = writeln!(std::io::stdout(), "{}", WorldLine::Progress(*p));
        },
        |line| {
            // The launcher acts on these lines at once: flush so it sees them before we wait.
            let mut out = std::io::stdout();
            let _ = writeln!(out, "{line}");
            let _ = out.flush();
        },
    )
    .map_err(|e| {
        let bad_input = matches!(
            e,
            WorldError::Plan(_) | WorldError::Recorder(world::recorder::RecorderError::Live(_))
        );
        let code = if bad_input { EXIT_BAD_INPUT } else { 1 };
        CliError {
            message: format!("world: {e}"),
            code,
        }
    });
    if parent_gone(parent, stop.load(Ordering::Relaxed)) {
        // The launcher is gone, so nobody else will clean the run's shared memory.
        clean_up_orphaned_run(&flags.run, &flags.root);
    }
    let outcome = outcome?;
    if outcome.success {
        Ok(())
    } else {
        Err(CliError::exit(EXIT_MISSION_FAILED))
    }
}

/// The world's arguments: the scenario with the launcher's flags, the timeouts for its size.
fn world_args(flags: &WorldFlags, scenario: config::Scenario) -> WorldArgs {
    let count = scenario.vehicles.count as usize;
    let orders = |kills: &[crate::faults::Kill]| {
        kills
            .iter()
            .map(|k| AgentOrder {
                id: k.id,
                at_s: k.at_s,
            })
            .collect()
    };
    WorldArgs {
        scenario,
        run: flags.run.clone(),
        root: flags.root.clone(),
        out_dir: flags.out.clone(),
        speed: flags.speed,
        timeouts: config::ipc::RunTimeouts::for_agents(count),
        faults: FaultOrders {
            kills: orders(&flags.kill),
            restarts: orders(&flags.restart),
        },
        mcap: !flags.no_mcap,
        live: flags.live.clone(),
        lookahead: flags.barrier == BarrierFlag::Window,
        remote_agents: flags.remote_agents.clone(),
    }
}

/// Waits (at most 3 s) for the run's agents to exit, then removes its shared memory. Several
/// orphans may do it at once: a file another has removed is no failure.
fn clean_up_orphaned_run(run: &str, root: &str) {
    let deadline = std::time::Instant::now() + Duration::from_secs(3);
    if let Ok(config) = config::ipc::run_config(run, root, config::ipc::RunLimits::for_agents(1)) {
        while std::time::Instant::now() < deadline {
            let nodes = plumbing::transport::list_agent_nodes(&config, true).unwrap_or_default();
            if nodes.iter().all(|n| !n.alive) {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    let mut outcome = config::ipc::remove_run_files(run, root);
    for _ in 0..3 {
        if outcome.is_ok() {
            break;
        }
        outcome = config::ipc::remove_run_files(run, root);
    }
    match outcome {
        Ok(n) => tracing::info!("parent gone: removed {n} shared-memory files of run {run}"),
        Err(e) => tracing::warn!("parent gone: could not clean run {run}: {e}"),
    }
}

/// Runs one agent process; an agent whose parent died (a `swarm host` killed with SIGKILL)
/// removes its domain's shared memory once the last vehicle of it has gone.
pub fn agent(flags: &AgentFlags) -> Result<(), CliError> {
    // Safety: getppid has no preconditions.
    let parent = unsafe { libc::getppid() };
    let stop = stop_flag()?;
    let outcome = fly_agent(flags, &stop);
    if parent_gone(parent, stop.load(Ordering::Relaxed)) {
        clean_up_orphaned_run(&flags.run, &flags.root);
    }
    outcome
}

/// Whether `parent`, this process's parent when it started, has died or is dying.
/// `signalled`: this process was stopped by a signal, which may be the parent-death signal
/// (`PR_SET_PDEATHSIG`).
///
/// That signal comes when the parent's main thread exits, while its other threads may still
/// be running down and this process is still theirs (`getppid` unchanged): a daemon killed
/// with SIGKILL was missed so about one time in seven. The kernel marks the exited main thread
/// a zombie right after it signals, so a signalled process looks a little longer (at most
/// 100 ms, only when signalled) before it takes its parent for alive.
fn parent_gone(parent: i32, signalled: bool) -> bool {
    let looks = if signalled { 10 } else { 1 };
    (0..looks).any(|look| {
        if look > 0 {
            std::thread::sleep(Duration::from_millis(10));
        }
        // Safety: getppid has no preconditions.
        (unsafe { libc::getppid() }) != parent || plumbing::process_watch::is_ending(parent)
    })
}

/// Flies one agent to the end of the run.
fn fly_agent(flags: &AgentFlags, stop: &Arc<AtomicBool>) -> Result<(), CliError> {
    let timeouts = config::ipc::RunTimeouts::for_agents(flags.agents);
    let args = AgentArgs {
        run: flags.run.clone(),
        root: flags.root.clone(),
        id: flags.id,
        agents: flags.agents,
        cell_capacity: flags.cell_capacity.unwrap_or(flags.agents),
        clock: flags.clock.into(),
        join_timeout: timeouts.join,
        world_timeout: timeouts.world,
    };
    match run_agent(&args, stop) {
        Ok(AgentExit::Stopped | AgentExit::Interrupted) => Ok(()),
        Ok(AgentExit::WorldLost) => Err(CliError {
            message: format!("agent {}: the world went silent", flags.id),
            code: 1,
        }),
        Err(e) => {
            // A full radio cell stops the whole run: the launcher acts on this exit code, and
            // says why in one line from the first agent that found it (several may at once).
            let full = matches!(
                e,
                agent::runtime::AgentRunError::Radio(agent::radio::link::RadioLinkError::CellFull { .. })
            );
            if !full {
                return Err(CliError {
                    message: e.to_string(),
                    code: 1,
                });
            }
            let said = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(cell_full_file(&flags.root))
                .and_then(|mut f| std::io::Write::write_all(&mut f, e.to_string().as_bytes()));
            let message = match said {
                Ok(()) => String::new(),
                Err(io) if io.kind() == std::io::ErrorKind::AlreadyExists => String::new(),
                Err(_) => e.to_string(),
            };
            Err(CliError {
                message,
                code: EXIT_CELL_FULL,
            })
        }
    }
}

/// An agent's exit when its radio cell holds more vehicles than the scenario's density limit.
pub const EXIT_CELL_FULL: u8 = 4;

/// Where the first agent to find its radio cell full writes why, for the launcher to say.
pub fn cell_full_file(root: &str) -> std::path::PathBuf {
    std::path::Path::new(root).join("cell_full.txt")
}
