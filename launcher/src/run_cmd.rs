//! `swarm run`: start the world and one process per agent, supervise them, show progress,
//! stop everything at the end or on Ctrl-C, clean the run's shared memory, write the report.

use std::io::{BufRead, BufReader, Write as _};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use clap::Args;
use config::world_lines::{Progress, WorldLine};
use indicatif::{ProgressBar, ProgressStyle};

use crate::outcome::{CliError, EXIT_BAD_INPUT, EXIT_MISSION_FAILED};
use crate::overrides::{Overrides, effective_scenario};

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
    /// Kill agents (SIGKILL) at simulated times: ID@T[,ID@T...].
    #[arg(long, value_delimiter = ',', value_parser = crate::faults::parse_kill)]
    pub kill: Vec<crate::faults::Kill>,
    /// Launch a replacement for a lost agent from the start area: ID@T[,ID@T...].
    #[arg(long, value_delimiter = ',', value_parser = crate::faults::parse_kill)]
    pub restart: Vec<crate::faults::Kill>,
    /// Kill K distinct agents at seeded random times in the first 10–40 % of the time limit.
    #[arg(long, value_name = "K", conflicts_with = "kill")]
    pub kill_random: Option<u32>,
    /// Scenario overrides.
    #[command(flatten)]
    pub overrides: Overrides,
}

/// Starts agent processes of one run.
struct AgentSpawner {
    exe: PathBuf,
    run: String,
    root: String,
    agents: u32,
}

impl AgentSpawner {
    fn spawn(&self, id: u32) -> Result<Process, CliError> {
        let mut cmd = Command::new(&self.exe);
        let (id_arg, n_arg) = (id.to_string(), self.agents.to_string());
        cmd.args([
            "agent", "--run", &self.run, "--root", &self.root, "--id", &id_arg, "--agents", &n_arg,
        ]);
        spawn(cmd, &format!("agent {id}"), Stdio::null())
    }
}

/// A started child process of the run.
struct Process {
    role: String,
    child: Child,
    status: Option<ExitStatus>,
}

/// Runs the mission; returns the exit code (0 success, 3 mission failed).
pub fn run(flags: &RunFlags) -> Result<u8, CliError> {
    let bad = |message: String| CliError {
        message,
        code: EXIT_BAD_INPUT,
    };
    let scenario = effective_scenario(&flags.scenario, &flags.overrides).map_err(|e| bad(e.to_string()))?;
    if let Some(x) = flags.speed
        && !(x.is_finite() && x > 0.0)
    {
        return Err(bad(format!("--speed {x}: must be a number greater than zero")));
    }
    if let Some(x) = flags.speed
        && scenario.clock.mode == config::scenario::ClockMode::Wall
    {
        return Err(bad(format!(
            "--speed {x}: only a lockstep run can be paced; a wall-clock run flies in real time"
        )));
    }
    let kills = match flags.kill_random {
        Some(k) => crate::faults::random_kills(
            k,
            scenario.vehicles.count,
            scenario.mission.time_limit_s,
            scenario.seed,
        )
        .map_err(bad)?,
        None => flags.kill.clone(),
    };
    crate::faults::check_kills(&kills, scenario.vehicles.count, scenario.mission.time_limit_s)
        .map_err(bad)?;
    crate::faults::check_restarts(
        &flags.restart,
        scenario.vehicles.count,
        scenario.mission.time_limit_s,
    )
    .map_err(bad)?;
    let out = flags
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(utc_timestamp()));
    prepare_out_dir(&out, flags.force)?;
    let run = format!(
        "r{}-{}",
        std::process::id(),
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.subsec_micros())
    );
    let root = format!("{}/urban-swarm/{run}/", std::env::temp_dir().display());
    let exe = std::env::current_exe().map_err(|e| CliError {
        message: format!("cannot find the swarm binary: {e}"),
        code: 1,
    })?;
    let n = scenario.vehicles.count;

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
    let stop = crate::process_cmds::stop_flag()?;

    let mut world_cmd = Command::new(&exe);
    world_cmd
        .arg("world")
        .arg("--scenario")
        .arg(&flags.scenario)
        .args(["--run", &run, "--root", &root, "--out"])
        .arg(&out)
        .args(flags.overrides.to_args());
    if let Some(x) = flags.speed {
        world_cmd.args(["--speed", &x.to_string()]);
    }
    if !kills.is_empty() {
        let list: Vec<String> = kills.iter().map(ToString::to_string).collect();
        world_cmd.args(["--kill", &list.join(",")]);
    }
    if !flags.restart.is_empty() {
        let list: Vec<String> = flags.restart.iter().map(ToString::to_string).collect();
        world_cmd.args(["--restart", &list.join(",")]);
    }
    let mut processes = Vec::with_capacity(n as usize + 1);
    let world = spawn(world_cmd, "world", Stdio::piped())?;
    processes.push(world);
    let agents = AgentSpawner {
        exe: exe.clone(),
        run: run.clone(),
        root: root.clone(),
        agents: n,
    };
    for id in 0..n {
        match agents.spawn(id) {
            Ok(p) => processes.push(p),
            Err(e) => {
                stop_all(&mut processes);
                return Err(e);
            }
        }
    }
    let pids: Vec<String> = processes
        .iter()
        .map(|p| format!("{} {}", p.role, p.child.id()))
        .collect();
    println!("run {run}: {} processes: {}", processes.len(), pids.join(", "));
    write_process_table(&out, &processes);

    let progress = progress_reader(&mut processes[0], scenario.mission.time_limit_s, flags.quiet);
    let world_status = supervise(&mut processes, &stop, &progress, &agents);
    progress.bar.finish_and_clear();
    stop_all(&mut processes);
    let _ = progress.reader.join();
    if let Err(e) = config::ipc::remove_run_files(&run, &root) {
        tracing::warn!("could not clean the run's shared memory: {e}");
    }
    write_process_table(&out, &processes);

    let interrupted = stop.load(Ordering::Relaxed);
    let summary_path = out.join("summary.json");
    let summary: Option<serde_json::Value> = std::fs::read(&summary_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok());
    match &summary {
        Some(s) => {
            if let Err(e) = write_pictures(&out, &scenario) {
                eprintln!("warning: pictures not written: {e}");
            }
            print!("{}", report::summary_table(s));
            if s["clock"] == "wall" {
                println!(
                    "  deadline misses per agent    {}",
                    per_agent_deadline_misses(&out)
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
                && let Err(e) = write_pictures(&out, &scenario)
            {
                eprintln!("warning: pictures not written: {e}");
            }
        }
    }
    if interrupted {
        return Err(CliError {
            message: "interrupted".into(),
            code: 130,
        });
    }
    match world_status.and_then(|s| s.code()) {
        Some(0) => Ok(0),
        Some(3) => Ok(EXIT_MISSION_FAILED),
        Some(2) => Err(CliError {
            message: String::new(),
            code: EXIT_BAD_INPUT,
        }),
        _ => {
            let how = world_status.map_or("did not stop when asked".to_string(), |s| s.to_string());
            Err(CliError {
                message: format!("the world process failed ({how}); see the messages above"),
                code: 1,
            })
        }
    }
}

/// `top_view.svg` and `separation.svg` from the run's files and its (deterministic) plan.
fn write_pictures(out: &Path, scenario: &config::Scenario) -> Result<(), String> {
    let map = config::Map::from_spec(&scenario.map);
    let plan = world::planner::plan_scenario(scenario, &map).map_err(|e| e.to_string())?;
    report::render_report(out, scenario, &plan)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// `id:misses` for every agent, from `agents.csv`.
fn per_agent_deadline_misses(out: &Path) -> String {
    let text = std::fs::read_to_string(out.join("agents.csv")).unwrap_or_default();
    let mut lines = text.lines();
    let Some(column) = lines
        .next()
        .and_then(|h| h.split(',').position(|c| c == "deadline_misses"))
    else {
        return "-".into();
    };
    let cells: Vec<String> = lines
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some(format!("{}:{}", f.first()?, f.get(column)?))
        })
        .collect();
    if cells.is_empty() {
        "-".into()
    } else {
        cells.join(" ")
    }
}

fn spawn(mut cmd: Command, role: &str, stdout: Stdio) -> Result<Process, CliError> {
    cmd.stdin(Stdio::null()).stdout(stdout).stderr(Stdio::inherit());
    // Safety: prctl only sets a flag of the calling (child) process, async-signal-safe.
    unsafe {
        cmd.pre_exec(|| {
            // The child dies with the launcher: no orphans if the launcher is killed.
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            Ok(())
        });
    }
    let child = cmd.spawn().map_err(|e| CliError {
        message: format!("cannot start the {role} process: {e}"),
        code: 1,
    })?;
    Ok(Process {
        role: role.to_string(),
        child,
        status: None,
    })
}

struct ProgressReader {
    bar: ProgressBar,
    reader: std::thread::JoinHandle<()>,
    lines: mpsc::Receiver<String>,
}

fn progress_reader(world: &mut Process, time_limit_s: f64, quiet: bool) -> ProgressReader {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((time_limit_s * 10.0).round() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} sim {msg} [{bar:30}] {elapsed_precise}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let (tx, rx) = mpsc::channel();
    let stdout = world.child.stdout.take();
    let reader = std::thread::spawn(move || {
        if let Some(out) = stdout {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        }
    });
    ProgressReader {
        bar,
        reader,
        lines: rx,
    }
}

/// Waits for the world to end, updating the progress bar; on Ctrl-C asks it to stop.
fn supervise(
    processes: &mut Vec<Process>,
    stop: &AtomicBool,
    progress: &ProgressReader,
    agents: &AgentSpawner,
) -> Option<ExitStatus> {
    let mut asked_to_stop: Option<Instant> = None;
    loop {
        while let Ok(line) = progress.lines.try_recv() {
            act_on(processes, &progress.bar, &line, agents);
        }
        let world = &mut processes[0];
        if let Ok(Some(status)) = world.child.try_wait() {
            world.status = Some(status);
            while let Ok(line) = progress.lines.recv_timeout(Duration::from_millis(100)) {
                act_on(processes, &progress.bar, &line, agents);
            }
            return Some(status);
        }
        if stop.load(Ordering::Relaxed) && asked_to_stop.is_none() {
            asked_to_stop = Some(Instant::now());
            // The world writes an interrupted summary and stops the agents itself.
            signal(&processes[0], libc::SIGINT);
        }
        if asked_to_stop.is_some_and(|t| t.elapsed() > Duration::from_secs(10)) {
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A line from the world: progress, or a request for the launcher (which owns the processes).
fn act_on(processes: &mut Vec<Process>, bar: &ProgressBar, line: &str, agents: &AgentSpawner) {
    let say = |said: String| {
        if bar.is_hidden() {
            println!("{said}")
        } else {
            bar.println(said)
        }
    };
    // Anything else the world prints is its own log, not for the launcher to act on.
    let Ok(line) = line.parse::<WorldLine>() else {
        return;
    };
    match line {
        WorldLine::Restart { id } => match agents.spawn(id) {
            Ok(p) => {
                say(format!("restarted agent {id} (pid {})", p.child.id()));
                processes.push(p);
            }
            Err(e) => say(format!("could not restart agent {id}: {}", e.message)),
        },
        WorldLine::Kill { id } => {
            // The newest process of that agent: a restarted one replaces the first.
            let role = format!("agent {id}");
            match processes.iter().rev().find(|p| p.role == role) {
                Some(p) => {
                    signal(p, libc::SIGKILL);
                    say(format!("killed {} (pid {})", p.role, p.child.id()));
                }
                None => say(format!("the world asked to kill unknown agent {id}")),
            }
        }
        WorldLine::Progress(p) => show_progress(bar, &p),
    }
}

fn show_progress(bar: &ProgressBar, p: &Progress) {
    bar.set_position((p.time_s * 10.0).max(0.0) as u64);
    let sep = if p.min_separation_m.is_finite() {
        format!("{:.2} m", p.min_separation_m)
    } else {
        "-".into()
    };
    bar.set_message(format!(
        "{:6.1}/{:.0} s · arrived {} · lost {} · min sep {sep}",
        p.time_s, p.time_limit_s, p.arrived, p.lost
    ));
}

fn signal(process: &Process, sig: libc::c_int) {
    if let Ok(pid) = libc::pid_t::try_from(process.child.id()) {
        // Safety: kill only sends a signal to our own child.
        unsafe {
            libc::kill(pid, sig);
        }
    }
}

/// Ends every process still running: a grace period after the world's stop, then SIGKILL.
fn stop_all(processes: &mut [Process]) {
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let mut running = 0;
        for p in processes.iter_mut().filter(|p| p.status.is_none()) {
            match p.child.try_wait() {
                Ok(Some(status)) => p.status = Some(status),
                _ => running += 1,
            }
        }
        if running == 0 {
            return;
        }
        if Instant::now() > deadline {
            for p in processes.iter_mut().filter(|p| p.status.is_none()) {
                tracing::warn!("{} did not stop: killing it", p.role);
                let _ = p.child.kill();
                p.status = p.child.wait().ok();
            }
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn write_process_table(out: &Path, processes: &[Process]) {
    let mut text = String::from("role,pid,exit\n");
    for p in processes {
        let exit = p
            .status
            .map_or("running".to_string(), |s| s.to_string().replace(',', ";"));
        text.push_str(&format!("{},{},{}\n", p.role, p.child.id(), exit));
    }
    let _ = crate::outcome::write_file(&out.join("processes.csv"), text.as_bytes());
}

/// Creates `out`, refusing one that already holds a run unless `force`, and proves it writable.
fn prepare_out_dir(out: &Path, force: bool) -> Result<(), CliError> {
    let bad = |message: String| CliError {
        message,
        code: EXIT_BAD_INPUT,
    };
    if out.join("summary.json").exists() && !force {
        return Err(bad(format!(
            "{}: already holds a run (summary.json); pass --force to overwrite",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| {
        bad(format!(
            "{}: cannot create the output directory: {e}",
            out.display()
        ))
    })?;
    let probe = out.join(".write-probe");
    std::fs::File::create(&probe)
        .and_then(|mut f| f.write_all(b"ok"))
        .map_err(|e| {
            bad(format!(
                "{}: output directory is not writable: {e}",
                out.display()
            ))
        })?;
    let _ = std::fs::remove_file(probe);
    // With --force, the old run's results go first, so nothing of it is mistaken for this run's.
    for file in RESULT_FILES {
        let _ = std::fs::remove_file(out.join(file));
    }
    Ok(())
}

/// Every file a run writes into its output directory.
const RESULT_FILES: [&str; 7] = [
    "summary.json",
    "flight.csv",
    "events.csv",
    "agents.csv",
    "processes.csv",
    "top_view.svg",
    "separation.svg",
];

/// `YYYYMMDD-HHMMSS` in UTC, for the default output directory.
fn utc_timestamp() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn an_existing_run_is_refused_without_force() {
        let dir = std::env::temp_dir().join(format!("urban-swarm-outdir-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        std::fs::write(dir.join("summary.json"), "{}").expect("summary");
        assert!(prepare_out_dir(&dir, false).is_err());
        assert!(prepare_out_dir(&dir, true).is_ok());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
