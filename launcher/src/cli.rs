//! Command-line interface of `swarm`: parsing, dispatch, and turning errors into one line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit code for bad input (a bad flag, a bad scenario file, an unwritable output).
pub const EXIT_BAD_INPUT: u8 = 2;

/// Exit code for a mission that ran but failed (a collision, or not every live vehicle arrived).
pub const EXIT_MISSION_FAILED: u8 = 3;

/// The default scenario, relative to the workspace root.
pub const DEFAULT_SCENARIO: &str = "config/scenarios/fort_benning.toml";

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
    /// The world process (started by `swarm run`).
    World(crate::process_cmds::WorldFlags),
    /// One agent process (started by `swarm run`).
    Agent(crate::process_cmds::AgentFlags),
    /// Check, show or draw a scenario file.
    Scenario {
        #[command(subcommand)]
        action: ScenarioAction,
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

#[derive(Debug, Subcommand)]
enum ScenarioAction {
    /// Validate a scenario file: exit 0, or one line naming the file, field and reason and exit 2.
    Check {
        /// The scenario file (TOML).
        file: PathBuf,
    },
    /// Print the scenario as tables: buildings, cells, teams, vehicles.
    Show {
        /// The scenario file (TOML).
        file: PathBuf,
    },
    /// Draw the scenario's top view as SVG.
    Plot {
        /// The scenario file (TOML).
        file: PathBuf,
        /// Where to write the picture.
        #[arg(long, default_value = "map.svg")]
        out: PathBuf,
    },
    /// Write a generated urban-grid scenario of N vehicles at Fort Benning's vehicle density.
    Generate {
        /// Number of vehicles (1 to 1024, the scenario limit).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(config::MAX_VEHICLES)))]
        agents: u32,
        /// Seed of the town and the cell draw (also the scenario's seed).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Width of the streets between buildings, 8 to 20 m; the 40 m blocks keep their pitch,
        /// so a narrower street makes wider buildings.
        #[arg(long, value_name = "M", default_value_t = world::generate::DEFAULT_STREET_M)]
        street_m: f64,
        /// Cut a 5 m alley through about one building in three (north-south or east-west);
        /// every team below the roofs sends one member down an alley of its region.
        #[arg(long)]
        alleys: bool,
        /// Raise about one building in five (at least one) to a tower 30–60 m tall; the
        /// above-roofs bands and the map's ceiling rise over the tallest.
        #[arg(long)]
        towers: bool,
        /// Give the buildings seeded sizes and offsets within their blocks: about half the walls
        /// move inwards, up to a fifth of the building's side (streets only widen).
        #[arg(long)]
        irregular: bool,
        /// Put the split points of teams below the roofs between two streets, so each team
        /// turns into its street at the town's edge instead of flying straight down it.
        #[arg(long)]
        corner_entry: bool,
        /// Where to write the scenario file (TOML).
        #[arg(long)]
        out: PathBuf,
    },
}

/// A failure a person should read: one line, and the exit code it maps to.
#[derive(Debug)]
pub struct CliError {
    /// The line to print after "error: ".
    pub message: String,
    /// Process exit code.
    pub code: u8,
}

impl CliError {
    fn bad_input(message: impl Into<String>) -> CliError {
        CliError {
            message: message.into(),
            code: EXIT_BAD_INPUT,
        }
    }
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
            kill: Vec::new(),
            restart: Vec::new(),
            kill_random: None,
            overrides: Default::default(),
        }),
        Some(Command::Run(flags)) => fly(&flags),
        Some(Command::Sweep(flags)) => match crate::sweep::run(&flags)? {
            0 => Ok(()),
            code => Err(CliError {
                message: String::new(),
                code,
            }),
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
        Some(Command::World(flags)) => crate::process_cmds::world(&flags),
        Some(Command::Agent(flags)) => crate::process_cmds::agent(&flags),
        Some(Command::Plan { file, out }) => crate::plan_cmd::run(&file, &load(&file)?, &out),
        Some(Command::Scenario { action }) => match action {
            ScenarioAction::Check { file } => {
                let s = load(&file)?;
                println!("{}: ok — {}", file.display(), describe(&s));
                Ok(())
            }
            ScenarioAction::Show { file } => {
                let s = load(&file)?;
                print!("{}", crate::scenario_table::scenario_tables(&s));
                Ok(())
            }
            ScenarioAction::Plot { file, out } => {
                let s = load(&file)?;
                let svg = report::map_plot::scenario_svg(&s);
                write_file(&out, svg.as_bytes())?;
                println!("wrote {}", out.display());
                Ok(())
            }
            ScenarioAction::Generate {
                agents,
                seed,
                street_m,
                alleys,
                towers,
                irregular,
                corner_entry,
                out,
            } => {
                use world::generate::{TownOptions, TownOptionsError, generate_scenario_with};
                let options = TownOptions {
                    street_m,
                    alleys,
                    towers,
                    irregular,
                    corner_entry,
                };
                let s = generate_scenario_with(agents, seed, &options).map_err(|e| match e {
                    TownOptionsError::StreetWidth(_) => CliError::bad_input(format!("--street-m: {e}")),
                })?;
                config::check_scenario(&s, &out).map_err(|e| CliError::bad_input(e.to_string()))?;
                let text = world::generate::scenario_toml(&s)
                    .map_err(|e| CliError::bad_input(format!("{}: cannot serialise: {e}", out.display())))?;
                write_file(&out, text.as_bytes())?;
                println!("wrote {}: {}", out.display(), describe(&s));
                Ok(())
            }
        },
    }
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

/// One line saying what a scenario holds.
fn describe(s: &config::Scenario) -> String {
    format!(
        "'{}', {} buildings, {} cells, {} vehicles in {} teams",
        s.name,
        s.map.buildings.len(),
        s.cells.count(),
        s.vehicles.count,
        s.teams.len()
    )
}

fn load(path: &Path) -> Result<config::Scenario, CliError> {
    config::load_scenario(path).map_err(|e| CliError::bad_input(e.to_string()))
}

/// Writes `bytes` to `path` through a temporary file and a rename, so a reader never sees
/// half a file.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("out")
    ));
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            CliError::bad_input(format!("{}: cannot write: {e}", path.display()))
        })
}
