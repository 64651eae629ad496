//! `swarm sweep` as a user runs it: real `swarm run` child processes on the four-UAV
//! scenario, then the same command again, which must reuse every run and write the same
//! `sweep.csv` apart from the wall-time columns.

use std::path::Path;
use std::process::{Command, Output};
use std::time::SystemTime;

#[path = "common.rs"]
mod common;
use common::OutDir;

const FOUR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/scenarios/four_uavs.toml");

/// Columns measured on the wall clock (replanner solve times, join and run time).
const WALL_TIME_COLUMNS: [&str; 8] = config::summary::WALL_TIME_KEYS;

fn swarm_sweep(out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["sweep", "--quiet", "--scenario", FOUR, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("start swarm sweep")
}

/// sweep.csv as a header and rows of fields.
fn csv(out: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(out.join("sweep.csv")).expect("sweep.csv");
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    let header = lines.next().expect("header");
    (header, lines.collect())
}

fn modified(path: &Path) -> SystemTime {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .expect("modification time")
}

#[test]
fn a_tiny_sweep_writes_csv_and_plots_and_a_rerun_reuses_every_run_with_the_same_figures() {
    let out = OutDir::new("sweep");
    let args = ["--broadcast-ms", "40,160", "--seeds", "1", "--jobs", "1"];
    let first = swarm_sweep(&out.0, &args);
    let stdout = String::from_utf8_lossy(&first.stdout);
    assert!(
        first.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&first.stderr)
    );
    assert!(
        stdout.contains("2 runs: 0 already finished, 2 to run"),
        "{stdout}"
    );
    assert!(
        stdout.contains("slowest broadcast period with no collision in any seed: 160 ms"),
        "{stdout}"
    );
    let (header, rows) = csv(&out.0);
    assert_eq!(&header[..4], ["run", "broadcast_ms", "seed", "exit_code"]);
    for key in [
        "min_separation_m",
        "messages_sent",
        "mpc_solve_ms_p99",
        "conflicts",
        "sim_s",
    ] {
        assert!(header.iter().any(|h| h == key), "no column {key}");
    }
    let keys: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(keys, ["b40-s1", "b160-s1"]);
    assert!(rows.iter().all(|r| r[3] == "0"), "{rows:?}");
    // The period a run was flown with is the one its summary reports.
    // Each vehicle broadcasts once a period while it flies: the runs may last different times.
    let column = |key: &str| header.iter().position(|h| h == key).expect("column");
    let (sent, sim, agents) = (column("messages_sent"), column("sim_s"), column("agents"));
    for (row, period_s) in [(&rows[0], 0.040), (&rows[1], 0.160)] {
        let sent: f64 = row[sent].parse().expect("n");
        let agents: f64 = row[agents].parse().expect("n");
        let expected = agents * row[sim].parse::<f64>().expect("s") / period_s;
        assert!(
            (sent - expected).abs() <= agents,
            "{sent} broadcasts, expected {expected:.0} at {period_s} s"
        );
    }
    for plot in [
        "plot_min_separation.svg",
        "plot_conflicts.svg",
        "plot_collisions.svg",
        "plot_mission_time.svg",
        "plot_tracking_error.svg",
    ] {
        let svg = std::fs::read_to_string(out.0.join(plot)).expect(plot);
        assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"), "{plot}");
        assert_eq!(
            svg.matches("<circle").count(),
            2 + 1,
            "{plot}: two points and the legend"
        );
    }
    let summary = out.0.join("runs/b40-s1/summary.json");
    let (bytes, when) = (std::fs::read(&summary).expect("summary"), modified(&summary));

    let second = swarm_sweep(&out.0, &args);
    let again = String::from_utf8_lossy(&second.stdout);
    assert!(second.status.success(), "{again}");
    assert!(again.contains("2 runs: 2 already finished, 0 to run"), "{again}");
    assert_eq!(std::fs::read(&summary).expect("summary"), bytes);
    assert_eq!(modified(&summary), when, "the finished run was not flown again");
    let (header2, rows2) = csv(&out.0);
    assert_eq!(header2, header);
    assert_eq!(
        rows2, rows,
        "nothing was rerun, so even the wall times are the same"
    );

    // Flown again from scratch, only the wall-time columns may differ.
    std::fs::remove_dir_all(out.0.join("runs")).expect("remove runs");
    let third = swarm_sweep(&out.0, &args);
    assert!(third.status.success());
    let (header3, rows3) = csv(&out.0);
    assert_eq!(header3, header);
    let wall: Vec<usize> = WALL_TIME_COLUMNS
        .iter()
        .map(|c| header.iter().position(|h| h == c).expect("wall-time column"))
        .collect();
    for (a, b) in rows.iter().zip(&rows3) {
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            if wall.contains(&k) {
                continue;
            }
            assert_eq!(x, y, "column {} of {}", header[k], a[0]);
        }
    }
}

#[test]
fn bad_sweep_values_exit_2_with_one_line_before_anything_runs() {
    let out = OutDir::new("sweep-bad");
    for (args, says) in [
        (
            &["--broadcast-ms", "40,40"][..],
            "--broadcast-ms: '40' is given twice",
        ),
        (
            &["--broadcast-ms", "40,abc"][..],
            "--broadcast-ms: 'abc' is not a whole number",
        ),
        (&["--broadcast-ms", "30"][..], "not a multiple of clock.tick_ms"),
        (
            &["--broadcast-ms", "40", "--loss", "2"][..],
            "--loss: 2: must be between 0 and 1",
        ),
        (
            &["--broadcast-ms", "40", "--predict", "linear"][..],
            "--predict: 'linear' is not one of",
        ),
        (
            &["--broadcast-ms", "40", "--seeds", "0"][..],
            "--seeds: must be at least 1",
        ),
    ] {
        let o = swarm_sweep(&out.0, args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(!out.0.exists(), "nothing is written for bad input");
    }
}
