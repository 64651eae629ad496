//! `swarm plan FILE --out DIR`: plans the scenario's reference paths, writes them as CSV and
//! as a top-view picture, and prints the planning time and a per-vehicle table.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use config::Scenario;
use config::map::Map;
use world::planner::{MissionPlan, plan_scenario};

use crate::outcome::{CliError, EXIT_BAD_INPUT, write_file};
use report::map_plot::{
    CELL_MARKER, SPLIT_MARKER, START_MARKER, draw_designated_cells, draw_legend, draw_split_points,
    draw_start_positions, draw_targets, map_canvas, reference_points, team_colour,
};

/// Header of `paths.csv`.
pub const PATHS_HEADER: &str = "vehicle,team,t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps";

/// Marker for a team's common reference in the legend.
const COMMON_MARKER: &str =
    "<line x1=\"-10\" y1=\"0\" x2=\"10\" y2=\"0\" stroke=\"#777\" stroke-width=\"5\"/>";
/// Marker for a vehicle's leg in the legend.
const LEG_MARKER: &str =
    "<line x1=\"-10\" y1=\"0\" x2=\"10\" y2=\"0\" stroke=\"#777\" stroke-width=\"1.6\"/>";
/// Marker for the 10 s time ticks along the legs.
const TICK_MARKER: &str = "<circle r=\"2.2\" fill=\"#777\"/>";

/// Plans `scenario` (read from `file`) and writes `out/paths.csv` and `out/plan.svg`.
pub fn run(file: &Path, scenario: &Scenario, out: &Path) -> Result<(), CliError> {
    let bad = |message: String| CliError {
        message,
        code: EXIT_BAD_INPUT,
    };
    let map = Map::from_spec(&scenario.map);
    let started = Instant::now();
    let plan = plan_scenario(scenario, &map).map_err(|e| bad(format!("{}: {e}", file.display())))?;
    let planning_ms = started.elapsed().as_secs_f64() * 1e3;
    std::fs::create_dir_all(out).map_err(|e| bad(format!("{}: cannot create: {e}", out.display())))?;
    let csv_path = out.join("paths.csv");
    write_file(&csv_path, paths_csv(scenario, &plan).as_bytes())?;
    let svg_path = out.join("plan.svg");
    write_file(&svg_path, plan_svg(scenario, &map, &plan, planning_ms).as_bytes())?;
    print!("{}", plan_table(scenario, &plan, planning_ms));
    println!("wrote {} and {}", csv_path.display(), svg_path.display());
    Ok(())
}

/// Every vehicle's reference at its sampling step, one row per sample.
pub fn paths_csv(scenario: &Scenario, plan: &MissionPlan) -> String {
    let mut out = String::with_capacity(plan.vehicles.len() * 600 * 64);
    let _ = writeln!(out, "{PATHS_HEADER}");
    for v in &plan.vehicles {
        let team = &scenario.teams[v.team].name;
        let r = &v.reference;
        for (k, (p, vel)) in r.positions_m.iter().zip(&r.velocities_mps).enumerate() {
            let t = r.start_time_s + k as f64 * r.step_s;
            let _ = writeln!(
                out,
                "{},{team},{t:.2},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}",
                v.id, p[0], p[1], p[2], vel[0], vel[1], vel[2]
            );
        }
    }
    out
}

/// The planning time and one line per vehicle: cell, length, duration, closest building.
pub fn plan_table(scenario: &Scenario, plan: &MissionPlan, planning_ms: f64) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Planned {} vehicles in {} teams in {planning_ms:.1} ms ({} A* nodes expanded, {} lattice nodes tested)",
        plan.vehicles.len(),
        plan.teams.len(),
        plan.expanded_nodes,
        plan.tested_nodes
    );
    for t in &plan.teams {
        let team = &scenario.teams[t.team];
        let _ = writeln!(
            out,
            "  team {:<3} common {:>6.1} s to split ({:.0}, {:.0}, {:.0}) m at {:.1} m/s, band {:.0}–{:.0} m",
            t.name,
            t.split_time_s,
            team.split_m[0],
            team.split_m[1],
            team.split_m[2],
            t.split_speed_mps,
            team.altitude_min_m,
            team.altitude_max_m
        );
    }
    let _ = writeln!(
        out,
        "\n  {:>7} {:>4} {:>4} {:>9} {:>10} {:>11} {:>15} {:>9}",
        "vehicle", "team", "cell", "length_m", "duration_s", "leg_start_s", "min_clearance_m", "a*_nodes"
    );
    for v in &plan.vehicles {
        let clearance = if v.min_clearance_m.is_finite() {
            format!("{:.2}", v.min_clearance_m)
        } else {
            "> 30".into()
        };
        let _ = writeln!(
            out,
            "  {:>7} {:>4} {:>4} {:>9.1} {:>10.1} {:>11.1} {:>15} {:>9}",
            v.id,
            scenario.teams[v.team].name,
            v.cell,
            v.length_m,
            v.duration_s,
            v.leg_start_s,
            clearance,
            v.expanded_nodes
        );
    }
    out
}

/// The map with each team's common reference (thick), each vehicle's leg (thin, dots every
/// 10 s), the split points, the start formation and the designated cells.
pub fn plan_svg(scenario: &Scenario, map: &Map, plan: &MissionPlan, planning_ms: f64) -> String {
    let title = format!(
        "{} — planned references of {} vehicles in {} teams ({planning_ms:.0} ms)",
        scenario.name,
        plan.vehicles.len(),
        plan.teams.len()
    );
    let mut canvas = map_canvas(scenario, map, &title);
    let view = canvas.view;
    let svg = &mut canvas.svg;
    draw_designated_cells(svg, &view, scenario, plan);
    for t in &plan.teams {
        let colour = team_colour(t.team);
        let pts = reference_points(&view, &t.common, t.common.start_time_s);
        svg.polyline(
            &pts,
            &format!(
                "stroke=\"{colour}\" stroke-width=\"5\" stroke-opacity=\"0.75\" stroke-linejoin=\"round\""
            ),
        );
    }
    for v in &plan.vehicles {
        let colour = team_colour(v.team);
        let pts = reference_points(&view, &v.reference, v.leg_start_s);
        svg.polyline(
            &pts,
            &format!("stroke=\"{colour}\" stroke-width=\"1.6\" stroke-linejoin=\"round\""),
        );
        let r = &v.reference;
        let every = (10.0 / r.step_s).round().max(1.0) as usize;
        for (k, p) in r.positions_m.iter().enumerate().step_by(every) {
            if r.start_time_s + k as f64 * r.step_s > v.leg_start_s {
                svg.circle(view.px(p[0], p[1]), 2.2, &format!("fill=\"{colour}\""));
            }
        }
    }
    draw_targets(svg, &view, plan);
    draw_split_points(svg, &view, scenario, plan);
    draw_start_positions(svg, &view, scenario);
    draw_legend(
        &mut canvas,
        scenario,
        map,
        &[
            (START_MARKER, "start position (id)"),
            (COMMON_MARKER, "team common reference"),
            (LEG_MARKER, "vehicle leg"),
            (TICK_MARKER, "leg position every 10 s"),
            (SPLIT_MARKER, "team split point"),
            (CELL_MARKER, "designated cell (vehicle)"),
        ],
    );
    canvas.svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn fort_benning_path() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml")
    }

    #[test]
    fn plan_writes_paths_csv_with_every_reference_sample_and_an_svg() {
        let file = fort_benning_path();
        let scenario = config::load_scenario(&file).expect("scenario loads");
        let out = std::env::temp_dir().join(format!("swarm-plan-{}", std::process::id()));
        run(&file, &scenario, &out).expect("plans and writes");
        let csv = std::fs::read_to_string(out.join("paths.csv")).expect("paths.csv");
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some(PATHS_HEADER));
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert!(rows.iter().all(|r| r.len() == 9));
        let vehicles: std::collections::BTreeSet<&str> = rows.iter().map(|r| r[0]).collect();
        assert_eq!(vehicles.len(), 16);
        assert!(rows.len() > 16 * 200, "{} rows", rows.len());
        let svg = std::fs::read_to_string(out.join("plan.svg")).expect("plan.svg");
        assert!(svg.contains("team common reference") && svg.trim_end().ends_with("</svg>"));
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn unwritable_out_dir_is_a_one_line_bad_input_error() {
        let file = fort_benning_path();
        let scenario = config::load_scenario(&file).expect("scenario loads");
        let err = run(&file, &scenario, Path::new("/proc/no/such/dir")).expect_err("cannot create");
        assert_eq!(err.code, EXIT_BAD_INPUT);
        assert!(
            err.message.starts_with("/proc/no/such/dir: cannot create"),
            "{}",
            err.message
        );
        assert!(!err.message.contains('\n'));
    }
}
