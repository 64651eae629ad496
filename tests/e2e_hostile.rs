//! Hostile peers and interrupted runs as a user meets them: a rogue process flooding the radio
//! with garbage, two runs on one machine at once, Ctrl-C in the middle of a mission.

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[path = "common.rs"]
mod common;
use common::{FOUR, LiveRun, OutDir, summary, wait_all_gone, wait_for_rows};

/// The prefix iceoryx2 0.10 gives every resource of a process without its own config.
const ICEORYX2_DEFAULT_PREFIX: &str = "iox2_";

fn flight(out: &Path) -> String {
    std::fs::read_to_string(out.join("flight.csv")).expect("flight.csv")
}

#[test]
fn a_rogue_publisher_is_refused_counted_and_changes_nothing() {
    let (clean, attacked) = (OutDir::new("rogue-clean"), OutDir::new("rogue-attacked"));
    // Paced at 3× real time so the rogue has a whole mission to attack.
    let mut run = LiveRun::start(&attacked.0, &["--speed", "3"]);
    let rogue = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["rogue", "--run", &run.run, "--rate-hz", "200", "--seconds", "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the rogue");
    let reference = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["run", "--quiet", "--scenario", FOUR, "--out"])
        .arg(&clean.0)
        .output()
        .expect("clean run");
    assert_eq!(reference.status.code(), Some(0), "the clean run completes");
    assert_eq!(
        run.wait(Duration::from_secs(120)),
        Some(0),
        "the attacked run completes"
    );
    let rogue = rogue.wait_with_output().expect("the rogue ends with the run");
    let said = String::from_utf8_lossy(&rogue.stdout);
    assert!(
        rogue.status.success(),
        "rogue failed: {said}{}",
        String::from_utf8_lossy(&rogue.stderr)
    );
    let sent: u64 = said
        .lines()
        .find_map(|l| l.strip_prefix("rogue: sent "))
        .and_then(|l| l.split(' ').next())
        .and_then(|n| n.parse().ok())
        .expect("the rogue says how much it sent");
    assert!(sent > 1000, "the rogue sent only {sent}: {said}");

    let s = summary(&attacked.0);
    assert_eq!(s["vehicle_collisions"], 0);
    assert_eq!(s["building_collisions"], 0);
    assert_eq!(s["arrived"], 4);
    let rejected = &s["messages"]["rejected"];
    for reason in config::wire::REJECTION_REASONS {
        assert!(
            rejected[reason].as_u64().is_some_and(|n| n > 0),
            "no '{reason}' garbage was refused: {rejected}"
        );
    }
    assert_eq!(summary(&clean.0)["messages"]["rejected"]["total"], 0);
    // Every garbage state was refused before use, so the lockstep flight is bit for bit the
    // clean run's.
    assert!(
        flight(&attacked.0) == flight(&clean.0),
        "the rogue changed the flight"
    );
}

#[test]
fn two_concurrent_runs_never_meet() {
    let (a, b) = (OutDir::new("concurrent-a"), OutDir::new("concurrent-b"));
    let iceoryx2_default = || {
        let mut names: Vec<String> = std::fs::read_dir("/dev/shm")
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        names.retain(|n| n.starts_with(ICEORYX2_DEFAULT_PREFIX));
        names
    };
    let before = iceoryx2_default();
    let mut first = LiveRun::start(&a.0, &["--speed", "4"]);
    let mut second = LiveRun::start(&b.0, &["--speed", "4"]);
    assert_ne!(first.run, second.run);
    // While both fly, each has shared memory under its own prefix and none is created under
    // iceoryx2's default prefix, which every process not given the run's config would share.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let files_a = config::ipc::leftover_run_files(&first.run);
        let files_b = config::ipc::leftover_run_files(&second.run);
        if !files_a.is_empty() && !files_b.is_empty() {
            break;
        }
        assert!(Instant::now() < deadline, "both runs have shared memory");
        std::thread::sleep(Duration::from_millis(20));
    }
    let stray: Vec<String> = iceoryx2_default()
        .into_iter()
        .filter(|f| !before.contains(f))
        .collect();
    assert!(
        stray.is_empty(),
        "shared memory outside the runs' prefixes: {stray:?}"
    );
    assert_eq!(first.wait(Duration::from_secs(120)), Some(0));
    assert_eq!(second.wait(Duration::from_secs(120)), Some(0));
    let (sa, sb) = (summary(&a.0), summary(&b.0));
    // Had either heard the other, its agents would have received more, or refused the other
    // run's copies of the same vehicle ids as replays.
    assert_eq!(sa["messages"], sb["messages"]);
    assert_eq!(sa["messages"]["rejected"]["total"], 0);
    assert!(flight(&a.0) == flight(&b.0), "identical runs flew differently");
}

#[test]
fn ctrl_c_ends_every_process_and_leaves_a_readable_log() {
    let out = OutDir::new("sigint");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_swarm"));
    cmd.args(["run", "--quiet", "--speed", "1", "--scenario", FOUR, "--out"])
        .arg(&out.0)
        // Its own process group, as a shell gives a foreground job: Ctrl-C goes to all of it.
        .process_group(0);
    let mut run = LiveRun::spawn(cmd);
    let group = run.child.id() as i32;
    let log = out.0.join("flight.csv");
    wait_for_rows(&log, 300, Duration::from_secs(60));
    // Safety: signals the test's own child process group.
    assert_eq!(unsafe { libc::kill(-group, libc::SIGINT) }, 0);
    let code = run.wait(Duration::from_secs(30));
    assert_eq!(code, Some(130), "the launcher reports the interruption");
    let left = wait_all_gone(&run.pids, Duration::from_secs(10));
    assert!(left.is_empty(), "still running after Ctrl-C: {left:?}");

    match std::fs::read(out.0.join("summary.json")) {
        Ok(bytes) => {
            let s: serde_json::Value = serde_json::from_slice(&bytes).expect("a complete summary");
            assert_eq!(s["interrupted"], true);
            assert!(s["sim_s"].as_f64().is_some_and(|t| t > 0.0));
        }
        Err(e) => assert_eq!(e.kind(), std::io::ErrorKind::NotFound),
    }
    let text = std::fs::read_to_string(&log).expect("flight.csv");
    let mut lines = text.lines();
    let columns = lines.next().expect("header").split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() >= 300);
    for row in &rows {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields.len(), columns, "a cut row: {row}");
        assert!(fields[0].parse::<f64>().is_ok(), "unreadable row: {row}");
    }
    // The recording reads up to the interruption: every message whole, as many poses as rows
    // logged (all of them when the world finished the file, up to its last whole chunk if not).
    let mcap = std::fs::read(out.0.join("flight.mcap")).expect("flight.mcap");
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let mut poses = 0;
    for m in mcap::MessageStream::new_with_options(&mcap, options).expect("an MCAP file") {
        let Ok(m) = m else { break };
        let _: serde_json::Value = serde_json::from_slice(&m.data).expect("a whole JSON message");
        poses += usize::from(m.channel.topic.ends_with("/pose"));
    }
    assert!(
        poses > 0 && poses <= rows.len(),
        "{poses} poses against {} rows",
        rows.len()
    );
    if out.0.join("summary.json").exists() {
        assert_eq!(poses, rows.len(), "a finished recording holds every logged pose");
    }
    assert!(
        std::fs::read_dir(&out.0)
            .expect("out")
            .flatten()
            .all(|e| !e.file_name().to_string_lossy().ends_with(".tmp")),
        "a temporary file was left behind"
    );
}
