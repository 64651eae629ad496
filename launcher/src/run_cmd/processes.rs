//! The run's child processes: starting the world and the agents, following the world's
//! stdout (progress, kill and restart requests), signals, and stopping everything at the end.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use config::world_lines::{Progress, WorldLine};
use indicatif::{ProgressBar, ProgressStyle};

use crate::outcome::CliError;

/// Starts agent processes of one run.
pub(super) struct AgentSpawner {
    pub exe: PathBuf,
    pub run: String,
    pub root: String,
    pub agents: u32,
    /// The scenario's radio-cell density limit, passed to every agent.
    pub cell_capacity: u32,
    /// The run's clock mode, passed to every agent.
    pub clock: config::scenario::ClockMode,
}

impl AgentSpawner {
    /// Starts agent `id`.
    pub fn spawn(&self, id: u32) -> Result<Process, CliError> {
        let launch = hosts::agent_process::AgentLaunch {
            exe: &self.exe,
            run: &self.run,
            root: &self.root,
            agents: self.agents,
            cell_capacity: self.cell_capacity,
            clock: self.clock.name(),
        };
        let cmd = launch.command(id);
        spawn(cmd, &format!("agent {id}"), Stdio::null())
    }
}

/// A started child process of the run.
pub(super) struct Process {
    pub role: String,
    pub child: Child,
    pub status: Option<ExitStatus>,
}

/// Starts `cmd` as the run's `role`; it dies with the launcher.
pub(super) fn spawn(mut cmd: Command, role: &str, stdout: Stdio) -> Result<Process, CliError> {
    cmd.stdin(Stdio::null()).stdout(stdout).stderr(Stdio::inherit());
    // The child dies with the launcher: no orphans if the launcher is killed.
    hosts::agent_process::die_with_parent(&mut cmd);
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

/// The world's stdout, read on a thread of its own, and the progress bar it drives.
pub(super) struct ProgressReader {
    pub bar: ProgressBar,
    pub reader: std::thread::JoinHandle<()>,
    lines: mpsc::Receiver<String>,
}

/// Follows the world's stdout on a thread; the bar is hidden when `quiet`.
pub(super) fn progress_reader(world: &mut Process, time_limit_s: f64, quiet: bool) -> ProgressReader {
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

/// How the run ended, as the launcher saw it.
pub(super) struct Ending {
    /// The world's exit, `None` when it had to be killed.
    pub world: Option<ExitStatus>,
    /// An agent found its radio cell over the scenario's density limit (it said so itself).
    pub cell_full: bool,
}

/// Waits for the world to end, updating the progress bar; on Ctrl-C, or when an agent's radio
/// cell is full, asks it to stop.
pub(super) fn supervise(
    processes: &mut Vec<Process>,
    stop: &AtomicBool,
    progress: &ProgressReader,
    agents: &AgentSpawner,
    mut remote: Option<&mut super::multi_host::Remote>,
) -> Ending {
    let mut asked_to_stop: Option<Instant> = None;
    let mut cell_full = false;
    loop {
        while let Ok(line) = progress.lines.try_recv() {
            act_on(processes, &progress.bar, &line, agents, remote.as_deref());
        }
        if let Some(r) = remote.as_deref_mut() {
            for line in r.news() {
                say(&progress.bar, line);
            }
            if let Some(why) = r.relay_failed()
                && asked_to_stop.is_none()
            {
                say(
                    &progress.bar,
                    format!("the relay to the hosts stopped ({why}): stopping the run"),
                );
                asked_to_stop = Some(Instant::now());
                signal(&processes[0], libc::SIGINT);
            }
        }
        for p in processes.iter_mut().skip(1).filter(|p| p.status.is_none()) {
            if let Ok(Some(status)) = p.child.try_wait() {
                p.status = Some(status);
                cell_full |= status.code() == Some(i32::from(crate::process_cmds::EXIT_CELL_FULL));
            }
        }
        if cell_full && asked_to_stop.is_none() {
            asked_to_stop = Some(Instant::now());
            signal(&processes[0], libc::SIGINT);
        }
        let world = &mut processes[0];
        if let Ok(Some(status)) = world.child.try_wait() {
            world.status = Some(status);
            while let Ok(line) = progress.lines.recv_timeout(Duration::from_millis(100)) {
                act_on(processes, &progress.bar, &line, agents, remote.as_deref());
            }
            return Ending {
                world: Some(status),
                cell_full,
            };
        }
        if stop.load(Ordering::Relaxed) && asked_to_stop.is_none() {
            asked_to_stop = Some(Instant::now());
            // The world writes an interrupted summary and stops the agents itself.
            signal(&processes[0], libc::SIGINT);
        }
        if asked_to_stop.is_some_and(|t| t.elapsed() > Duration::from_secs(10)) {
            return Ending {
                world: None,
                cell_full,
            };
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Prints `said` above the progress bar (or alone when it is hidden).
fn say(bar: &ProgressBar, said: String) {
    if bar.is_hidden() {
        println!("{said}")
    } else {
        bar.println(said)
    }
}

/// A line from the world: progress, or a request for the launcher (which owns the processes,
/// or passes the request to the vehicle's host).
fn act_on(
    processes: &mut Vec<Process>,
    bar: &ProgressBar,
    line: &str,
    agents: &AgentSpawner,
    remote: Option<&super::multi_host::Remote>,
) {
    let say = |said: String| say(bar, said);
    // Anything else the world prints is its own log, not for the launcher to act on.
    let Ok(line) = line.parse::<WorldLine>() else {
        return;
    };
    match (line, remote) {
        (WorldLine::Restart { id }, Some(r)) => say(r.restart(id)),
        (WorldLine::Kill { id }, Some(r)) => say(r.kill(id)),
        (WorldLine::Restart { id }, None) => match agents.spawn(id) {
            Ok(p) => {
                say(format!("restarted agent {id} (pid {})", p.child.id()));
                processes.push(p);
            }
            Err(e) => say(format!("could not restart agent {id}: {}", e.message)),
        },
        (WorldLine::Kill { id }, None) => {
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
        (WorldLine::Progress(p), _) => show_progress(bar, &p),
    }
}

/// Moves the bar to a progress line's simulated time and shows its figures.
pub(super) fn show_progress(bar: &ProgressBar, p: &Progress) {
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

/// Sends `sig` to one of our children.
fn signal(process: &Process, sig: libc::c_int) {
    if let Ok(pid) = libc::pid_t::try_from(process.child.id()) {
        // Safety: kill only sends a signal to our own child.
        unsafe {
            libc::kill(pid, sig);
        }
    }
}

/// Ends every process still running: a grace period after the world's stop, then SIGKILL.
pub(super) fn stop_all(processes: &mut [Process]) {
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

/// Writes `processes.csv`: each process's role, pid, exit status and host (`local` for this
/// one), with `remote`'s processes of other hosts as they reported them.
pub(super) fn write_process_table(
    out: &Path,
    processes: &[Process],
    remote: &[(String, hosts::control::ProcessRow)],
) {
    let mut text = String::from("role,pid,exit,host\n");
    for p in processes {
        let exit = p
            .status
            .map_or("running".to_string(), |s| s.to_string().replace(',', ";"));
        text.push_str(&format!("{},{},{},local\n", p.role, p.child.id(), exit));
    }
    for (host, row) in remote {
        text.push_str(&format!("{},{},{},{host}\n", row.role, row.pid, row.exit));
    }
    let _ = crate::outcome::write_file(&out.join("processes.csv"), text.as_bytes());
}
