//! Command-line interface of `swarm`: parsing, dispatch, and turning errors into one line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::outcome::{CliError, DEFAULT_SCENARIO, EXIT_BAD_INPUT, load_scenario_file};
use crate::scenario_cmd::{self, ScenarioAction};

#[derive(Debug, Parser)]
#[command(
    name = "swarm",
    version,
    about = "Sixteen rotorcraft UAVs into a cluttered urban area, as a real distributed system."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly the mission: world and agents as separate processes; writes the run's results.
    Run(crate::run_cmd::RunFlags),
    /// Fly a grid of runs (broadcast period × latency × loss × … × seeds); resumable.
    Sweep(crate::sweep::SweepFlags),
    /// Kill one agent of a live run (SIGKILL), as `--kill` does on a schedule.
    Kill {
        /// Vehicle id.
        id: u32,
        /// The run, when more than one is live.
        #[arg(long)]
        run: Option<String>,
    },
    /// Flood a live run's radio with garbage states, as a hostile local process would.
    Rogue(crate::rogue::RogueFlags),
    /// Remove the shared memory of earlier runs that did not end cleanly.
    Clean,
    /// The daemon of one machine in a run across hosts (`swarm run --hosts`, docs/SCALING.md).
    Host(crate::host_cmd::HostFlags),
    /// The world process (started by `swarm run`).
    World(crate::process_cmds::WorldFlags),
    /// One agent process (started by `swarm run`).
    Agent(crate::process_cmds::AgentFlags),
    /// Check, show or draw a scenario file.
    Scenario {
        #[command(subcommand)]
        action: ScenarioAction,
    },
    /// Serve a recorded run (its flight.mcap) to Foxglove, as `swarm run --live` does live.
    Replay {
        /// The run's output directory (or a flight.mcap file).
        run_dir: PathBuf,
        /// The address to serve on.
        #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8765")]
        live: String,
        /// Simulated seconds per wall second.
        #[arg(long, value_name = "X", default_value_t = 1.0)]
        speed: f64,
    },
    /// Plan every vehicle's reference path; write paths.csv and plan.svg.
    Plan {
        /// The scenario file (TOML).
        file: PathBuf,
        /// Directory for paths.csv and plan.svg.
        #[arg(long, default_value = "plan")]
        out: PathBuf,
    },
}

/// Parses `args` and runs the command; errors are printed as one line on stderr.
pub fn main_with_args(args: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            // clap's first line says what is wrong; its usage block is help, not the error.
            let text = e.render().to_string();
            let first = text
                .lines()
                .next()
                .unwrap_or("invalid arguments")
                .trim_start_matches("error: ");
            eprintln!("error: {first} (see 'swarm --help')");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if !e.message.is_empty() {
                eprintln!("error: {}", e.message);
            }
            ExitCode::from(e.code)
        }
    }
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        None => fly(&crate::run_cmd::RunFlags {
            scenario: DEFAULT_SCENARIO.into(),
            out: None,
            force: false,
            speed: None,
            quiet: false,
            no_mcap: false,
            live: None,
            barrier: crate::process_cmds::BarrierFlag::Window,
            kill: Vec::new(),
            restart: Vec::new(),
            kill_random: None,
            hosts: Vec::new(),
            certs: None,
            overrides: Default::default(),
        }),
        Some(Command::Run(flags)) => fly(&flags),
        Some(Command::Sweep(flags)) => match crate::sweep::run(&flags)? {
            0 => Ok(()),
            code => Err(CliError::exit(code)),
        },
        Some(Command::Kill { id, run }) => {
            let said = crate::faults::kill_agent(id, run.as_deref()).map_err(CliError::bad_input)?;
            println!("{said}");
            Ok(())
        }
        Some(Command::Rogue(flags)) => crate::rogue::run(&flags),
        Some(Command::Clean) => {
            let (runs, files) = crate::faults::clean_stale_runs();
            println!("removed {files} shared-memory files of {runs} runs that did not end cleanly");
            Ok(())
        }
        Some(Command::Host(flags)) => crate::host_cmd::run(&flags),
        Some(Command::World(flags)) => crate::process_cmds::world(&flags),
        Some(Command::Agent(flags)) => crate::process_cmds::agent(&flags),
        Some(Command::Plan { file, out }) => crate::plan_cmd::run(&file, &load_scenario_file(&file)?, &out),
        Some(Command::Scenario { action }) => scenario_cmd::run(action),
        Some(Command::Replay { run_dir, live, speed }) => replay(&run_dir, &live, speed),
    }
}

/// `swarm replay`: serves the recording until its end or Ctrl-C.
fn replay(run_dir: &std::path::Path, address: &str, speed: f64) -> Result<(), CliError> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(CliError::bad_input(format!(
            "--speed {speed}: must be a number greater than 0"
        )));
    }
    let stop = crate::process_cmds::stop_flag()?;
    let ready = |at: std::net::SocketAddr| {
        println!(
            "replaying {} on ws://{at}: in Foxglove, Open connection, Foxglove WebSocket",
            run_dir.display()
        );
        println!("waiting for a viewer (Ctrl-C to stop)");
    };
    let stats = world::replay::replay(run_dir, address, speed, &stop, ready)
        .map_err(|e| CliError::bad_input(e.to_string()))?;
    println!(
        "served {} messages up to {:.2} s of simulated time{}; {} dropped for slow viewers",
        stats.messages,
        stats.sim_s,
        if stats.interrupted { " (interrupted)" } else { "" },
        stats.dropped
    );
    Ok(())
}

fn fly(flags: &crate::run_cmd::RunFlags) -> Result<(), CliError> {
    match crate::run_cmd::run(flags)? {
        0 => Ok(()),
        code => Err(CliError {
            message: String::new(),
            code,
        }),
    }
}
