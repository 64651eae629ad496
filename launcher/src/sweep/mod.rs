//! `swarm sweep`: fly a grid of `swarm run`s (broadcast period × latency × loss × … × seeds),
//! each a child process in lockstep, resume an interrupted sweep, and write `sweep.csv`, one
//! plot per figure against the broadcast period, and a table with the answer.
//!
//! Layout of the output directory `DIR`: `sweep.json` (the grid), `runs/<key>/` (each run's
//! own output, plus `run.log` and `exit_code`), `sweep.csv`, `plot_*.svg`.

pub mod axes;
pub mod grid;
pub mod manifest;
pub mod plots;
pub mod runner;
pub mod stats;
pub mod table;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Args;
use thiserror::Error;

use crate::outcome::{CliError, DEFAULT_SCENARIO};
use axes::AXES;
use grid::{Cell, Grid};
use runner::{Launcher, ProcessLauncher, RunJob, RunRecord};

/// Exit code of an interrupted sweep.
pub const EXIT_INTERRUPTED: u8 = 130;

/// A failure of the sweep, before or while it runs.
#[derive(Debug, Error)]
pub enum SweepError {
    /// A flag's value is unusable.
    #[error("--{flag}: {reason}")]
    BadValue {
        /// The flag without dashes.
        flag: String,
        /// What is wrong.
        reason: String,
    },
    /// The scenario does not load, or a combination of the grid makes it invalid.
    #[error("{0}")]
    Scenario(#[from] config::ScenarioError),
    /// The output directory holds a sweep of another scenario or other flags.
    #[error("{}: {reason}; resume with the same scenario and flags, or choose another --out", dir.display())]
    GridChanged {
        /// The sweep directory.
        dir: PathBuf,
        /// What differs.
        reason: String,
    },
    /// A file or directory could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// `swarm run` refused a run's flags (exit 2); nothing more was started.
    #[error("run {key} was refused: {message}")]
    RunRefused {
        /// The run's key.
        key: String,
        /// Its error line.
        message: String,
    },
    /// A run's process could not be started or waited for.
    #[error("run {key}: cannot start or wait for swarm run: {source}")]
    Launch {
        /// The run's key.
        key: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
}

impl SweepError {
    /// The process exit code: 1 when a process could not be run, else 2 (bad input).
    pub fn exit_code(&self) -> u8 {
        match self {
            SweepError::Launch { .. } => 1,
            _ => crate::outcome::EXIT_BAD_INPUT,
        }
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    plumbing::files::write_atomic(path, bytes).map_err(|source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Flags of `swarm sweep`; every list is comma-separated.
#[derive(Debug, Clone, Args)]
pub struct SweepFlags {
    /// The scenario file.
    #[arg(long, default_value = DEFAULT_SCENARIO)]
    pub scenario: PathBuf,
    /// Broadcast periods (ms), the x axis of every plot: e.g. 20,40,80,160,320,640.
    #[arg(
        long,
        value_name = "MS,...",
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    pub broadcast_ms: Vec<String>,
    /// Fixed delivery latencies (ms).
    #[arg(
        long,
        value_name = "MS,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub latency_ms: Option<Vec<String>>,
    /// Delivery jitters (ms).
    #[arg(
        long,
        value_name = "MS,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub jitter_ms: Option<Vec<String>>,
    /// Loss probabilities, 0..1.
    #[arg(long, value_name = "P,...", value_delimiter = ',', allow_hyphen_values = true)]
    pub loss: Option<Vec<String>>,
    /// Mean burst lengths of losses (messages; 0 = independent losses).
    #[arg(long, value_name = "L,...", value_delimiter = ',', allow_hyphen_values = true)]
    pub burst_length: Option<Vec<String>>,
    /// Sensing ranges (m).
    #[arg(long, value_name = "M,...", value_delimiter = ',', allow_hyphen_values = true)]
    pub sensing_m: Option<Vec<String>>,
    /// Neighbour predictors: cv, kalman, hold, intent.
    #[arg(long, value_name = "NAME,...", value_delimiter = ',')]
    pub predict: Option<Vec<String>>,
    /// Seeds 1..=N of every combination.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seeds: u64,
    /// Every run's vehicles start up to this far from their formation slots, drawn from the
    /// run's seed (m), so that seeds are different flights and not only different radios.
    #[arg(long, value_name = "M")]
    pub start_jitter_m: Option<f64>,
    /// Every run's vehicles start with speeds differing by up to ± this, from the seed (m/s).
    #[arg(long, value_name = "MPS")]
    pub speed_jitter_mps: Option<f64>,
    /// The safety filter on or off in every run (default: the scenario's; off for ablations).
    #[arg(long, value_enum)]
    pub safety: Option<crate::overrides::OnOff>,
    /// Corridor coordination on or off in every run: holds at corridor mouths with any
    /// prediction, and ranks shared intents under `--predict intent` (default: the scenario's).
    #[arg(long, value_enum)]
    pub corridor_order: Option<crate::overrides::OnOff>,
    /// Runs at once (default: half the cores, at least 1).
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// The sweep directory; the same command with the same directory resumes the sweep.
    #[arg(long)]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs at once by default: half the cores, at least one. One run is sixteen agent
/// processes and a world meeting at a lockstep barrier every tick, so it already keeps about
/// two cores busy; more at once on a small machine only slows every run down (and risks the
/// world's 2 s silence limit declaring a starved agent lost).
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| (n.get() / 2).max(1))
}

/// Everything a sweep needs, checked.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The grid.
    pub grid: Grid,
    /// The scenario file as given (passed to every run).
    pub scenario_path: PathBuf,
    /// The scenario, for the plots' reference lines.
    pub scenario: config::Scenario,
    /// The scenario file's bytes (fingerprinted in `sweep.json`).
    pub scenario_bytes: Vec<u8>,
    /// The sweep directory.
    pub out: PathBuf,
    /// Runs at once.
    pub jobs: usize,
    /// Flags every run gets unchanged (start perturbation, safety filter, corridor coordination).
    pub fixed: crate::overrides::Overrides,
}

impl SweepPlan {
    /// Parses and checks the flags: every value, and the scenario with every broadcast
    /// period and sensing range of the grid (latency and jitter must be whole ticks).
    pub fn from_flags(flags: &SweepFlags) -> Result<SweepPlan, SweepError> {
        let raw = [
            (&AXES[0], Some(flags.broadcast_ms.as_slice())),
            (&AXES[1], flags.latency_ms.as_deref()),
            (&AXES[2], flags.jitter_ms.as_deref()),
            (&AXES[3], flags.loss.as_deref()),
            (&AXES[4], flags.burst_length.as_deref()),
            (&AXES[5], flags.sensing_m.as_deref()),
            (&AXES[6], flags.predict.as_deref()),
        ];
        let grid = Grid::from_raw(&raw, flags.seeds)?;
        let jobs = flags.jobs.unwrap_or_else(default_jobs);
        if jobs == 0 {
            return Err(SweepError::BadValue {
                flag: "jobs".into(),
                reason: "must be at least 1".into(),
            });
        }
        let scenario_bytes = std::fs::read(&flags.scenario).map_err(|source| SweepError::Io {
            path: flags.scenario.clone(),
            source,
        })?;
        let fixed = crate::overrides::Overrides {
            start_jitter_m: flags.start_jitter_m,
            speed_jitter_mps: flags.speed_jitter_mps,
            safety: flags.safety,
            corridor_order: flags.corridor_order,
            ..Default::default()
        };
        // The fixed flags must give a valid scenario too (a jitter too large for the spacing).
        let scenario = crate::overrides::effective_scenario(&flags.scenario, &fixed)?;
        check_against_scenario(&grid, &scenario, &flags.scenario)?;
        Ok(SweepPlan {
            grid,
            scenario_path: flags.scenario.clone(),
            scenario,
            scenario_bytes,
            out: flags.out.clone(),
            jobs,
            fixed,
        })
    }

    /// Flags every run gets besides the swept ones.
    pub fn fixed_args(&self) -> Vec<String> {
        let mut args = vec![
            "--scenario".into(),
            self.scenario_path.display().to_string(),
            "--clock".into(),
            "lockstep".into(),
        ];
        args.extend(self.fixed.to_args());
        args
    }

    /// The cells and their jobs, in grid order.
    pub fn jobs(&self) -> (Vec<Cell>, Vec<RunJob>) {
        let cells = self.grid.cells();
        let runs = self.out.join("runs");
        let jobs = cells
            .iter()
            .map(|c| {
                let key = self.grid.key(c);
                let mut args = self.fixed_args();
                args.extend(self.grid.run_args(c));
                RunJob {
                    dir: runs.join(&key),
                    key,
                    args,
                }
            })
            .collect();
        (cells, jobs)
    }
}

/// Every broadcast period × sensing range must give a valid scenario; latencies and jitters
/// must be whole clock ticks (the radio delays by whole ticks).
fn check_against_scenario(grid: &Grid, scenario: &config::Scenario, path: &Path) -> Result<(), SweepError> {
    let values = |flag: &str| -> Vec<f64> {
        grid.axes
            .iter()
            .find(|a| a.spec.flag == flag)
            .map(|a| a.values.iter().filter_map(|v| v.number).collect())
            .unwrap_or_default()
    };
    let ranges = values("sensing-m");
    let ranges = if ranges.is_empty() {
        vec![scenario.radio.sensing_range_m]
    } else {
        ranges
    };
    let tick = scenario.clock.tick_ms;
    for b in values("broadcast-ms") {
        for &r in &ranges {
            let mut s = scenario.clone();
            s.radio.broadcast_period_ms = b as u32;
            s.radio.sensing_range_m = r;
            config::check_scenario(&s, path)?;
        }
    }
    for flag in ["latency-ms", "jitter-ms"] {
        if let Some(v) = values(flag)
            .into_iter()
            .find(|v| tick > 0 && !(*v as u32).is_multiple_of(tick))
        {
            return Err(SweepError::BadValue {
                flag: flag.into(),
                reason: format!("{v} ms is not a multiple of the clock tick ({tick} ms)"),
            });
        }
    }
    Ok(())
}

/// What a sweep leaves: a record per cell, and whether it was stopped early.
#[derive(Debug, Clone)]
pub struct SweepOutcome {
    /// The cells in grid order.
    pub cells: Vec<Cell>,
    /// One record per cell.
    pub records: Vec<RunRecord>,
    /// The table and answer lines printed at the end.
    pub table: String,
    /// The plots written.
    pub plots: Vec<PathBuf>,
}

/// Runs the sweep through `launcher` and writes `sweep.json`, `sweep.csv` and the plots
/// (from whatever finished, also when stopped).
pub fn sweep(
    plan: &SweepPlan,
    launcher: &dyn Launcher,
    stop: &AtomicBool,
    bar: &indicatif::ProgressBar,
) -> Result<SweepOutcome, SweepError> {
    let runs = plan.out.join("runs");
    std::fs::create_dir_all(&runs).map_err(|source| SweepError::Io { path: runs, source })?;
    manifest::Manifest::new(
        &plan.scenario_path,
        &plan.scenario_bytes,
        &plan.grid,
        &plan.fixed_args(),
    )
    .check_and_write(&plan.out)?;
    let (cells, jobs) = plan.jobs();
    let records = runner::run_all(&jobs, launcher, plan.jobs, stop, bar)?;
    bar.finish_and_clear();
    write_atomic(
        &plan.out.join("sweep.csv"),
        table::sweep_csv(&plan.grid, &cells, &records).as_bytes(),
    )?;
    let groups = stats::groups(&plan.grid, &cells, &records);
    let plots = plots::write_plots(
        &plan.out,
        &plan.grid,
        &groups,
        plots::References::of(&plan.scenario),
    )?;
    let table = table::results_table(&plan.grid, &groups);
    Ok(SweepOutcome {
        cells,
        records,
        table,
        plots,
    })
}

/// `swarm sweep`: returns the exit code (0 every run finished, 1 some run left no complete
/// summary, 130 interrupted).
pub fn run(flags: &SweepFlags) -> Result<u8, CliError> {
    let fail = |e: SweepError| CliError {
        message: e.to_string(),
        code: e.exit_code(),
    };
    let plan = SweepPlan::from_flags(flags).map_err(fail)?;
    let exe = std::env::current_exe().map_err(|e| CliError {
        message: format!("cannot find the swarm binary: {e}"),
        code: 1,
    })?;
    let stop = crate::process_cmds::stop_flag()?;
    let launcher = ProcessLauncher {
        exe,
        stop: stop.clone(),
    };
    let bar = runner::progress_bar(flags.quiet);
    let outcome = sweep(&plan, &launcher, &stop, &bar).map_err(fail)?;
    print!("{}", outcome.table);
    println!(
        "results in {} (sweep.csv, {} plots)",
        plan.out.display(),
        outcome.plots.len()
    );
    let unfinished = outcome.records.iter().filter(|r| r.summary.is_none()).count();
    if stop.load(Ordering::Relaxed) {
        println!("interrupted: {unfinished} runs left; the same command resumes the sweep");
        return Ok(EXIT_INTERRUPTED);
    }
    if unfinished > 0 {
        return Err(CliError {
            message: format!(
                "{unfinished} runs left no complete summary (see their run.log); the same command retries them"
            ),
            code: 1,
        });
    }
    Ok(0)
}

#[cfg(test)]
mod tests;
