//! `swarm run`: start the world and one process per agent, supervise them, show progress,
//! stop everything at the end or on Ctrl-C, clean the run's shared memory, write the report.

//!
//! Files: [`processes`] starts, follows and stops the child processes; [`out_dir`] prepares
//! the output directory and reads back from it.

mod multi_host;
mod out_dir;
mod processes;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::atomic::Ordering;
use std::time::{SystemTime, UNIX_EPOCH};

use clap::Args;

use crate::faults::Kill;
use crate::outcome::{CliError, EXIT_BAD_INPUT, EXIT_MISSION_FAILED};
use crate::overrides::{Overrides, effective_scenario};
use out_dir::{per_agent_deadline_misses, prepare_out_dir, utc_timestamp};
use processes::{AgentSpawner, Process, progress_reader, spawn, stop_all, supervise, write_process_table};

/// Flags of `swarm run`.
#[derive(Debug, Clone, Args)]
pub struct RunFlags {
    /// The scenario file.
    #[arg(long, default_value = crate::outcome::DEFAULT_SCENARIO)]
    pub scenario: PathBuf,
    /// Output directory (default: runs/<UTC timestamp>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write into an output directory that already holds a run.
    #[arg(long)]
    pub force: bool,
    /// Lockstep pacing: at most X simulated seconds per wall second (default: as fast as possible).
    #[arg(long, value_name = "X")]
    pub speed: Option<f64>,
    /// No progress bar (also off when stderr is not a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// Do not write `flight.mcap` (the recording for Foxglove, docs/VIEWING.md).
    #[arg(long)]
    pub no_mcap: bool,
    /// Stream the recording live to Foxglove (a Foxglove WebSocket server; default address
    /// 127.0.0.1:8765). A slow or absent viewer loses messages, never ticks.
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = "127.0.0.1:8765",
        conflicts_with = "no_mcap"
    )]
    pub live: Option<String>,
    /// Lockstep synchronisation: windows of ticks where no input can arrive between them, or
    /// a barrier at every tick; the flight is the same bytes either way.
    #[arg(long, value_enum, default_value_t = crate::process_cmds::BarrierFlag::Window)]
    pub barrier: crate::process_cmds::BarrierFlag,
    /// Kill agents (SIGKILL) at simulated times: ID@T[,ID@T...].
    #[arg(long, value_delimiter = ',', value_parser = crate::faults::parse_kill)]
    pub kill: Vec<crate::faults::Kill>,
    /// Launch a replacement for a lost agent from the start area: ID@T[,ID@T...].
    #[arg(long, value_delimiter = ',', value_parser = crate::faults::parse_kill)]
    pub restart: Vec<crate::faults::Kill>,
    /// Kill K distinct agents at seeded random times in the first 10–40 % of the time limit.
    #[arg(long, value_name = "K", conflicts_with = "kill")]
    pub kill_random: Option<u32>,
    /// Fly the vehicles on other machines, each running `swarm host`: NAME=ENDPOINT[,...]
    /// (e.g. b=tcp/127.0.0.1:7448). The world stays here; vehicles are placed by region
    /// (docs/SCALING.md).
    #[arg(long, value_delimiter = ',', value_name = "NAME=ENDPOINT")]
    pub hosts: Vec<String>,
    /// The run's certificates for TLS between hosts (ca.pem, launcher.pem, launcher.key;
    /// scripts/study/make_certs.sh). Without them, hosts must be on loopback.
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
    /// Scenario overrides.
    #[command(flatten)]
    pub overrides: Overrides,
}

/// Runs the mission; returns the exit code (0 success, 3 mission failed).
pub fn run(flags: &RunFlags) -> Result<u8, CliError> {
    let scenario = effective_scenario(&flags.scenario, &flags.overrides).map_err(|e| bad(e.to_string()))?;
    check_speed(flags.speed, &scenario)?;
    let kills = kill_schedule(flags, &scenario)?;
    let out = flags
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(utc_timestamp()));
    prepare_out_dir(&out, flags.force)?;
    if let Some(address) = &flags.live {
        println!("live view on ws://{address}: in Foxglove, Open connection, Foxglove WebSocket");
    }
    // The run's id names its iceoryx2 services and its root, so concurrent runs never meet.
    let run = format!(
        "r{}-{}",
        std::process::id(),
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.subsec_micros())
    );
    let agents = AgentSpawner {
        exe: std::env::current_exe().map_err(|e| CliError {
            message: format!("cannot find the swarm binary: {e}"),
            code: 1,
        })?,
        root: config::ipc::run_root(&run),
        run,
        agents: scenario.vehicles.count,
        cell_capacity: scenario.radio_cell_capacity(),
        clock: scenario.clock.mode,
    };
    clean_and_say_schedule(&kills);
    // The world holds open files for every vehicle (`WORLD_FILES_PER_AGENT`); every process
    // inherits what is set here.
    let needed = plumbing::open_files::files_needed(agents.agents as usize);
    plumbing::open_files::ensure_open_files(needed).map_err(|message| CliError { message, code: 1 })?;
    let mut remote = multi_host::connect(&flags.hosts, flags.certs.as_deref(), &scenario, &agents.run)?;
    let remote_ids = remote
        .as_ref()
        .map(multi_host::Remote::remote_ids)
        .unwrap_or_default();
    let stop = crate::process_cmds::stop_flag()?;
    let world = world_command(flags, &agents, &out, &kills, &remote_ids);
    let mut processes = launch(world, &agents, remote.is_none())?;
    if let Some(r) = remote.as_mut() {
        start_on_hosts(r, &agents, &scenario, &mut processes)?;
    }
    print_processes(&agents.run, &processes);
    write_process_table(&out, &processes, &[]);

    let progress = progress_reader(&mut processes[0], scenario.mission.time_limit_s, flags.quiet);
    let ending = supervise(&mut processes, &stop, &progress, &agents, remote.as_mut());
    progress.bar.finish_and_clear();
    stop_all(&mut processes);
    let remote_rows = remote.as_mut().map(|r| r.finish(&out)).unwrap_or_default();
    let cell_full_said = ending.cell_full.then(|| {
        std::fs::read_to_string(crate::process_cmds::cell_full_file(&agents.root))
            .unwrap_or_else(|_| "a radio cell holds more vehicles than the scenario's density limit".into())
    });
    let _ = progress.reader.join();
    if let Err(e) = config::ipc::remove_run_files(&agents.run, &agents.root) {
        tracing::warn!("could not clean the run's shared memory: {e}");
    }
    write_process_table(&out, &processes, &remote_rows);
    report_results(&out, &scenario);
    if let Some(said) = cell_full_said {
        return Err(CliError {
            message: said,
            code: 1,
        });
    }
    exit_code(stop.load(Ordering::Relaxed), ending.world)
}

/// Removes what earlier runs left, and prints the kill schedule.
fn clean_and_say_schedule(kills: &[Kill]) {
    let (stale_runs, stale_files) = crate::faults::clean_stale_runs();
    if stale_runs > 0 {
        println!(
            "cleaned {stale_files} stale shared-memory files of {stale_runs} earlier runs that did not end cleanly"
        );
    }
    if !kills.is_empty() {
        let list: Vec<String> = kills.iter().map(ToString::to_string).collect();
        println!("kill schedule: {}", list.join(", "));
    }
}

/// Starts the run on its hosts; on a failure stops the world and cleans up.
fn start_on_hosts(
    remote: &mut multi_host::Remote,
    agents: &AgentSpawner,
    scenario: &config::Scenario,
    processes: &mut [Process],
) -> Result<(), CliError> {
    remote.start(agents, scenario).inspect_err(|_| {
        stop_all(processes);
        // A host that refused, or never got the run, has nothing to report.
        remote.end_within(std::time::Duration::from_secs(2));
        let _ = config::ipc::remove_run_files(&agents.run, &agents.root);
    })
}

/// Prints the run id and every process started here, for a user who wants to kill one.
fn print_processes(run: &str, processes: &[Process]) {
    let pids: Vec<String> = processes
        .iter()
        .map(|p| format!("{} {}", p.role, p.child.id()))
        .collect();
    println!("run {run}: {} processes: {}", processes.len(), pids.join(", "));
}

/// A bad-input error.
fn bad(message: String) -> CliError {
    CliError::bad_input(message)
}

/// `--speed` must be positive, and only a lockstep run can be paced.
fn check_speed(speed: Option<f64>, scenario: &config::Scenario) -> Result<(), CliError> {
    let Some(x) = speed else {
        return Ok(());
    };
    if !(x.is_finite() && x > 0.0) {
        return Err(bad(format!("--speed {x}: must be a number greater than zero")));
    }
    if scenario.clock.mode == config::scenario::ClockMode::Wall {
        return Err(bad(format!(
            "--speed {x}: only a lockstep run can be paced; a wall-clock run flies in real time"
        )));
    }
    Ok(())
}

/// The kills to schedule (given, or drawn by `--kill-random`), with the restarts checked.
fn kill_schedule(flags: &RunFlags, scenario: &config::Scenario) -> Result<Vec<Kill>, CliError> {
    let (count, limit_s) = (scenario.vehicles.count, scenario.mission.time_limit_s);
    let kills = match flags.kill_random {
        Some(k) => crate::faults::random_kills(k, count, limit_s, scenario.seed).map_err(bad)?,
        None => flags.kill.clone(),
    };
    let tick_s = f64::from(scenario.clock.tick_ms) / 1000.0;
    crate::faults::check_kills(&kills, count, limit_s, tick_s).map_err(bad)?;
    crate::faults::check_restarts(&flags.restart, count, limit_s).map_err(bad)?;
    Ok(kills)
}

/// The world process's command line.
fn world_command(
    flags: &RunFlags,
    ids: &AgentSpawner,
    out: &Path,
    kills: &[Kill],
    remote: &[u32],
) -> Command {
    let mut cmd = Command::new(&ids.exe);
    cmd.arg("world")
        .arg("--scenario")
        .arg(&flags.scenario)
        .args(["--run", &ids.run, "--root", &ids.root, "--out"])
        .arg(out)
        .args(flags.overrides.to_args());
    if let Some(x) = flags.speed {
        cmd.args(["--speed", &x.to_string()]);
    }
    if flags.no_mcap {
        cmd.arg("--no-mcap");
    }
    if flags.barrier == crate::process_cmds::BarrierFlag::PerTick {
        cmd.args(["--barrier", "per-tick"]);
    }
    if let Some(address) = &flags.live {
        cmd.args(["--live", address]);
    }
    let list = |ks: &[Kill]| ks.iter().map(ToString::to_string).collect::<Vec<_>>().join(",");
    if !kills.is_empty() {
        cmd.args(["--kill", &list(kills)]);
    }
    if !flags.restart.is_empty() {
        cmd.args(["--restart", &list(&flags.restart)]);
    }
    if !remote.is_empty() {
        let ids: Vec<String> = remote.iter().map(ToString::to_string).collect();
        cmd.args(["--remote-agents", &ids.join(",")]);
    }
    cmd
}

/// Starts the world, then every agent when they fly here; on a failure stops what was started.
fn launch(world_cmd: Command, agents: &AgentSpawner, local_agents: bool) -> Result<Vec<Process>, CliError> {
    let mut processes = Vec::with_capacity(agents.agents as usize + 1);
    processes.push(spawn(world_cmd, "world", Stdio::piped())?);
    let here = if local_agents { agents.agents } else { 0 };
    for id in 0..here {
        match agents.spawn(id) {
            Ok(p) => processes.push(p),
            Err(e) => {
                stop_all(&mut processes);
                return Err(e);
            }
        }
    }
    Ok(processes)
}

/// Draws the pictures and prints the summary table, or says what is missing.
fn report_results(out: &Path, scenario: &config::Scenario) {
    let summary_path = out.join("summary.json");
    let summary: Option<serde_json::Value> = std::fs::read(&summary_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok());
    match &summary {
        Some(s) => {
            if let Err(e) = write_pictures(out, scenario) {
                eprintln!("warning: pictures not written: {e}");
            }
            print!("{}", report::summary_table(s));
            if s["clock"] == "wall" {
                println!(
                    "  deadline misses per agent    {}",
                    per_agent_deadline_misses(out)
                );
            }
            println!("results in {}", out.display());
        }
        None => {
            eprintln!(
                "no summary was written ({}); the flight log up to the failure is in {}",
                summary_path.display(),
                out.display()
            );
            if out.join("flight.csv").exists()
                && let Err(e) = write_pictures(out, scenario)
            {
                eprintln!("warning: pictures not written: {e}");
            }
        }
    }
}

/// The launcher's exit from the world's: 130 when interrupted, 3 a failed mission, 2 bad input.
fn exit_code(interrupted: bool, world_status: Option<ExitStatus>) -> Result<u8, CliError> {
    if interrupted {
        return Err(CliError {
            message: "interrupted".into(),
            code: 130,
        });
    }
    match world_status.and_then(|s| s.code()) {
        Some(0) => Ok(0),
        Some(3) => Ok(EXIT_MISSION_FAILED),
        Some(2) => Err(CliError::exit(EXIT_BAD_INPUT)),
        _ => {
            let how = world_status.map_or("did not stop when asked".to_string(), |s| s.to_string());
            Err(CliError {
                message: format!("the world process failed ({how}); see the messages above"),
                code: 1,
            })
        }
    }
}

/// The run's pictures, drawn from the files the world wrote (`plan.json`, `flight.csv`,
/// `events.csv`): nothing is planned again.
fn write_pictures(out: &Path, scenario: &config::Scenario) -> Result<(), String> {
    report::render_report(out, scenario)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::processes::show_progress;
    use config::world_lines::WorldLine;
    use indicatif::ProgressBar;

    #[test]
    fn progress_line_sets_position_and_message() {
        let bar = ProgressBar::hidden();
        let line: WorldLine = "progress 12.340 150.000 3 0 5.1234"
            .parse()
            .expect("a progress line");
        let WorldLine::Progress(p) = line else {
            panic!("{line:?} is not progress");
        };
        show_progress(&bar, &p);
        assert_eq!(bar.position(), 123);
        assert!(bar.message().contains("arrived 3"));
        assert!(bar.message().contains("5.12 m"));
    }
}
