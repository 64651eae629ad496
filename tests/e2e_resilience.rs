//! Resilience as a user tests it: agents killed on a schedule and from outside, the world
//! killed, the launcher killed. The swarm copes, nothing hangs, nothing is left behind.

use std::process::Command;
use std::time::{Duration, Instant};

#[path = "common.rs"]
mod common;
use common::{FOUR, LiveRun, OutDir, sigkill, summary, wait_all_gone, wait_for_rows};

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
    // The wall-clock detection delay is reported (how long it is depends on the machine's
    // load, so it is not asserted).
    let ms: f64 = lost
        .split("detected ")
        .nth(1)
        .and_then(|r| r.split(" ms").next())
        .and_then(|v| v.parse().ok())
        .expect("detection delay in the detail");
    assert!(ms.is_finite() && ms >= 0.0, "detection delay {ms} ms");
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
    // In flight (log flushed once), however long the start took.
    wait_for_rows(&out.0.join("flight.csv"), 4 * 25 + 2, Duration::from_secs(60));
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
    // Killed once the flight is under way (its log flushed at least once), however long the
    // processes took to start on a busy machine.
    wait_for_rows(&out.0.join("flight.csv"), 4 * 25 + 2, Duration::from_secs(60));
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
        // Every row has all the header's columns (flight.csv has 16).
        log.lines().skip(1).all(|l| l.split(',').count() == 16),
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
