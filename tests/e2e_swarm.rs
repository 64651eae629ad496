//! The swarm flown end to end as a user runs it: `swarm run` starting the world and one OS
//! process per agent over real iceoryx2 services, with real files out.
//!
//! Every run gets its own run id (hence its own iceoryx2 prefix and root), so these tests run
//! in parallel with each other and with anything else on the machine.

use std::collections::BTreeMap;
use std::path::Path;
#[path = "common.rs"]
mod common;
use common::{FOUR, OutDir, Row, alive, flight_rows, started_processes, summary, swarm_run};
const DEFAULT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../config/scenarios/fort_benning.toml"
);

#[test]
fn four_uav_mission_flies_as_separate_processes_and_leaves_nothing_behind() {
    let out = OutDir::new("four");
    let result = swarm_run(FOUR, &out.0, &[]);
    let stdout = String::from_utf8_lossy(&result.stdout);
    assert_eq!(
        result.status.code(),
        Some(0),
        "stdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&result.stderr)
    );
    let (run, processes) = started_processes(&stdout);
    assert_eq!(processes.len(), 5, "a world and four agents: {processes:?}");
    let mut pids: Vec<i32> = processes.iter().map(|p| p.1).collect();
    pids.sort();
    pids.dedup();
    assert_eq!(pids.len(), 5, "five distinct OS processes");
    assert!(!pids.contains(&(std::process::id() as i32)));
    assert!(pids.iter().all(|&p| !alive(p)), "every process ended");
    assert!(
        config::ipc::leftover_run_files(&run).is_empty(),
        "shared memory of run {run} left behind"
    );
    assert!(
        !std::path::Path::new(&config::ipc::run_root(&run)).exists(),
        "iceoryx2 root of the run left behind"
    );

    let s = summary(&out.0);
    assert_eq!(s["agents"], 4);
    assert_eq!(s["arrived"], 4);
    assert_eq!(s["vehicle_collisions"], 0);
    assert_eq!(s["building_collisions"], 0);
    assert_eq!(s["interrupted"], false);
    for file in [
        "flight.csv",
        "events.csv",
        "summary.json",
        "top_view.svg",
        "separation.svg",
        "processes.csv",
    ] {
        assert!(out.0.join(file).is_file(), "{file} written");
    }
    assert!(
        stdout.contains("arrived") && stdout.contains("min separation"),
        "summary table printed: {stdout}"
    );
}

#[test]
fn two_lockstep_runs_with_the_same_seed_write_identical_flight_logs() {
    let (a, b) = (OutDir::new("det-a"), OutDir::new("det-b"));
    for out in [&a, &b] {
        let r = swarm_run(FOUR, &out.0, &[]);
        assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let fa = std::fs::read(a.0.join("flight.csv")).expect("flight a");
    let fb = std::fs::read(b.0.join("flight.csv")).expect("flight b");
    assert!(fa.len() > 10_000, "a real log");
    assert!(fa == fb, "flight.csv differs between two runs of the same seed");
}

/// `events.csv` with the wall-clock delays some events quote ("joined after 35 ms (wall)")
/// masked: they differ between any two runs.
fn events_without_wall_times(out: &Path) -> String {
    let text = std::fs::read_to_string(out.join("events.csv")).expect("events.csv");
    text.split(" ms (wall)")
        .map(|part| part.trim_end_matches(|c: char| c.is_ascii_digit() || c == '.'))
        .collect::<Vec<_>>()
        .join("N ms (wall)")
}

/// Flies `scenario` with `extra` under lockstep windows and under the per-tick barrier, and
/// checks the flights are the same bytes; returns the windows issued by each.
fn windows_and_barrier_fly_alike(tag: &str, scenario: &str, extra: &[&str]) -> (u64, u64) {
    let (w, p) = (OutDir::new(&format!("{tag}-w")), OutDir::new(&format!("{tag}-p")));
    let mut codes = Vec::new();
    for (out, barrier) in [(&w, "window"), (&p, "per-tick")] {
        let mut args = vec!["--no-mcap", "--barrier", barrier];
        args.extend_from_slice(extra);
        let r = swarm_run(scenario, &out.0, &args);
        // Flown to the end: every vehicle arrived (0) or the time limit came first (3; the
        // unperturbed crossing of 32 leaves some in the crowd at 60 s, docs/REPLANNER.md §7).
        let code = r.status.code();
        assert!(
            matches!(code, Some(0 | 3)),
            "{barrier}: exit {code:?}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        codes.push(code);
    }
    assert_eq!(codes[0], codes[1], "{tag}: the same exit");
    let flight = |o: &OutDir| std::fs::read(o.0.join("flight.csv")).expect("flight.csv");
    assert!(
        flight(&w) == flight(&p),
        "{tag}: flight.csv differs between window and per-tick"
    );
    assert_eq!(
        events_without_wall_times(&w.0),
        events_without_wall_times(&p.0),
        "{tag}: events"
    );
    let (sw, sp) = (summary(&w.0), summary(&p.0));
    // Every figure but those of the wall clock and the windows themselves.
    let deterministic = |s: &serde_json::Value| {
        launcher::sweep::table::flatten(s)
            .into_iter()
            .filter(|(k, _)| !config::summary::WALL_TIME_KEYS.contains(&k.as_str()) && k != "clock_windows")
            .collect::<Vec<_>>()
    };
    let (fw, fp) = (deterministic(&sw), deterministic(&sp));
    assert!(fw.len() > 40, "{tag}: a whole summary: {fw:?}");
    assert_eq!(fw.len(), fp.len(), "{tag}: the same keys");
    for ((k, a), (_, b)) in fw.iter().zip(&fp) {
        assert_eq!(a, b, "{tag}: summary {k}");
    }
    let windows = |s: &serde_json::Value| s["clock_windows"].as_u64().expect("clock_windows");
    // Both scenarios tick at 20 ms.
    let ticks = (sp["sim_s"].as_f64().expect("sim_s") / 0.02).round() as u64;
    assert_eq!(
        windows(&sp),
        ticks,
        "{tag}: the per-tick barrier issues one window a tick"
    );
    (windows(&sw), windows(&sp))
}

#[test]
fn lockstep_windows_fly_the_same_bytes_as_a_barrier_at_every_tick() {
    // Pop-up threats sensed and shared, a kill and a restart: windows end early for each.
    let popup = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../config/scenarios/fort_benning_popup.toml"
    );
    let (w, p) = windows_and_barrier_fly_alike("win-popup", popup, &["--kill", "3@10", "--restart", "3@15"]);
    // A vehicle that knows a threat keeps the windows to one tick, so fewer ran ahead here.
    assert!(w < p, "windows ran ahead: {w} windows for {p} ticks");
    // Thirty-two vehicles swapping sides ask for plans from where they are stuck, inside
    // windows: each waits for its answer while the others run on.
    let antipodal = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/scenarios/antipodal_32.toml"
    );
    let (w, p) = windows_and_barrier_fly_alike("win-antipodal", antipodal, &[]);
    assert!(w * 10 < p * 7, "windows ran ahead: {w} windows for {p} ticks");
}

/// Pairs of (receiver, sender) at one broadcast: within the sensing range, beyond it, and so
/// close to it that flight.csv's rounding cannot tell.
fn expected_deliveries(rows: &[Row], agents: usize, broadcast_every: usize, range_m: f64) -> (u64, u64, u64) {
    let mut by_time: BTreeMap<i64, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        by_time
            .entry((r.time_s * 1000.0).round() as i64)
            .or_default()
            .push(r);
    }
    let times: Vec<i64> = by_time.keys().copied().collect();
    let (mut in_range, mut out_of_range, mut ambiguous) = (0, 0, 0);
    // A broadcast of tick k is heard at tick k + 1, so the last tick's never is.
    for (k, t) in times.iter().enumerate().take(times.len().saturating_sub(1)) {
        if !(k + 1).is_multiple_of(broadcast_every) {
            continue;
        }
        let at = &by_time[t];
        assert_eq!(at.len(), agents);
        for a in at {
            for b in at {
                if a.id == b.id {
                    continue;
                }
                let d = ((a.p[0] - b.p[0]).powi(2) + (a.p[1] - b.p[1]).powi(2) + (a.p[2] - b.p[2]).powi(2))
                    .sqrt();
                if (d - range_m).abs() <= 1e-3 {
                    ambiguous += 1;
                } else if d <= range_m {
                    in_range += 1;
                } else {
                    out_of_range += 1;
                }
            }
        }
    }
    (in_range, out_of_range, ambiguous)
}

#[test]
fn without_impairments_every_state_in_range_is_heard_and_none_beyond_it() {
    let out = OutDir::new("filter");
    let r = swarm_run(FOUR, &out.0, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out.0);
    let rows = flight_rows(&out.0);
    let (in_range, out_of_range, ambiguous) = expected_deliveries(&rows, 4, 2, 30.0);
    assert!(
        in_range > 1000 && out_of_range > 100,
        "the run has pairs on both sides of the range"
    );
    let sent = s["messages"]["sent"].as_u64().expect("sent");
    let received = s["messages"]["received"].as_u64().expect("received");
    assert!(ambiguous <= 4, "{ambiguous} pairs within 1 mm of the range");
    assert!(
        (in_range..=in_range + ambiguous).contains(&received),
        "every broadcast from within 30 m is heard, and only those: received {received}, \
         in range {in_range} (+{ambiguous} at the boundary)"
    );
    // Each vehicle broadcasts every second tick; the final tick's broadcast (if any) is unheard.
    let ticks = rows.len() as u64 / 4;
    assert_eq!(sent, 4 * (ticks / 2));
}

#[test]
fn default_mission_flies_seventeen_processes_with_teams_split_by_altitude() {
    let out = OutDir::new("default");
    let r = swarm_run(DEFAULT, &out.0, &[]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert_eq!(
        r.status.code(),
        Some(0),
        "stdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let (_, processes) = started_processes(&stdout);
    assert_eq!(processes.len(), 17, "a world and sixteen agents");
    assert_eq!(processes.iter().filter(|p| p.0.starts_with("agent ")).count(), 16);
    let s = summary(&out.0);
    assert_eq!(s["arrived"], 16);
    assert_eq!(s["vehicle_collisions"], 0);
    assert_eq!(s["building_collisions"], 0);
    // Each solve's CPU time crosses from the vehicles to the summary beside its wall time.
    for times in ["mpc_solve_ms", "mpc_solve_cpu_ms"] {
        let p50 = s[times]["p50"].as_f64().unwrap_or(0.0);
        assert!(p50 > 0.0, "{times}: {}", s[times]);
    }

    // Inside the village (x, y in 0..200 m): A and C below the roofs, B above them.
    let scenario = config::load_scenario(Path::new(DEFAULT)).expect("scenario");
    let tallest = config::Map::from_spec(&scenario.map).tallest_roof_m();
    let mut z_range: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for row in flight_rows(&out.0) {
        if !(0.0..=200.0).contains(&row.p[0]) || !(0.0..=200.0).contains(&row.p[1]) {
            continue;
        }
        let (t, _) = scenario.team_of(row.id).expect("team");
        let e = z_range
            .entry(scenario.teams[t].name.clone())
            .or_insert((f64::INFINITY, f64::NEG_INFINITY));
        *e = (e.0.min(row.p[2]), e.1.max(row.p[2]));
    }
    assert!(
        z_range["A"].1 < 8.0 && z_range["C"].1 < 8.0,
        "A and C stay under the 8 m roof line: {z_range:?}"
    );
    assert!(
        z_range["B"].0 > tallest,
        "B stays over the {tallest} m church: {z_range:?}"
    );
}

#[test]
fn with_every_broadcast_lost_no_agent_hears_anything() {
    let out = OutDir::new("loss");
    let r = swarm_run(FOUR, &out.0, &["--loss", "1.0"]);
    assert!(
        matches!(r.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let s = summary(&out.0);
    assert!(s["messages"]["sent"].as_u64().expect("sent") > 1000);
    assert_eq!(s["messages"]["received"], 0);
}

#[test]
fn a_short_scenario_without_radio_replanner_clock_and_mission_flies_on_the_defaults() {
    // The four-vehicle scenario with only its map, cells, vehicles and teams.
    let full = std::fs::read_to_string(FOUR).expect("four_uavs.toml");
    let mut short = String::new();
    let mut skipping = false;
    for line in full.lines() {
        if line.starts_with('[') {
            let table = line.trim_start_matches('[').split(']').next().unwrap_or("");
            skipping = ["radio", "replanner", "clock", "mission"].contains(&table);
        }
        if !skipping && !line.starts_with("seed") {
            short.push_str(line);
            short.push('\n');
        }
    }
    let dir = OutDir::new("short-scenario");
    std::fs::create_dir_all(&dir.0).expect("dir");
    let file = dir.0.join("short.toml");
    std::fs::write(&file, &short).expect("write");
    let file = file.to_str().expect("utf-8");
    let show = std::process::Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["scenario", "show", file])
        .output()
        .expect("swarm scenario show");
    assert_eq!(show.status.code(), Some(0));
    let table = String::from_utf8_lossy(&show.stdout);
    assert!(
        table
            .lines()
            .any(|l| l.contains("replanner.horizon") && l.ends_with("default")),
        "{table}"
    );
    let out = dir.0.join("run");
    let r = swarm_run(file, &out, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    assert_eq!(s["arrived"], s["agents"]);
    assert_eq!(s["vehicle_collisions"], 0);
    assert_eq!(s["building_collisions"], 0);
}

#[test]
fn a_radio_cell_over_its_density_limit_stops_the_run_with_one_line_and_leaves_nothing() {
    // Four vehicles start in one radio cell; a limit of two makes the third to join too many.
    let full = std::fs::read_to_string(FOUR).expect("four_uavs.toml");
    let anchor = "loss_probability = 0.0";
    assert_eq!(
        full.matches(anchor).count(),
        1,
        "one [radio] loss line to anchor on"
    );
    let crowded = full.replacen(anchor, "loss_probability = 0.0\ncell_capacity = 2", 1);
    let dir = OutDir::new("cell-full");
    std::fs::create_dir_all(&dir.0).expect("dir");
    let file = dir.0.join("crowded.toml");
    std::fs::write(&file, &crowded).expect("write");
    let out = dir.0.join("run");
    let r = swarm_run(file.to_str().expect("utf-8"), &out, &[]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr),
    );
    assert_eq!(r.status.code(), Some(1), "stderr: {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line: {stderr}");
    assert!(
        lines[0].starts_with("error: ")
            && lines[0].contains("radio cell (-2, 1)")
            && lines[0].contains("limit of 2"),
        "names the cell and the limit: {stderr}"
    );
    let (run, processes) = started_processes(&stdout);
    assert_eq!(processes.len(), 5, "{stdout}");
    assert!(
        processes.iter().all(|p| !alive(p.1)),
        "every process ended: {processes:?}"
    );
    assert!(
        config::ipc::leftover_run_files(&run).is_empty(),
        "shared memory of run {run} left behind"
    );
    assert!(!std::path::Path::new(&config::ipc::run_root(&run)).exists());
}
