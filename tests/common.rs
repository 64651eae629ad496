//! Helpers shared by the end-to-end tests in this folder (each includes this file).
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The four-UAV test scenario.
pub const FOUR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/scenarios/four_uavs.toml");

/// The repository's root.
pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// `swarm ARGS` run from the repository's root, to its end.
pub fn swarm_at_root(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarm"))
        .current_dir(ROOT)
        .args(args)
        .output()
        .expect("run swarm")
}

/// A directory of this test process under the temp dir, removed on drop.
pub struct OutDir(pub PathBuf);

impl OutDir {
    /// A fresh, empty directory named by `tag` and this process's id.
    pub fn new(tag: &str) -> OutDir {
        let dir = std::env::temp_dir().join(format!("urban-swarm-test-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        OutDir(dir)
    }
}

/// A fresh directory named by `tag`, made now and removed on drop.
pub fn scratch(tag: &str) -> OutDir {
    let dir = OutDir::new(tag);
    std::fs::create_dir_all(&dir.0).expect("scratch dir");
    dir
}

impl Drop for OutDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `swarm run` of `scenario` into `out` with `extra` flags, to its end.
pub fn swarm_run(scenario: &str, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["run", "--quiet", "--scenario", scenario, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("start swarm run")
}

/// The run id and the (role, pid) list of the launcher's line `run ID: N processes: …`.
pub fn process_line(line: &str) -> (String, Vec<(String, i32)>) {
    let (head, list) = line.split_once(" processes: ").expect("process list");
    let run = head
        .trim_start_matches("run ")
        .split(':')
        .next()
        .expect("run id")
        .to_string();
    let pids = list
        .split(", ")
        .map(|e| {
            let (role, pid) = e.rsplit_once(' ').expect("role pid");
            (role.to_string(), pid.parse().expect("pid"))
        })
        .collect();
    (run, pids)
}

/// The run id and processes that a finished `swarm run` printed first.
pub fn started_processes(stdout: &str) -> (String, Vec<(String, i32)>) {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("run "))
        .expect("the launcher prints its processes");
    process_line(line)
}

/// One row of `flight.csv`: time, vehicle, position.
pub struct Row {
    /// Simulated time (s).
    pub time_s: f64,
    /// Vehicle id.
    pub id: u32,
    /// True position (m).
    pub p: [f64; 3],
}

/// Every row of the run's `flight.csv`.
pub fn flight_rows(out: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(out.join("flight.csv")).expect("flight.csv");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |k: usize| f[k].parse::<f64>().expect("number");
            Row {
                time_s: num(0),
                id: f[1].parse().expect("id"),
                p: [num(2), num(3), num(4)],
            }
        })
        .collect()
}

/// The run's `summary.json`.
pub fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary.json"))
        .expect("summary parses")
}

/// A `swarm run` in the background, with the processes it reported starting.
pub struct LiveRun {
    /// The launcher.
    pub child: Child,
    /// The run id.
    pub run: String,
    /// (role, pid) of every process the launcher started.
    pub pids: Vec<(String, i32)>,
    /// The launcher's stdout up to its process list.
    pub stdout: Vec<String>,
}

impl LiveRun {
    /// Starts `swarm run` of the four-UAV scenario into `out` with `extra` flags.
    pub fn start(out: &Path, extra: &[&str]) -> LiveRun {
        LiveRun::start_with(FOUR, out, extra)
    }

    /// Starts `swarm run` of `scenario` into `out` with `extra` flags.
    pub fn start_with(scenario: &str, out: &Path, extra: &[&str]) -> LiveRun {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_swarm"));
        cmd.args(["run", "--quiet", "--scenario", scenario, "--out"])
            .arg(out)
            .args(extra);
        LiveRun::spawn(cmd)
    }

    /// Spawns `cmd` (a `swarm run`) and reads the processes it reports starting.
    pub fn spawn(mut cmd: Command) -> LiveRun {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start swarm run");
        let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
        let mut stdout = Vec::new();
        let line = loop {
            let l = lines
                .next()
                .expect("the launcher prints its processes")
                .expect("utf-8");
            stdout.push(l.clone());
            if l.starts_with("run ") {
                break l;
            }
        };
        let (run, pids) = process_line(&line);
        // Keep draining stdout so the launcher never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines.map_while(Result::ok) {});
        LiveRun {
            child,
            run,
            pids,
            stdout,
        }
    }

    /// The pid of `role` ("world", "agent 3").
    pub fn pid(&self, role: &str) -> i32 {
        self.pids.iter().find(|p| p.0 == role).map(|p| p.1).expect("role")
    }

    /// Waits for the launcher to exit, at most `limit`.
    pub fn wait(&mut self, limit: Duration) -> Option<i32> {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status.code().unwrap_or(-1));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        None
    }
}

/// SIGKILL to `pid`.
pub fn sigkill(pid: i32) {
    let status = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
}

/// Whether `pid` runs (and is no zombie).
pub fn alive(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| s.split_whitespace().nth(2).is_none_or(|state| state != "Z"))
        .unwrap_or(false)
}

/// The processes of `pids` still alive after waiting at most `limit`.
pub fn wait_all_gone(pids: &[(String, i32)], limit: Duration) -> Vec<String> {
    let deadline = Instant::now() + limit;
    loop {
        let left: Vec<String> = pids
            .iter()
            .filter(|p| alive(p.1))
            .map(|p| format!("{} {}", p.0, p.1))
            .collect();
        if left.is_empty() || Instant::now() > deadline {
            return left;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Waits until `path` holds at least `rows` lines, at most `limit`; panics after that.
pub fn wait_for_rows(path: &Path, rows: usize, limit: Duration) {
    let deadline = Instant::now() + limit;
    while std::fs::read_to_string(path).map_or(0, |t| t.lines().count()) < rows {
        assert!(
            Instant::now() < deadline,
            "{} never held {rows} rows",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The folder of the Foxglove checker (`tests/foxglove/check.mjs`).
fn foxglove_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/foxglove")
}

/// Installs the checker's pinned packages (`npm ci`) unless they are there; once a process.
/// A test that races a run calls it first, so that the install does not eat the run's time.
pub fn foxglove_packages() {
    static INSTALLED: std::sync::Mutex<bool> = std::sync::Mutex::new(false);
    let mut done = INSTALLED.lock().unwrap_or_else(|e| e.into_inner());
    let dir = foxglove_dir();
    if *done || dir.join("node_modules/.package-lock.json").exists() {
        *done = true;
        return;
    }
    let out = Command::new("npm")
        .args(["ci", "--no-audit", "--no-fund", "--loglevel=error"])
        .current_dir(&dir)
        .output()
        .expect("npm (Node.js 20 or later) is needed by the Foxglove conformance checks");
    assert!(
        out.status.success(),
        "npm ci in {}: {}",
        dir.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    *done = true;
}

/// Runs Foxglove's own packages on our outputs: `node check.mjs ARGS` (see the file). Returns
/// its JSON summary with its exit code as `"exit"`.
pub fn foxglove_check(args: &[&str]) -> serde_json::Value {
    foxglove_packages();
    let version = Command::new("node")
        .arg("--version")
        .output()
        .expect("node (Node.js 20 or later) is needed by the Foxglove conformance checks");
    let major: u32 = String::from_utf8_lossy(&version.stdout)
        .trim()
        .trim_start_matches('v')
        .split('.')
        .next()
        .and_then(|m| m.parse().ok())
        .unwrap_or(0);
    let mut node = Command::new("node");
    // Node 20 and 21 have the standard WebSocket client behind a flag; 22 has it by default.
    if major < 22 {
        node.arg("--experimental-websocket");
    }
    let out = node
        .arg(foxglove_dir().join("check.mjs"))
        .args(args)
        .output()
        .expect("run node");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut summary: serde_json::Value = serde_json::from_str(stdout.lines().next().unwrap_or(""))
        .unwrap_or_else(|e| {
            panic!(
                "check.mjs {args:?} printed no summary ({e}): {stdout}{}",
                String::from_utf8_lossy(&out.stderr)
            )
        });
    summary["exit"] = out.status.code().into();
    summary
}

/// `swarm scenario check` accepts `scenario`, and `swarm run` flies it (no recording) with all
/// 16 vehicles arriving and no collision with another vehicle, a building or the ground.
pub fn checks_and_flies_clean(scenario: &Path, tag: &str) {
    let path = scenario.to_str().expect("a UTF-8 path");
    let check = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["scenario", "check", path])
        .output()
        .expect("swarm scenario check");
    assert_eq!(
        check.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let run_dir = OutDir::new(tag);
    let run = swarm_run(path, &run_dir.0, &["--no-mcap"]);
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let s = summary(&run_dir.0);
    assert_eq!(s["arrived"], 16, "{s}");
    for key in ["vehicle_collisions", "building_collisions", "ground_collisions"] {
        assert_eq!(s[key], 0, "{key}: {s}");
    }
}
