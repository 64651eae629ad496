//! `swarm scenario check|show|plot` as a user runs them: the real binary, real files.
//!
//! The malformed-input corpus mutates the default scenario one fault at a time; every case
//! must exit 2 with exactly one line on stderr that names the file or the field, and none
//! may panic.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const DEFAULT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../config/scenarios/fort_benning.toml"
);

fn swarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(args)
        .output()
        .expect("run swarm")
}

fn default_text() -> String {
    std::fs::read_to_string(DEFAULT).expect("default scenario")
}

/// A scratch directory of this test process, removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("urban-swarm-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Replaces the one occurrence of `from` in the default scenario.
fn mutate(from: &str, to: &str) -> Vec<u8> {
    let text = default_text();
    assert_eq!(
        text.matches(from).count(),
        1,
        "mutation anchor '{from}' must occur exactly once"
    );
    text.replacen(from, to, 1).into_bytes()
}

fn assert_one_line_error(path: &Path, out: &Output, expect: &str, case: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{case}: exit code (stderr: {stderr})");
    assert!(!stderr.contains("panicked"), "{case}: panicked: {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{case}: want one line, got: {stderr}");
    assert!(lines[0].starts_with("error: "), "{case}: {stderr}");
    assert!(
        lines[0].contains(&path.display().to_string()),
        "{case}: does not name the file: {stderr}"
    );
    assert!(lines[0].contains(expect), "{case}: want '{expect}' in: {stderr}");
}

#[test]
fn default_scenario_checks_clean() {
    let out = swarm(&["scenario", "check", DEFAULT]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("21 buildings, 100 cells, 16 vehicles in 3 teams"),
        "{stdout}"
    );
}

#[test]
fn malformed_scenarios_exit_2_with_one_line_naming_the_field() {
    let scratch = Scratch::new("bad-scenarios");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "syntax error",
            mutate("name = \"fort_benning\"", "name = \"fort_benning"),
            ":17:",
        ),
        (
            "a map too large to index (found by the fuzzer)",
            mutate("max_m = [220.0, 220.0, 40.0]", "max_m = [6.8e83, 220.0, 40.0]"),
            "map.max_m",
        ),
        (
            "too many vehicles",
            mutate("count = 16 ", "count = 4000000000 "),
            "vehicles.count",
        ),
        (
            "an obstacle without its size",
            [
                default_text().as_bytes(),
                b"\n[[obstacles]]\nname = \"crate\"\nkind = \"static\"\nshape = \"box\"\ncenter_m = [50.0, 50.0]\nheight_m = 3.0\n",
            ]
            .concat(),
            "obstacles[0].size_m",
        ),
        (
            "unknown key",
            mutate("radius_m = 1.0 ", "colour_m = 1.0\nradius_m = 1.0 "),
            "unknown field `colour_m`",
        ),
        (
            "unknown table",
            [default_text().as_bytes(), b"\n[weather]\nwind_mps = 3.0\n"].concat(),
            "unknown field `weather`",
        ),
        (
            "wrong type",
            mutate("radius_m = 1.0 ", "radius_m = \"big\" "),
            "vehicles.radius_m",
        ),
        (
            // [radio] and its fields have defaults now (docs/SCENARIO.md); [vehicles] has none.
            "missing field",
            mutate("cruise_speed_mps = 10.0", ""),
            "missing field `cruise_speed_mps`",
        ),
        ("empty file", Vec::new(), "empty"),
        (
            "non-UTF-8 bytes",
            [b"name = \"\xff\xfe\"\n".as_slice(), default_text().as_bytes()].concat(),
            "UTF-8",
        ),
        (
            "start inside a building",
            mutate(
                "center_m = [-200.0, 100.0, 12.0]",
                "center_m = [17.0, 124.0, 3.0]",
            ),
            "inside building 'nw_house_1'",
        ),
        (
            "start outside the map",
            mutate(
                "center_m = [-200.0, 100.0, 12.0]",
                "center_m = [-300.0, 100.0, 12.0]",
            ),
            "outside the map",
        ),
        (
            "designated cell inside a building",
            mutate(
                "cells = [75, 86, 73, 91, 98, 59]",
                "cells = [75, 86, 73, 91, 98, 33]",
            ),
            "teams[0].cells[5]: the designated point of cell 33 (50.0, 70.0, 4.0) is inside building 'sw_warehouse'",
        ),
        (
            "designated cell outside the grid",
            mutate("cells = [68, 35, 82, 18]", "cells = [68, 35, 82, 101]"),
            "teams[1].cells[3]: cell 101 does not exist",
        ),
        (
            "vehicle in two teams",
            mutate("members = [9, 10, 13, 14]", "members = [9, 10, 13, 0]"),
            "teams[1].members[3]: vehicle 0 is already in team 'A'",
        ),
        (
            "vehicle in no team",
            mutate(
                "members = [3, 7, 2, 6, 11, 15]\ncells = [25, 24, 29, 17, 21, 6]",
                "members = [3, 7, 2, 6, 11]\ncells = [25, 24, 29, 17, 21]",
            ),
            "teams: vehicle 15 is in no team",
        ),
        (
            "two vehicles share a cell",
            mutate(
                "cells = [25, 24, 29, 17, 21, 6]",
                "cells = [25, 24, 29, 17, 21, 75]",
            ),
            "cell 75 is already designated to vehicle 0",
        ),
        (
            "broadcast not a multiple of the tick",
            mutate("broadcast_period_ms = 40", "broadcast_period_ms = 50"),
            "radio.broadcast_period_ms: 50 ms is not a multiple of clock.tick_ms",
        ),
        (
            "zero size",
            mutate("radius_m = 1.0 ", "radius_m = 0.0 "),
            "vehicles.radius_m: must be greater than zero",
        ),
        (
            "negative period",
            mutate("broadcast_period_ms = 40", "broadcast_period_ms = -40"),
            "radio.broadcast_period_ms",
        ),
        (
            "zero period",
            mutate("tick_ms = 20", "tick_ms = 0"),
            "clock.tick_ms: must be greater than zero",
        ),
        (
            "negative weight",
            mutate("q_position = [0.5, 0.5, 1.0]", "q_position = [0.5, -0.5, 1.0]"),
            "replanner.q_position[1]",
        ),
        (
            "zero weight",
            mutate("s_weight = 100.0", "s_weight = 0.0"),
            "replanner.s_weight",
        ),
        (
            "negative contact weight",
            mutate("contact_weight = 3.0e4", "contact_weight = -3.0e4"),
            "replanner.contact_weight: must be a finite number ≥ 0",
        ),
        (
            "contact margin beyond the wall term's reach",
            mutate("contact_margin_m = 0.3", "contact_margin_m = 3.0"),
            "replanner.contact_margin_m: 3 m exceeds wall_influence_m",
        ),
        (
            "start jitter that lets neighbours touch",
            mutate(
                "spacing_m = 10.0                           #",
                "position_jitter_m = 4.0\nspacing_m = 10.0 #",
            ),
            "vehicles.formation.position_jitter_m: 4 m lets two neighbours start touching",
        ),
        (
            "start speed jitter beyond the speed limit",
            mutate("speed_mps = 10.0                           # [paper]", "speed_mps = 10.0\nspeed_jitter_mps = 3.0"),
            "vehicles.formation.speed_jitter_mps: speed_mps 10 + 3 m/s exceeds max_speed_mps 12 m/s",
        ),
        (
            "zero knee of the tracking term",
            mutate("contact_weight = 3.0e4", "tracking_linear_beyond_m = 0.0\ncontact_weight = 3.0e4"),
            "replanner.tracking_linear_beyond_m: must be a finite number greater than zero",
        ),
        (
            "infinite knee of the tracking term (JSON has no infinity)",
            mutate("contact_weight = 3.0e4", "tracking_linear_beyond_m = inf\ncontact_weight = 3.0e4"),
            "replanner.tracking_linear_beyond_m: must be a finite number greater than zero",
        ),
        (
            "negative catch-up speed",
            mutate("contact_weight = 3.0e4", "catch_up_mps = -1.0\ncontact_weight = 3.0e4"),
            "replanner.catch_up_mps: must be a finite number ≥ 0",
        ),
        (
            "safety filter braking on more than the controller delivers",
            mutate("[clock]", "[safety]\nbraking_share = 1.5\n\n[clock]"),
            "safety.braking_share: 1.5 is more than the controller can deliver",
        ),
        (
            "unknown key in the safety table",
            mutate("[clock]", "[safety]\nbrake = 1.0\n\n[clock]"),
            "brake",
        ),
        (
            "NaN value",
            mutate("cruise_speed_mps = 10.0", "cruise_speed_mps = nan"),
            "vehicles.cruise_speed_mps: must be a finite number",
        ),
        (
            "above-roofs band inside the church",
            mutate("altitude_min_m = 20.0", "altitude_min_m = 10.0"),
            "does not clear the roof line (12 m",
        ),
        (
            "below-roofs band over every roof",
            mutate(
                "altitude_min_m = 3.0                       # [estimate]\naltitude_max_m = 5.0",
                "altitude_min_m = 16.0\naltitude_max_m = 18.0",
            ),
            "teams[0].altitude_min_m",
        ),
        (
            "footprint and box together",
            mutate(
                "name = \"se_shed\"",
                "name = \"se_shed\"\nfootprint_m = [[176.0, 70.0], [194.0, 70.0], [194.0, 84.0]]",
            ),
            "not both",
        ),
        (
            "self-crossing footprint",
            mutate(
                "footprint_m = [[86.0, 125.0], [98.5, 125.0], [98.5, 135.0], [86.0, 135.0]]",
                "footprint_m = [[86.0, 125.0], [98.5, 135.0], [98.5, 125.0], [86.0, 135.0]]",
            ),
            "must be a simple polygon",
        ),
        (
            "duplicate building name",
            mutate("name = \"se_shed\"", "name = \"se_house\""),
            "'se_house' is already the name",
        ),
        (
            "sigma_min below collision distance",
            mutate("sigma_min_m = 4.0", "sigma_min_m = 1.5"),
            "replanner.sigma_min_m",
        ),
        (
            "members and cells differ in length",
            mutate("cells = [68, 35, 82, 18]", "cells = [68, 35, 82]"),
            "teams[1].cells: 3 cells for 4 members",
        ),
        (
            "loss probability above one",
            mutate("loss_probability = 0.0", "loss_probability = 1.5"),
            "radio.loss_probability",
        ),
        (
            "a radio cell that holds nobody",
            mutate("loss_probability = 0.0", "loss_probability = 0.0\ncell_capacity = 0"),
            "radio.cell_capacity: must be 1 to 1024 vehicles, got 0",
        ),
        (
            "unknown enum value",
            mutate("gate = \"sigma_min\"", "gate = \"sometimes\""),
            "replanner.gate",
        ),
        (
            "split point inside a building",
            mutate("split_m = [-25.0, 100.0, 22.0]", "split_m = [91.0, 72.0, 5.0]"),
            "teams[1].split_m",
        ),
        (
            "formation too small",
            mutate("rows = 4\nspacing_m", "rows = 3\nspacing_m"),
            "cannot hold 16 vehicles",
        ),
    ];
    assert!(cases.len() >= 30);
    for (k, (case, bytes, expect)) in cases.iter().enumerate() {
        let path = scratch.0.join(format!("case_{k:02}.toml"));
        std::fs::write(&path, bytes).expect("write case");
        let out = swarm(&["scenario", "check", path.to_str().expect("utf-8 path")]);
        assert_one_line_error(&path, &out, expect, case);
    }
}

#[test]
fn unreadable_paths_exit_2_naming_the_path() {
    let scratch = Scratch::new("bad-paths");
    let dir = scratch.0.join("a_directory.toml");
    std::fs::create_dir_all(&dir).expect("dir");
    let out = swarm(&["scenario", "check", dir.to_str().expect("utf-8")]);
    assert_one_line_error(&dir, &out, "is a directory", "a path that is a directory");
    let missing = scratch.0.join("missing.toml");
    let out = swarm(&["scenario", "show", missing.to_str().expect("utf-8")]);
    assert_one_line_error(&missing, &out, "cannot read scenario file", "a missing file");
}

#[test]
fn bad_command_lines_exit_2_with_one_line() {
    for args in [
        &["scenario", "frobnicate"][..],
        &["scenario", "check"],
        &["--no-such-flag"],
    ] {
        let out = swarm(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"));
    }
}

#[test]
fn bad_run_and_tool_flags_exit_2_naming_the_flag_before_anything_starts() {
    let scratch = Scratch::new("bad-flags");
    let held = scratch.0.join("held");
    std::fs::create_dir_all(&held).expect("dir");
    std::fs::write(held.join("summary.json"), "{}").expect("summary");
    let out = scratch.0.join("out");
    let out = out.to_str().expect("utf-8");
    let held = held.to_str().expect("utf-8");
    let run = |extra: &[&str]| {
        let mut args = vec!["run", "--quiet", "--scenario", DEFAULT];
        args.extend_from_slice(extra);
        if !extra.contains(&"--out") {
            args.extend_from_slice(&["--out", out]);
        }
        args.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let tool = |args: &[&str]| args.iter().map(|a| a.to_string()).collect::<Vec<_>>();
    // (arguments, what the one line must mention)
    let cases: Vec<(Vec<String>, &str)> = vec![
        (run(&["--speed", "0"]), "--speed"),
        (run(&["--speed=-3"]), "--speed"),
        (run(&["--speed", "NaN"]), "--speed"),
        (run(&["--speed", "fast"]), "--speed"),
        (run(&["--speed", "2", "--clock", "wall"]), "--speed"),
        (run(&["--broadcast-ms", "0"]), "broadcast"),
        (run(&["--broadcast-ms", "30"]), "broadcast"),
        (run(&["--sensing-m=-5"]), "sensing"),
        (run(&["--loss", "1.5"]), "loss"),
        (run(&["--loss", "nan"]), "loss"),
        (run(&["--latency-ms", "abc"]), "--latency-ms"),
        (run(&["--jitter-ms=-1"]), "--jitter-ms"),
        (run(&["--burst-length=-2"]), "burst"),
        (run(&["--seed=-1"]), "--seed"),
        (run(&["--clock", "sometimes"]), "--clock"),
        (run(&["--predict", "psychic"]), "--predict"),
        (run(&["--kill", "99@10"]), "--kill"),
        (run(&["--kill", "1@-5"]), "--kill"),
        (run(&["--kill", "1@999999"]), "--kill"),
        (run(&["--kill", "one@ten"]), "--kill"),
        (run(&["--kill-random", "999"]), "--kill-random"),
        (run(&["--restart", "77@20"]), "--restart"),
        (run(&["--out", "/proc/no/such/dir"]), "/proc/no/such/dir"),
        (run(&["--out", held]), "--force"),
        (
            tool(&["run", "--scenario", "/no/such/scenario.toml"]),
            "/no/such/scenario.toml",
        ),
        (tool(&["kill", "3", "--run", "r0-0"]), "--run r0-0"),
        (tool(&["rogue", "--rate-hz", "0"]), "--rate-hz"),
        (tool(&["rogue", "--run", "r0-0"]), "--run r0-0"),
        (
            tool(&["scenario", "generate", "--agents", "0", "--out", out]),
            "--agents",
        ),
        (
            tool(&["scenario", "generate", "--agents", "5000", "--out", out]),
            "--agents",
        ),
        (
            tool(&["plan", "/no/such/scenario.toml"]),
            "/no/such/scenario.toml",
        ),
        (
            tool(&["sweep", "--broadcast-ms", "0,x", "--out", out]),
            "broadcast",
        ),
    ];
    assert!(cases.len() >= 30);
    for (args, expect) in &cases {
        let got = Command::new(env!("CARGO_BIN_EXE_swarm"))
            .args(args)
            .output()
            .expect("run swarm");
        let stderr = String::from_utf8_lossy(&got.stderr);
        let case = args.join(" ");
        assert_eq!(got.status.code(), Some(2), "{case}: exit code (stderr: {stderr})");
        assert!(!stderr.contains("panicked"), "{case}: panicked: {stderr}");
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{case}: want one line, got: {stderr}");
        assert!(lines[0].starts_with("error: "), "{case}: {stderr}");
        assert!(lines[0].contains(expect), "{case}: want '{expect}' in: {stderr}");
        assert!(
            !Path::new(out).join("flight.csv").exists(),
            "{case}: a run started"
        );
    }
}

#[test]
fn show_lists_every_building_team_and_vehicle() {
    let out = swarm(&["scenario", "show", DEFAULT]);
    assert_eq!(out.status.code(), Some(0));
    let stdout = String::from_utf8_lossy(&out.stdout);
    for name in ["church", "court_south_wing_w", "court_south_wing_e", "se_garage"] {
        assert!(stdout.contains(name), "missing building {name}");
    }
    assert!(
        stdout.contains("Teams (3)") && stdout.contains("Vehicles (16)"),
        "{stdout}"
    );
    assert!(stdout.contains("0→75 4→86"), "team A's assignments: {stdout}");
}

#[test]
fn plot_writes_a_top_view_with_every_building_and_vehicle() {
    let scratch = Scratch::new("plot");
    let out_path = scratch.0.join("map.svg");
    let out = swarm(&[
        "scenario",
        "plot",
        DEFAULT,
        "--out",
        out_path.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&out_path).expect("svg written");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // 21 building footprints, 3 split diamonds, the legend's diamond and its north arrow.
    assert_eq!(svg.matches("<polygon").count(), 21 + 3 + 1 + 1);
    // One start marker per vehicle, and the legend's.
    assert_eq!(svg.matches("<circle").count(), 16 + 1);
    for label in [
        "v0",
        "v15",
        "split A",
        "split B",
        "split C",
        "Roof height",
        "15 m",
    ] {
        assert!(svg.contains(label), "missing '{label}'");
    }
    let unwritable = swarm(&["scenario", "plot", DEFAULT, "--out", "/proc/no/such/dir/map.svg"]);
    assert_eq!(unwritable.status.code(), Some(2));
}
