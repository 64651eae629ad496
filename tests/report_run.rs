//! The run report: pictures from a synthetic output directory, and the summary table.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use config::Scenario;
use config::plan::PlanFile;
use config::wire::TelemetrySample;
use report::run::{FlightLog, ReportError, render_report, separation_curve, summary_table};
use world::planner::plan_scenario;
use world::recorder::{FLIGHT_HEADER, FlightRecorder, RunSummary, write_plan};
use world::referee::{Referee, RefereeSettings};

fn fort_benning() -> &'static (Scenario, PlanFile) {
    static PLANNED: OnceLock<(Scenario, PlanFile)> = OnceLock::new();
    PLANNED.get_or_init(|| {
        let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
        let scenario = config::load_scenario(&file).expect("scenario loads");
        let map = config::Map::from_spec(&scenario.map);
        let plan = plan_scenario(&scenario, &map).expect("plans");
        (scenario, world::mob::plan_file(plan, &map))
    })
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swarm-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Three vehicles (0 and 4 of team A, 9 of team B) over five ticks. Vehicles 0 and 4 close
/// in to 1.5 m at t = 0.06 s (a collision and a conflict), 4 and 9 come within 3.5 m.
fn tiny_run(dir: &Path) {
    let ticks: [[(u32, [f64; 3]); 3]; 5] = [
        [
            (0, [0.0, 0.0, 4.0]),
            (4, [10.0, 0.0, 4.0]),
            (9, [10.0, 20.0, 4.0]),
        ],
        [(0, [1.0, 0.0, 4.0]), (4, [7.0, 0.0, 4.0]), (9, [10.0, 10.0, 4.0])],
        [(0, [2.0, 0.0, 4.0]), (4, [5.0, 0.0, 4.0]), (9, [8.0, 3.5, 4.0])],
        [(0, [3.0, 0.0, 4.0]), (4, [4.5, 0.0, 4.0]), (9, [8.0, 6.0, 4.0])],
        [(0, [3.0, 0.0, 4.0]), (4, [8.5, 0.0, 4.0]), (9, [8.0, 12.0, 4.0])],
    ];
    let mut flight = format!("{FLIGHT_HEADER}\n");
    for (k, tick) in ticks.iter().enumerate() {
        // Rows of one tick in scrambled id order: grouping must not depend on it.
        for (id, p) in tick.iter().rev() {
            flight.push_str(&format!(
                "{:.4},{id},{:.4},{:.4},{:.4},0,0,0,0,0,0,{:.4},{:.4},{:.4},cruise,0\n",
                0.02 * k as f64,
                p[0],
                p[1],
                p[2],
                p[0],
                p[1],
                p[2]
            ));
        }
    }
    std::fs::write(dir.join("flight.csv"), flight).expect("flight.csv");
    let events = "time_s,kind,vehicle,other,value_m,detail\n\
        0.0400,conflict,0,4,3.0000,\n\
        0.0400,conflict,4,9,3.6056,\n\
        0.0600,vehicle_collision,0,4,1.5000,\n\
        0.0800,arrival,0,,0.5000,\n";
    std::fs::write(dir.join("events.csv"), events).expect("events.csv");
}

/// Checks that every tag is closed in order and no element repeats an attribute.
fn assert_well_formed(svg: &str) {
    let mut open: Vec<String> = Vec::new();
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').expect("tag closes") + start;
        let tag = &rest[start + 1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(open.pop().as_deref(), Some(name.trim()), "closing </{name}>");
            continue;
        }
        let name = tag
            .split_whitespace()
            .next()
            .expect("tag name")
            .trim_end_matches('/');
        let mut seen: Vec<&str> = Vec::new();
        for attr in tag
            .split_whitespace()
            .skip(1)
            .filter_map(|a| a.split_once('=').map(|(k, _)| k))
        {
            assert!(!seen.contains(&attr), "<{name}> repeats {attr}");
            seen.push(attr);
        }
        if !tag.ends_with('/') {
            open.push(name.to_string());
        }
    }
    assert!(open.is_empty(), "unclosed {open:?}");
}

/// The part of the top view that is panel (a), the whole map.
fn panel_a(svg: &str) -> &str {
    let start = svg.find("id=\"panel-full\"").expect("panel a");
    let end = svg.find("id=\"panel-cells\"").expect("panel b");
    &svg[start..end]
}

#[test]
fn separation_curve_minimum_is_the_closest_pair_of_the_log() {
    let dir = fresh_dir("curve");
    tiny_run(&dir);
    let log = FlightLog::read(&dir.join("flight.csv")).expect("reads");
    let curve = separation_curve(&log, &fort_benning().0);
    assert_eq!(curve.times_s.len(), 5);
    let (t, d) = curve.overall_min().expect("pairs seen");
    assert!(
        (t - 0.06).abs() < 1e-9 && (d - 1.5).abs() < 1e-9,
        "{d} m at {t} s"
    );
    // Tick 2: 0–4 are 3 m apart, 4–9 are √(9 + 12.25) ≈ 3.64 m, 0–9 farther.
    assert!((curve.min_m[2] - 3.0).abs() < 1e-9);
    // Team A holds 0 and 4, team B only 9: B has no pair.
    assert!((curve.team_min_m[0][3] - 1.5).abs() < 1e-9);
    assert!(curve.team_min_m[1].iter().all(|d| d.is_nan()));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn render_report_writes_well_formed_svgs_with_one_marker_per_event() {
    let dir = fresh_dir("markers");
    tiny_run(&dir);
    let (scenario, plan) = fort_benning();
    write_plan(&dir, plan).expect("plan written");
    let files = render_report(&dir, scenario).expect("renders");
    assert_eq!(files.top_view, dir.join("top_view.svg"));
    let top = std::fs::read_to_string(&files.top_view).expect("top view");
    let sep = std::fs::read_to_string(&files.separation).expect("separation");
    assert_well_formed(&top);
    assert_well_formed(&sep);
    let a = panel_a(&top);
    assert_eq!(a.matches("class=\"collision-marker\"").count(), 1);
    assert_eq!(a.matches("class=\"conflict-marker\"").count(), 2);
    assert_eq!(a.matches("class=\"end-marker\"").count(), 3);
    assert!(a.contains(">0×4</text>"), "collision labelled with both ids");
    assert!(sep.contains("minimum 1.50 m at 0.06 s"));
    assert!(sep.contains("σ_min = 4.0 m") && sep.contains("2 × radius = 2.0 m"));
    // Two conflict and one collision event dots on the chart, one dot each in its legend.
    assert_eq!(sep.matches("<circle").count(), 3 + 2);
    assert!(!dir.join("top_view.svg.tmp").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn conflict_marker_sits_at_the_pair_midpoint_at_closest_approach() {
    let dir = fresh_dir("midpoint");
    tiny_run(&dir);
    let (scenario, plan) = fort_benning();
    write_plan(&dir, plan).expect("plan written");
    let files = render_report(&dir, scenario).expect("renders");
    let top = std::fs::read_to_string(&files.top_view).expect("top view");
    // The 0–4 conflict from 0.04 s is closest at 0.06 s: midpoint (3.75, 0). Panel (a) maps
    // x −260..220, y −20..220 at 2.6 px/m from (60, 56) px.
    let (x, y) = (60.0 + (3.75 + 260.0) * 2.6, 56.0 + (220.0 - 0.0) * 2.6);
    let expected = format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4.5\" class=\"conflict-marker\"");
    assert!(panel_a(&top).contains(&expected), "no {expected}");
    // The 4–9 conflict is closest at 0.04 s (3.64 m): midpoint (6.5, 1.75).
    let (x, y) = (60.0 + (6.5 + 260.0) * 2.6, 56.0 + (220.0 - 1.75) * 2.6);
    let expected = format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4.5\" class=\"conflict-marker\"");
    assert!(panel_a(&top).contains(&expected), "no {expected}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rendering_the_same_run_twice_gives_the_same_bytes() {
    let dir = fresh_dir("deterministic");
    tiny_run(&dir);
    let (scenario, plan) = fort_benning();
    write_plan(&dir, plan).expect("plan written");
    let files = render_report(&dir, scenario).expect("renders");
    let first = (
        std::fs::read(&files.top_view).expect("top view"),
        std::fs::read(&files.separation).expect("separation"),
    );
    render_report(&dir, scenario).expect("renders again");
    assert!(std::fs::read(&files.top_view).expect("top view") == first.0);
    assert!(std::fs::read(&files.separation).expect("separation") == first.1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_flight_csv_is_an_io_error_naming_the_file() {
    let dir = fresh_dir("missing");
    let (scenario, plan) = fort_benning();
    write_plan(&dir, plan).expect("plan written");
    let err = render_report(&dir, scenario).expect_err("no flight.csv");
    assert!(matches!(err, ReportError::Io { ref path, .. } if path.ends_with("flight.csv")));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_without_its_plan_is_refused_naming_plan_json() {
    let dir = fresh_dir("no-plan");
    tiny_run(&dir);
    let (scenario, _) = fort_benning();
    let err = render_report(&dir, scenario)
        .expect_err("no plan.json")
        .to_string();
    assert!(
        err.starts_with(&format!("{}: cannot read", dir.join("plan.json").display())),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn sample_summary() -> serde_json::Value {
    let summary = RunSummary {
        scenario: "fort_benning".into(),
        seed: 7,
        clock: "lockstep".into(),
        broadcast_ms: 40,
        sensing_m: 30.0,
        agents: 16,
        arrived: 15,
        lost: 1,
        cells_covered: 14,
        vehicle_collisions: 2,
        building_collisions: 3,
        ground_collisions: 1,
        min_altitude_m: Some(0.8),
        conflicts: 11,
        min_separation_m: Some(1.234),
        min_building_clearance_m: None,
        obstacle_collisions: 1,
        min_threat_clearance_m: Some(-0.25),
        replans: 4,
        mob: world::mob::MobSummary {
            corridor_mouths: 1,
            entries: 3,
            inversions: 1,
            pushed_away: 2,
            time_lost_s: 1.5,
            stop_and_go: 0,
        },
        mission_time_s: 61.5,
        tracking_error_mean_m: 0.42,
        tracking_error_max_m: 3.81,
        mpc_solve_ms: world::recorder::SolveTimes {
            p50: 0.71,
            p99: 2.52,
            max: 4.93,
        },
        mpc_solve_cpu_ms: world::recorder::SolveTimes {
            p50: 0.41,
            p99: 1.02,
            max: 2.5,
        },
        mpc_iterations: world::recorder::SolveIterations {
            p50: 7,
            p99: 50,
            max: 50,
            mean: 12.46,
        },
        messages: world::recorder::MessageCounts {
            sent: 60_000,
            received: 51_234,
            out_of_range: 8_766,
            lost: 12,
            rejected: world::recorder::RejectedCounts {
                total: 5,
                replayed: 5,
                ..Default::default()
            },
        },
        mpc_solves: world::recorder::SolveExits {
            converged: 900,
            iteration_cap: 80,
            time_budget: 3,
            stalled: 17,
        },
        safety_interventions: 42,
        control_steps: 4200,
        safety_interventions_per_1000_steps: Some(10.0),
        safety_causes: world::recorder::SafetyCauses {
            surfaces: 30,
            ground: 2,
            neighbours: 15,
        },
        deadline_misses: 9,
        loop_late_ms: world::recorder::LoopLateness { p99: 1.25, max: 7.5 },
        sim_s: 150.0,
        clock_windows: 7500,
        join_s: 1.25,
        wall_s: 37.5,
        interrupted: false,
    };
    let text = serde_json::to_string(&summary).expect("serialises");
    serde_json::from_str(&text).expect("parses")
}

#[test]
fn summary_table_prints_every_key_of_a_run_summary() {
    let table = summary_table(&sample_summary());
    for row in [
        "scenario                    fort_benning",
        "seed                        7",
        "clock                       lockstep",
        "broadcast period            40 ms",
        "sensing range               30.0 m",
        "agents                      16",
        "arrived                     15",
        "lost                        1",
        "cells covered               14",
        "vehicle collisions          2",
        "building collisions         3",
        "ground collisions           1",
        "conflicts (< σ_min)         11",
        "min separation              1.23 m",
        "min building clearance      —",
        "min altitude                0.80 m",
        "obstacle collisions         1",
        "min threat clearance        -0.25 m",
        "replans (obstacles, stuck)  4",
        "mission time                61.50 s",
        "mob mouths / entries        1 / 3",
        "mob inversions / pushed     1 / 2",
        "mob time lost at mouths     1.50 s",
        "mob stop-and-go             0",
        "tracking error mean / max   0.42 / 3.81 m",
        "MPC solve p50 / p99 / max   0.71 / 2.52 / 4.93 ms",
        "MPC CPU p50 / p99 / max     0.41 / 1.02 / 2.50 ms",
        "MPC iters p50 / p99 / max   7 / 50 / 50",
        "MPC iters mean              12.5",
        "MPC converged / capped      900 / 80",
        "MPC out of time / stalled   3 / 17",
        "safety interventions        42",
        "control steps               4200",
        "safety per 1000 steps       10.0",
        "safety walls/ground/nbrs    30 / 2 / 15",
        "messages sent / received    60000 / 51234",
        "messages out of range       8766",
        "messages lost               12",
        "messages rejected           5",
        "deadline misses             9",
        "loop lateness p99 / max     1.25 / 7.50 ms",
        "sim time                    150.00 s",
        "clock windows               7500",
        "join time                   1.25 s",
        "wall time                   37.50 s",
        "interrupted                 no",
        "sim / wall speed-up         4.00× real time",
    ] {
        assert!(
            table.contains(&format!("  {row}\n")),
            "missing '{row}' in\n{table}"
        );
    }
    // Every key was known, so no row beyond the 46 figures and the speed-up.
    assert_eq!(table.lines().count(), 1 + 47, "{table}");
}

/// A flight that follows the plan: each vehicle keeps its formation slot around its team's
/// common reference until the split, then falls in behind its team-mates onto its own leg,
/// with a small wobble. The referee judges it, so events.csv and summary.json are real.
fn reference_flight(dir: &Path) {
    let (scenario, plan) = fort_benning();
    let plan = &plan.plan;
    let map = config::Map::from_spec(&scenario.map);
    let mut recorder = FlightRecorder::create(dir).expect("recorder");
    let mut referee = Referee::new(scenario, &map, RefereeSettings::default());
    for v in &plan.vehicles {
        referee.set_target(v.id, v.target_m);
    }
    let end_s = plan
        .vehicles
        .iter()
        .map(|v| v.reference.end_time_s())
        .fold(0.0, f64::max)
        + 15.0;
    let ticks = (end_s.min(scenario.mission.time_limit_s) / 0.02).round() as u64;
    let mut samples = Vec::with_capacity(plan.vehicles.len());
    for tick in 0..=ticks {
        let t = tick as f64 * 0.02;
        samples.clear();
        for v in &plan.vehicles {
            let team = &plan.teams[v.team];
            let start = scenario.start_state(v.id).position_m;
            let slot = [
                start[0] - team.common.positions_m[0][0],
                start[1] - team.common.positions_m[0][1],
            ];
            let keep = ((team.split_time_s + 4.0 - t) / 10.0).clamp(0.0, 1.0);
            // Members fall in behind one another as they leave the formation, as the
            // replanner's collision penalty would spread them along a shared path.
            let rank = scenario.team_of(v.id).map_or(0, |(_, k)| k) as f64;
            let (r, vel) = v.reference.at(t - rank * 0.9 * (1.0 - keep));
            let phase = v.id as f64 * 0.7;
            let wobble = 0.35 * (0.9 * t + phase).sin() * (vel[0].hypot(vel[1]) / 10.0).min(1.0);
            let p = [
                r[0] + keep * slot[0] - wobble * 0.5,
                r[1] + keep * slot[1] + wobble,
                r[2] + 0.2 * (0.5 * t + phase).sin(),
            ];
            samples.push(TelemetrySample {
                tick,
                time_s: t,
                position_m: p,
                velocity_mps: vel,
                attitude_rad: [0.0, 0.0, vel[1].atan2(vel[0])],
                reference_m: r,
                id: v.id,
                mode: 0,
                safety: 0,
                reserved: 0,
            });
        }
        referee.observe_tick(&samples);
        for s in &samples {
            recorder.record_sample(s).expect("sample");
        }
        for e in referee.new_events().to_vec() {
            recorder.record_event(&e).expect("event");
        }
    }
    let summary = RunSummary::new(scenario, &referee.summary(), plan.vehicles.len() as u32);
    recorder.finish(&summary).expect("summary");
}

/// Renders the report of a reference-following Fort Benning flight. Set
/// `SWARM_REPORT_PREVIEW=DIR` to keep the files there for viewing.
#[test]
fn fort_benning_reference_flight_renders_sixteen_tracks_in_both_panels() {
    let keep = std::env::var_os("SWARM_REPORT_PREVIEW").map(PathBuf::from);
    let dir = keep.clone().unwrap_or_else(|| fresh_dir("fort-benning"));
    std::fs::create_dir_all(&dir).expect("dir");
    reference_flight(&dir);
    let (scenario, plan) = fort_benning();
    write_plan(&dir, plan).expect("plan written");
    let files = render_report(&dir, scenario).expect("renders");
    let top = std::fs::read_to_string(&files.top_view).expect("top view");
    assert_well_formed(&top);
    assert_eq!(panel_a(&top).matches("class=\"end-marker\"").count(), 16);
    assert_eq!(top.matches("class=\"end-marker\"").count(), 32);
    let sep = std::fs::read_to_string(&files.separation).expect("separation");
    assert_well_formed(&sep);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
            .expect("json");
    println!("{}", summary_table(&summary));
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
