//! Resilience as a user tests it: agents killed on a schedule and from outside, the world
//! killed, the launcher killed. The swarm copes, nothing hangs, nothing is left behind.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[path = "common.rs"]
mod common;
use common::{OutDir, summary};

const FOUR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/scenarios/four_uavs.toml");

/// A `swarm run` in the background, with the processes it reported starting.
struct LiveRun {
    child: Child,
    run: String,
    pids: Vec<(String, i32)>,
    stdout: Vec<String>,
}

impl LiveRun {
    fn start(out: &Path, extra: &[&str]) -> LiveRun {
        let mut child = Command::new(env!("CARGO_BIN_EXE_swarm"))
            .args(["run", "--quiet", "--scenario", FOUR, "--out"])
            .arg(out)
            .args(extra)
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
        let (head, list) = line.split_once(" processes: ").expect("process list");
        let run = head
            .trim_start_matches("run ")
            .trim_end_matches(':')
            .split(':')
            .next()
            .expect("run")
            .to_string();
        let pids = list
            .split(", ")
            .map(|e| {
                let (role, pid) = e.rsplit_once(' ').expect("role pid");
                (role.to_string(), pid.parse().expect("pid"))
            })
            .collect();
        // Keep draining stdout so the launcher never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines.map_while(Result::ok) {});
        LiveRun {
            child,
            run,
            pids,
            stdout,
        }
    }

    fn pid(&self, role: &str) -> i32 {
        self.pids.iter().find(|p| p.0 == role).map(|p| p.1).expect("role")
    }

    /// Waits for the launcher to exit, at most `limit`.
    fn wait(&mut self, limit: Duration) -> Option<i32> {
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

fn sigkill(pid: i32) {
    let status = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
}

fn alive(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| s.split_whitespace().nth(2).is_none_or(|state| state != "Z"))
        .unwrap_or(false)
}

fn wait_all_gone(pids: &[(String, i32)], limit: Duration) -> Vec<String> {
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

#[test]
fn a_scheduled_kill_is_detected_at_once_and_its_cell_goes_to_a_team_mate() {
    let out = OutDir::new("schedule");
    let r = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["run", "--quiet", "--scenario", FOUR, "--kill", "1@8", "--out"])
        .arg(&out.0)
        .output()
        .expect("run");
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out.0);
    assert_eq!((s["arrived"].as_u64(), s["lost"].as_u64()), (Some(3), Some(1)));
    assert_eq!(s["vehicle_collisions"], 0);
    assert_eq!(s["building_collisions"], 0);
    let events = std::fs::read_to_string(out.0.join("events.csv")).expect("events");
    let lost = events
        .lines()
        .find(|l| l.contains(",lost,1,"))
        .expect("the loss is recorded");
    assert!(lost.starts_with("8.0000,"), "lost at the kill's tick: {lost}");
    let ms: f64 = lost
        .split("detected ")
        .nth(1)
        .and_then(|r| r.split(" ms").next())
        .and_then(|v| v.parse().ok())
        .expect("detection delay in the detail");
    assert!(ms < 500.0, "detected {ms} ms after the kill");
    // Vehicle 1 held team B's first cell (14); team-mate 3 gives up its cell 9 for it.
    assert!(
        events.contains("reassignment,3,1,,takes over cell 14 of lost vehicle 1; leaves cell 9"),
        "{events}"
    );
    assert_eq!(s["cells_covered"], 3);
}

#[test]
fn kill_9_of_an_agent_from_outside_during_a_wall_clock_run_is_survived() {
    let out = OutDir::new("outside");
    let mut run = LiveRun::start(&out.0, &["--clock", "wall"]);
    std::thread::sleep(Duration::from_secs(4));
    sigkill(run.pid("agent 2"));
    let code = run.wait(Duration::from_secs(90));
    assert_eq!(
        code,
        Some(0),
        "the run completes with the survivors ({:?})",
        run.stdout
    );
    let s = summary(&out.0);
    assert_eq!((s["arrived"].as_u64(), s["lost"].as_u64()), (Some(3), Some(1)));
    assert_eq!(s["vehicle_collisions"], 0);
    let events = std::fs::read_to_string(out.0.join("events.csv")).expect("events");
    assert!(
        events
            .lines()
            .any(|l| l.contains(",lost,2,") && l.contains("dead node detected")),
        "{events}"
    );
    assert!(wait_all_gone(&run.pids, Duration::from_secs(5)).is_empty());
    assert!(config::ipc::leftover_run_files(&run.run).is_empty());
}

#[test]
fn killing_the_world_stops_the_run_with_an_error_and_leaves_nothing_behind() {
    let out = OutDir::new("world");
    let mut run = LiveRun::start(&out.0, &["--clock", "wall"]);
    std::thread::sleep(Duration::from_secs(3));
    sigkill(run.pid("world"));
    let code = run
        .wait(Duration::from_secs(30))
        .expect("the launcher exits, it does not hang");
    assert_ne!(code, 0, "a dead world is a failed run");
    let left = wait_all_gone(&run.pids, Duration::from_secs(5));
    assert!(left.is_empty(), "still running: {left:?}");
    assert!(
        config::ipc::leftover_run_files(&run.run).is_empty(),
        "shared memory left behind"
    );
    // The flight log written before the crash is still readable.
    let log = std::fs::read_to_string(out.0.join("flight.csv")).expect("flight.csv");
    assert!(
        log.lines().count() > 4 * 25,
        "at least half a second of flight was logged"
    );
    assert!(
        log.lines().skip(1).all(|l| l.split(',').count() == 15),
        "no torn rows"
    );
}

#[test]
fn killing_the_launcher_ends_world_and_agents_and_leaves_nothing_behind() {
    let out = OutDir::new("launcher");
    let mut run = LiveRun::start(&out.0, &["--clock", "wall"]);
    std::thread::sleep(Duration::from_secs(3));
    let _ = run.child.kill();
    let _ = run.child.wait();
    let left = wait_all_gone(&run.pids, Duration::from_secs(15));
    assert!(left.is_empty(), "orphans: {left:?}");
    let deadline = Instant::now() + Duration::from_secs(5);
    while !config::ipc::leftover_run_files(&run.run).is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(
        config::ipc::leftover_run_files(&run.run).is_empty(),
        "shared memory left behind"
    );
    let s = summary(&out.0);
    assert_eq!(s["interrupted"], true, "the world wrote an interrupted summary");
}

#[test]
fn a_restarted_vehicle_rejoins_from_the_start_area_and_the_mission_completes() {
    let out = OutDir::new("restart");
    let r = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args([
            "run",
            "--quiet",
            "--scenario",
            FOUR,
            "--kill",
            "0@6",
            "--restart",
            "0@9",
            "--out",
        ])
        .arg(&out.0)
        .output()
        .expect("run");
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(stdout.contains("restarted agent 0 (pid "), "{stdout}");
    let s = summary(&out.0);
    assert_eq!((s["arrived"].as_u64(), s["lost"].as_u64()), (Some(4), Some(0)));
    assert_eq!(s["vehicle_collisions"], 0);
    assert_eq!(s["building_collisions"], 0);
    let events = std::fs::read_to_string(out.0.join("events.csv")).expect("events");
    assert!(
        events
            .lines()
            .any(|l| l.starts_with("9.0000,restart,0,") && l.contains("replacement launched")),
        "{events}"
    );
    let processes = std::fs::read_to_string(out.0.join("processes.csv")).expect("processes.csv");
    assert_eq!(
        processes.lines().filter(|l| l.starts_with("agent 0,")).count(),
        2,
        "{processes}"
    );
}
