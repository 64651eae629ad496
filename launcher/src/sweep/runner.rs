//! Runs the cells of a sweep: finished runs are kept, the others are started `jobs` at a
//! time through a [`Launcher`] (a `swarm run` child process, or a stand-in in tests).

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;

use super::{SweepError, write_atomic};

/// Exit code `swarm run` gives for bad input.
const EXIT_BAD_INPUT: i32 = 2;

/// One run to do: where it goes and the `swarm run` flags after `--out DIR`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunJob {
    /// The run's key (its directory name).
    pub key: String,
    /// Its output directory, `DIR/runs/<key>`.
    pub dir: PathBuf,
    /// `--scenario F --clock lockstep --broadcast-ms B … --seed S`.
    pub args: Vec<String>,
}

/// Starts one run and waits for it; returns its exit code (128 + signal when killed).
pub trait Launcher: Sync {
    /// Runs `job` to its end, writing `summary.json` into `job.dir`.
    fn launch(&self, job: &RunJob) -> Result<i32, SweepError>;
}

/// What the sweep knows of one run at the end.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Exit code of `swarm run`, if it ran (now or in an earlier sweep).
    pub exit_code: Option<i32>,
    /// Its `summary.json`, when complete (parses, not interrupted).
    pub summary: Option<Value>,
    /// Whether it was finished before this sweep started (so not run again).
    pub reused: bool,
}

/// The `summary.json` in `dir` if it is complete: it parses and `interrupted` is false.
pub fn complete_summary(dir: &Path) -> Option<Value> {
    let bytes = std::fs::read(dir.join("summary.json")).ok()?;
    let summary: Value = serde_json::from_slice(&bytes).ok()?;
    (summary.get("interrupted") == Some(&Value::Bool(false))).then_some(summary)
}

/// The exit code a finished run recorded in `dir/exit_code`; for a run without one (made
/// by hand, or by `swarm run` outside a sweep), the code the world gives such a summary:
/// 0 when every live vehicle arrived and nothing collided, else 3.
fn recorded_exit_code(dir: &Path, summary: &Value) -> i32 {
    if let Some(code) = std::fs::read_to_string(dir.join("exit_code"))
        .ok()
        .and_then(|t| t.trim().parse().ok())
    {
        return code;
    }
    let n = |k: &str| summary.get(k).and_then(Value::as_u64).unwrap_or(0);
    let success = n("arrived") + n("lost") >= n("agents")
        && n("vehicle_collisions") == 0
        && n("building_collisions") == 0
        && n("ground_collisions") == 0;
    if success { 0 } else { 3 }
}

/// Runs every job without a complete summary, `jobs` at once, until done or `stop`;
/// returns one record per job, in the jobs' order. A run refused as bad input stops the
/// sweep with [`SweepError::RunRefused`] once the runs under way have ended.
pub fn run_all(
    jobs: &[RunJob],
    launcher: &dyn Launcher,
    parallel: usize,
    stop: &AtomicBool,
    bar: &ProgressBar,
) -> Result<Vec<RunRecord>, SweepError> {
    let mut records = finished_before(jobs);
    let pending: Vec<usize> = (0..jobs.len()).filter(|&k| !records[k].reused).collect();
    let reused = jobs.len() - pending.len();
    bar.set_length(jobs.len() as u64);
    bar.set_position(reused as u64);
    bar.reset_eta();
    say(
        bar,
        &format!(
            "{} runs: {reused} already finished, {} to run, {} at a time",
            jobs.len(),
            pending.len(),
            parallel.min(pending.len()).max(1)
        ),
    );
    let next = AtomicUsize::new(0);
    let refused = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<(usize, Result<i32, SweepError>)>();
    let mut first_error: Option<SweepError> = None;
    std::thread::scope(|scope| {
        for _ in 0..parallel.max(1).min(pending.len()) {
            let tx = tx.clone();
            let (next, refused, pending) = (&next, &refused, &pending);
            scope.spawn(move || {
                loop {
                    if stop.load(Ordering::Relaxed) || refused.load(Ordering::Relaxed) {
                        break;
                    }
                    let Some(&k) = pending.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    let result = launcher.launch(&jobs[k]);
                    if matches!(result, Ok(EXIT_BAD_INPUT) | Err(_)) {
                        refused.store(true, Ordering::Relaxed);
                    }
                    if tx.send((k, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (k, result) in rx {
            match result {
                Ok(code) => {
                    let (record, refusal) = record_exit(&jobs[k], code, bar);
                    records[k] = record;
                    if let Some(e) = refusal {
                        first_error.get_or_insert(e);
                    }
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
    });
    match first_error {
        Some(e) => Err(e),
        None => Ok(records),
    }
}

/// One record per job: complete summaries found in the job directories are reused.
fn finished_before(jobs: &[RunJob]) -> Vec<RunRecord> {
    jobs.iter()
        .map(|j| match complete_summary(&j.dir) {
            Some(s) => RunRecord {
                exit_code: Some(recorded_exit_code(&j.dir, &s)),
                summary: Some(s),
                reused: true,
            },
            None => RunRecord {
                exit_code: None,
                summary: None,
                reused: false,
            },
        })
        .collect()
}

/// Records a finished run's exit code beside it and says so; a run refused as bad input
/// also gives the error that stops the sweep.
fn record_exit(job: &RunJob, code: i32, bar: &ProgressBar) -> (RunRecord, Option<SweepError>) {
    let _ = write_atomic(&job.dir.join("exit_code"), format!("{code}\n").as_bytes());
    let summary = complete_summary(&job.dir);
    say(bar, &finished_line(job, code, summary.as_ref()));
    let refusal = (code == EXIT_BAD_INPUT).then(|| SweepError::RunRefused {
        key: job.key.clone(),
        message: last_error_line(&job.dir),
    });
    bar.inc(1);
    let record = RunRecord {
        exit_code: Some(code),
        summary,
        reused: false,
    };
    (record, refusal)
}

/// A progress bar of runs done out of the total, with the time left (hidden if `quiet`).
pub fn progress_bar(quiet: bool) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} runs {pos}/{len} [{bar:30}] {elapsed_precise}, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

fn say(bar: &ProgressBar, line: &str) {
    if bar.is_hidden() {
        println!("{line}");
    } else {
        bar.println(line);
    }
}

fn finished_line(job: &RunJob, code: i32, summary: Option<&Value>) -> String {
    let figure = |k: &str| {
        summary
            .and_then(|s| s.get(k))
            .and_then(Value::as_f64)
            .map_or("-".to_string(), |v| format!("{v:.2}"))
    };
    format!(
        "{}: exit {code}, min separation {} m, mission {} s, wall {} s",
        job.key,
        figure("min_separation_m"),
        figure("mission_time_s"),
        figure("wall_s")
    )
}

/// The last "error: …" line of a run's log, for a refused run's message.
fn last_error_line(dir: &Path) -> String {
    std::fs::read_to_string(dir.join(LOG_FILE))
        .ok()
        .and_then(|t| {
            t.lines()
                .rev()
                .find_map(|l| l.strip_prefix("error: ").map(str::to_string))
        })
        .unwrap_or_else(|| format!("see {}", dir.join(LOG_FILE).display()))
}

/// The run's stdout and stderr, in its directory.
pub const LOG_FILE: &str = "run.log";

/// Starts `swarm run` (this same executable) as a child process per run; forwards SIGINT
/// to it when `stop` is raised.
#[derive(Debug, Clone)]
pub struct ProcessLauncher {
    /// The `swarm` executable.
    pub exe: PathBuf,
    /// Raised on Ctrl-C.
    pub stop: Arc<AtomicBool>,
}

impl Launcher for ProcessLauncher {
    fn launch(&self, job: &RunJob) -> Result<i32, SweepError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| SweepError::Io { path, source }
        };
        std::fs::create_dir_all(&job.dir).map_err(io(&job.dir))?;
        let log_path = job.dir.join(LOG_FILE);
        let log = std::fs::File::create(&log_path).map_err(io(&log_path))?;
        let log_err = log.try_clone().map_err(io(&log_path))?;
        let mut cmd = Command::new(&self.exe);
        cmd.args(["run", "--quiet", "--force", "--out"])
            .arg(&job.dir)
            .args(&job.args)
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(log_err);
        // Safety: prctl only sets a flag of the calling (child) process, async-signal-safe.
        unsafe {
            cmd.pre_exec(|| {
                // The run dies with the sweep: no orphans if the sweep is killed.
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        let mut child = cmd.spawn().map_err(|source| SweepError::Launch {
            key: job.key.clone(),
            source,
        })?;
        let mut forwarded = false;
        loop {
            match child.try_wait() {
                Ok(Some(status)) => {
                    return Ok(status
                        .code()
                        .unwrap_or_else(|| 128 + status.signal().unwrap_or(0)));
                }
                Ok(None) => {}
                Err(source) => {
                    return Err(SweepError::Launch {
                        key: job.key.clone(),
                        source,
                    });
                }
            }
            if self.stop.load(Ordering::Relaxed) && !forwarded {
                forwarded = true;
                if let Ok(pid) = libc::pid_t::try_from(child.id()) {
                    // Safety: kill only sends a signal to our own child; `swarm run` then
                    // stops its processes and writes an interrupted summary.
                    unsafe {
                        libc::kill(pid, libc::SIGINT);
                    }
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_is_complete_only_when_it_parses_and_was_not_interrupted() {
        let dir = std::env::temp_dir().join(format!("urban-swarm-sweep-complete-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let write = |text: &str| std::fs::write(dir.join("summary.json"), text).expect("write");
        write("{\"interrupted\": true}");
        assert!(complete_summary(&dir).is_none());
        write("{\"interrupted\": fal");
        assert!(complete_summary(&dir).is_none());
        write("{\"interrupted\": false, \"agents\": 4, \"arrived\": 4, \"vehicle_collisions\": 1}");
        let s = complete_summary(&dir).expect("complete");
        assert_eq!(recorded_exit_code(&dir, &s), 3);
        std::fs::write(dir.join("exit_code"), "0\n").expect("write");
        assert_eq!(recorded_exit_code(&dir, &s), 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
