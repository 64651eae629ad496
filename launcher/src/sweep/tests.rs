//! The sweep without processes: a stand-in launcher writes summaries and counts launches.

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;

use indicatif::ProgressBar;
use serde_json::Value;

use super::axes::AXES;
use super::grid::Grid;
use super::runner::{Launcher, RunJob};
use super::table::{WALL_TIME_COLUMNS, flatten};
use super::{SweepError, SweepPlan, sweep};

const FOUR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/scenarios/four_uavs.toml");

/// A temporary sweep directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("urban-swarm-sweep-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A real summary as the world writes it: `RunSummary` serialised.
fn summary_json(broadcast_ms: u32, seed: u64, collisions: u32) -> String {
    let scenario = config::load_scenario(std::path::Path::new(FOUR)).expect("scenario");
    let referee = world::referee::RefereeSummary {
        agents: 4,
        arrived: 4,
        lost: 0,
        vehicle_collisions: collisions,
        building_collisions: 0,
        ground_collisions: 0,
        min_altitude_m: 3.5,
        obstacle_collisions: 0,
        min_threat_clearance_m: f64::INFINITY,
        conflicts: 2 * collisions,
        min_separation_m: 8.0 - f64::from(broadcast_ms) / 100.0,
        min_separation_pair: Some((0, 1)),
        min_building_clearance_m: 2.5,
        mission_time_s: 20.8,
        all_arrived: true,
        tracking_error_mean_m: 1.7,
        tracking_error_max_m: 6.5,
    };
    let mut s = world::recorder::RunSummary::new(&scenario, &referee, 4);
    s.broadcast_ms = broadcast_ms;
    s.seed = seed;
    s.mpc_solve_ms.p50 = 0.13;
    s.messages.sent = 2080;
    s.sim_s = 20.8;
    s.wall_s = 0.4;
    serde_json::to_string_pretty(&s).expect("serialise")
}

/// Writes a summary per launch (colliding at `collide_from_ms` and slower) and counts them.
struct FakeLauncher {
    launched: Mutex<Vec<String>>,
    collide_from_ms: u32,
    exit_code: i32,
}

impl FakeLauncher {
    fn new(collide_from_ms: u32) -> FakeLauncher {
        FakeLauncher {
            launched: Mutex::new(Vec::new()),
            collide_from_ms,
            exit_code: 0,
        }
    }

    fn launched(&self) -> Vec<String> {
        self.launched.lock().expect("lock").clone()
    }
}

fn arg(job: &RunJob, flag: &str) -> String {
    let k = job.args.iter().position(|a| a == flag).expect("flag");
    job.args[k + 1].clone()
}

impl Launcher for FakeLauncher {
    fn launch(&self, job: &RunJob) -> Result<i32, SweepError> {
        self.launched.lock().expect("lock").push(job.key.clone());
        if self.exit_code == 2 {
            return Ok(2);
        }
        let b: u32 = arg(job, "--broadcast-ms").parse().expect("number");
        let seed: u64 = arg(job, "--seed").parse().expect("number");
        let collisions = u32::from(b >= self.collide_from_ms);
        std::fs::create_dir_all(&job.dir).expect("dir");
        std::fs::write(job.dir.join("summary.json"), summary_json(b, seed, collisions)).expect("write");
        Ok(if collisions > 0 { 3 } else { 0 })
    }
}

fn plan(out: &TempDir, broadcast: &[&str], seeds: u64) -> SweepPlan {
    let b: Vec<String> = broadcast.iter().map(|s| s.to_string()).collect();
    let grid = Grid::from_raw(&[(&AXES[0], Some(&b))], seeds).expect("grid");
    SweepPlan {
        grid,
        scenario_path: PathBuf::from(FOUR),
        scenario: config::load_scenario(std::path::Path::new(FOUR)).expect("scenario"),
        scenario_bytes: std::fs::read(FOUR).expect("bytes"),
        out: out.0.clone(),
        jobs: 2,
        fixed: Default::default(),
    }
}

fn csv(out: &TempDir) -> Vec<Vec<String>> {
    std::fs::read_to_string(out.0.join("sweep.csv"))
        .expect("sweep.csv")
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn sweep_csv_has_a_column_for_every_summary_key_and_one_row_per_run_in_grid_order() {
    let out = TempDir::new("columns");
    let launcher = FakeLauncher::new(u32::MAX);
    let p = plan(&out, &["40", "160"], 2);
    sweep(&p, &launcher, &AtomicBool::new(false), &ProgressBar::hidden()).expect("sweep");
    let rows = csv(&out);
    let summary: Value = serde_json::from_str(&summary_json(40, 1, 0)).expect("json");
    let keys: Vec<String> = flatten(&summary).into_iter().map(|(k, _)| k).collect();
    assert!(keys.len() >= 28, "{keys:?}");
    for key in keys.iter().chain(&["exit_code".to_string(), "run".to_string()]) {
        assert!(rows[0].contains(key), "no column {key} in {:?}", rows[0]);
    }
    assert!(rows[0].contains(&"messages_sent".to_string()));
    assert!(rows[0].contains(&"mpc_solve_ms_p50".to_string()));
    assert_eq!(
        &rows[0][rows[0].len() - WALL_TIME_COLUMNS.len()..],
        WALL_TIME_COLUMNS
    );
    let run: Vec<&str> = rows[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(run, ["b40-s1", "b40-s2", "b160-s1", "b160-s2"]);
    let col = |name: &str| rows[0].iter().position(|c| c == name).expect("column");
    assert_eq!(rows[3][col("broadcast_ms")], "160");
    assert_eq!(rows[3][col("min_separation_m")], "6.400000");
    assert_eq!(rows[3][col("messages_sent")], "2080");
    assert_eq!(rows[3][col("exit_code")], "0");
    assert_eq!(rows[3][col("interrupted")], "false");
}

#[test]
fn resume_keeps_a_finished_run_and_launches_only_the_others() {
    let out = TempDir::new("resume");
    let finished = out.0.join("runs/b40-s1");
    std::fs::create_dir_all(&finished).expect("dir");
    let text = summary_json(40, 1, 0).replace("\"arrived\": 4", "\"arrived\": 3");
    std::fs::write(finished.join("summary.json"), &text).expect("write");
    // An interrupted summary is not finished: that run is done again.
    std::fs::create_dir_all(out.0.join("runs/b80-s1")).expect("dir");
    std::fs::write(
        out.0.join("runs/b80-s1/summary.json"),
        summary_json(80, 1, 0).replace("\"interrupted\": false", "\"interrupted\": true"),
    )
    .expect("write");
    let launcher = FakeLauncher::new(u32::MAX);
    let p = plan(&out, &["40", "80", "160"], 1);
    let outcome = sweep(&p, &launcher, &AtomicBool::new(false), &ProgressBar::hidden()).expect("sweep");
    let mut launched = launcher.launched();
    launched.sort();
    assert_eq!(launched, ["b160-s1", "b80-s1"]);
    assert_eq!(
        std::fs::read_to_string(finished.join("summary.json")).expect("kept"),
        text
    );
    assert!(outcome.records[0].reused && !outcome.records[1].reused);
    // Its exit code is the world's verdict on that summary: not every vehicle arrived.
    assert_eq!(outcome.records[0].exit_code, Some(3));
    let first = csv(&out);
    let again = FakeLauncher::new(u32::MAX);
    sweep(&p, &again, &AtomicBool::new(false), &ProgressBar::hidden()).expect("sweep");
    assert!(again.launched().is_empty());
    assert_eq!(csv(&out), first);
}

#[test]
fn a_stopped_sweep_launches_nothing_more_and_still_writes_what_finished() {
    let out = TempDir::new("stopped");
    let launcher = FakeLauncher::new(u32::MAX);
    let p = plan(&out, &["40", "160"], 1);
    let outcome = sweep(&p, &launcher, &AtomicBool::new(true), &ProgressBar::hidden()).expect("sweep");
    assert!(launcher.launched().is_empty());
    assert!(outcome.records.iter().all(|r| r.summary.is_none()));
    let rows = csv(&out);
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[1][3], "", "no exit code for a run not started");
}

#[test]
fn resuming_with_other_swept_flags_or_another_scenario_is_refused() {
    let out = TempDir::new("changed");
    let launcher = FakeLauncher::new(u32::MAX);
    let mut p = plan(&out, &["40"], 1);
    sweep(&p, &launcher, &AtomicBool::new(false), &ProgressBar::hidden()).expect("sweep");
    assert_eq!(launcher.launched(), ["b40-s1"]);
    // More values on the same flags are fine: the shared run is kept.
    let wider = plan(&out, &["40", "80"], 2);
    sweep(&wider, &launcher, &AtomicBool::new(false), &ProgressBar::hidden()).expect("wider");
    let mut launched = launcher.launched();
    launched.sort();
    assert_eq!(launched, ["b40-s1", "b40-s2", "b80-s1", "b80-s2"]);
    let (b, l) = (vec!["40".to_string()], vec!["0".to_string()]);
    let mut with_latency = plan(&out, &["40"], 1);
    with_latency.grid = Grid::from_raw(&[(&AXES[0], Some(&b)), (&AXES[1], Some(&l))], 1).expect("grid");
    let e = sweep(
        &with_latency,
        &launcher,
        &AtomicBool::new(false),
        &ProgressBar::hidden(),
    )
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(
        e.contains("it sweeps --broadcast-ms (now --broadcast-ms --latency-ms)"),
        "{e}"
    );
    p.scenario_bytes.extend_from_slice(b"\n# edited\n");
    let e = sweep(&p, &launcher, &AtomicBool::new(false), &ProgressBar::hidden())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("another scenario"), "{e}");
}

#[test]
fn a_run_refused_as_bad_input_stops_the_sweep_with_exit_2() {
    let out = TempDir::new("refused");
    let mut launcher = FakeLauncher::new(u32::MAX);
    launcher.exit_code = 2;
    let mut p = plan(&out, &["40", "80", "160"], 1);
    p.jobs = 1;
    let e = sweep(&p, &launcher, &AtomicBool::new(false), &ProgressBar::hidden()).err();
    assert_eq!(launcher.launched(), ["b40-s1"]);
    assert!(
        matches!(&e, Some(SweepError::RunRefused { key, .. }) if key == "b40-s1"),
        "{e:?}"
    );
    assert_eq!(e.map(|e| e.exit_code()), Some(2));
}

#[test]
fn the_answer_is_the_slowest_period_without_a_collision_and_plots_are_written() {
    let out = TempDir::new("answer");
    let launcher = FakeLauncher::new(320);
    let p = plan(&out, &["40", "80", "160", "320", "640"], 2);
    let outcome = sweep(&p, &launcher, &AtomicBool::new(false), &ProgressBar::hidden()).expect("sweep");
    assert!(
        outcome
            .table
            .contains("slowest broadcast period with no collision in any seed: 160 ms\n"),
        "{}",
        outcome.table
    );
    let row_320 = outcome
        .table
        .lines()
        .find(|l| l.trim_start().starts_with("320 ms"))
        .expect("row");
    let cells: Vec<&str> = row_320.split_whitespace().collect();
    // broadcast, unit, level, seeds, min sep, collisions, conflicts, mission.
    assert_eq!(cells, ["320", "ms", "-", "2/2", "4.80", "2", "4", "20.80"]);
    assert_eq!(outcome.plots.len(), 5);
    let sep = std::fs::read_to_string(out.0.join("plot_min_separation.svg")).expect("plot");
    assert!(sep.contains("σ_min = 4.0 m") && sep.contains("2 × radius = 2.0 m"));
    // Five broadcast periods, each a marker, plus the legend's.
    assert_eq!(sep.matches("<circle").count(), 5 + 1);
}
