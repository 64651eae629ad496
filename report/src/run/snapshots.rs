//! `snapshots.svg`: the paper's Fig. 5 as six snapshots (a)–(f) of one run — the formation,
//! the split into teams, the entry into the area of the designated cells, the corridors, the
//! way in, and the arrival — each with every vehicle where it was at that instant, its trail of
//! the seconds before, and the mob's marks so far.

use config::Scenario;
use config::events::EventKind;
use config::map::Map;
use config::plan::{MissionPlan, PlanFile};

use super::log::{EventRow, FlightLog};
use super::mob_marks::{MobMarkKind, draw_mob_marks, mob_marks};
use crate::map_plot::{draw_map, team_colour};
use crate::svg::{Svg, View};

/// Name of the picture in the output directory.
pub const SNAPSHOTS_FILE: &str = "snapshots.svg";

/// Width of one snapshot's map (px).
const PANEL_W_PX: f64 = 460.0;
/// Height of one snapshot's map at most (px).
const MAX_PANEL_H_PX: f64 = 700.0;
/// Room around a panel: axis labels left and below, its heading above (px).
const MARGIN_LEFT_PX: f64 = 56.0;
const MARGIN_TOP_PX: f64 = 44.0;
const MARGIN_BOTTOM_PX: f64 = 36.0;
/// Room for the picture's title (px).
const TITLE_PX: f64 = 40.0;
/// How much of each vehicle's past a snapshot shows (s).
const TRAIL_S: f64 = 8.0;

/// The six instants of the run, with what each shows.
pub fn snapshot_times(
    scenario: &Scenario,
    plan: &MissionPlan,
    log: &FlightLog,
    events: &[EventRow],
) -> [(f64, &'static str); 6] {
    let end_s = log.ticks.last().map_or(0.0, |t| t.time_s);
    let start_s = log.ticks.first().map_or(0.0, |t| t.time_s);
    let clamp = |t: f64| t.clamp(start_s, end_s);
    let split_s = clamp(
        plan.teams
            .iter()
            .map(|t| t.split_time_s)
            .fold(f64::INFINITY, f64::min),
    );
    let (lo, hi) = scenario.cells.extent_m();
    let inside = |p: &[f64; 3]| p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1];
    let town_s = log
        .ticks
        .iter()
        .find(|t| t.positions.iter().any(|(_, p)| inside(p)))
        .map_or(end_s, |t| t.time_s)
        .max(split_s);
    let arrival_s = events
        .iter()
        .filter(|e| e.kind == EventKind::Arrival.as_str())
        .map(|e| e.time_s)
        .fold(f64::NEG_INFINITY, f64::max);
    let last_s = if arrival_s.is_finite() {
        clamp(arrival_s)
    } else {
        end_s
    }
    .max(town_s);
    let mob_kinds = [EventKind::Inversion.as_str(), EventKind::Pushed.as_str()];
    let corridor_s = events
        .iter()
        .find(|e| mob_kinds.contains(&e.kind.as_str()))
        .map_or((town_s + last_s) / 2.0, |e| e.time_s)
        .clamp(town_s, last_s);
    [
        (start_s, "formation"),
        (split_s, "split into teams"),
        (town_s, "entering the cells' area"),
        (corridor_s, "at the corridors"),
        ((corridor_s + last_s) / 2.0, "on the way in"),
        (last_s, "arrival"),
    ]
}

/// The six snapshots of one run as an SVG document (3 × 2 panels of the whole map).
pub fn snapshots_svg(
    scenario: &Scenario,
    map: &Map,
    plan: &PlanFile,
    log: &FlightLog,
    events: &[EventRow],
) -> String {
    let (lo, hi) = ([map.min_m[0], map.min_m[1]], [map.max_m[0], map.max_m[1]]);
    // As wide as a panel allows, unless a map taller than wide would make it too tall.
    let scale = (PANEL_W_PX / (hi[0] - lo[0]).max(1.0)).min(MAX_PANEL_H_PX / (hi[1] - lo[1]).max(1.0));
    let panel_h = (hi[1] - lo[1]) * scale;
    let cell_w = MARGIN_LEFT_PX + PANEL_W_PX + 24.0;
    let cell_h = MARGIN_TOP_PX + panel_h + MARGIN_BOTTOM_PX;
    let mut svg = Svg::new(3.0 * cell_w + 24.0, TITLE_PX + 2.0 * cell_h);
    svg.text(
        (MARGIN_LEFT_PX, 26.0),
        &format!(
            "{} — six snapshots: positions (dots), the last {TRAIL_S:.0} s (lines) and the mob at corridor mouths",
            scenario.name
        ),
        "font-size=\"16\" font-weight=\"bold\"",
    );
    let marks = mob_marks(&plan.mouths, log, events);
    for (k, (time_s, what)) in snapshot_times(scenario, &plan.plan, log, events)
        .into_iter()
        .enumerate()
    {
        let view = View {
            x0_m: lo[0],
            y1_m: hi[1],
            scale_px_per_m: scale,
            left_px: (k % 3) as f64 * cell_w + MARGIN_LEFT_PX,
            top_px: TITLE_PX + (k / 3) as f64 * cell_h + MARGIN_TOP_PX,
        };
        draw_map(&mut svg, &view, scenario, map, lo, hi);
        draw_vehicles_at(&mut svg, &view, scenario, log, time_s);
        let so_far = marks
            .iter()
            .filter(|m| m.kind == MobMarkKind::Mouth || m.time_s.is_some_and(|t| t <= time_s + 1e-9));
        draw_mob_marks(&mut svg, &view, so_far);
        let letter = (b'a' + k as u8) as char;
        svg.text(
            (view.left_px, view.top_px - 12.0),
            &format!("({letter}) {what}, t = {time_s:.1} s"),
            "font-size=\"14\" font-weight=\"bold\" fill=\"#333\"",
        );
    }
    svg.finish()
}

/// Every vehicle at `time_s`: its trail of the [`TRAIL_S`] before and a dot with its id.
fn draw_vehicles_at(svg: &mut Svg, view: &View, scenario: &Scenario, log: &FlightLog, time_s: f64) {
    let colour = |id: u32| scenario.team_of(id).map_or("#777", |(t, _)| team_colour(t));
    for (&id, track) in &log.tracks {
        let mut trail: Vec<(f64, f64)> = Vec::new();
        for (t, p) in track
            .iter()
            .filter(|(t, _)| *t <= time_s + 1e-9 && *t >= time_s - TRAIL_S)
        {
            let q = view.px(p[0], p[1]);
            // Thinned to a point per pixel of travel; the last is the vehicle's position.
            match trail.last_mut() {
                Some(last) if (q.0 - last.0).hypot(q.1 - last.1) < 1.0 && *t < time_s - 1e-9 => {}
                Some(last) if (q.0 - last.0).hypot(q.1 - last.1) < 1.0 => *last = q,
                _ => trail.push(q),
            }
        }
        let Some(&(x, y)) = trail.last() else {
            continue;
        };
        svg.polyline(
            &trail,
            &format!(
                "stroke=\"{}\" stroke-width=\"1.6\" stroke-opacity=\"0.8\"",
                colour(id)
            ),
        );
        let r_px = (scenario.vehicles.radius_m * view.scale_px_per_m).max(3.0);
        svg.circle(
            (x, y),
            r_px,
            &format!("fill=\"{}\" stroke=\"#222\" stroke-width=\"0.8\"", colour(id)),
        );
        svg.text(
            (x + r_px + 1.5, y - r_px),
            &id.to_string(),
            "font-size=\"9\" fill=\"#222\" stroke=\"white\" stroke-width=\"2\" paint-order=\"stroke\"",
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::log::Tick;
    use std::collections::BTreeMap;

    #[test]
    fn the_six_instants_run_forward_from_the_start_to_the_last_arrival() {
        let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../config/scenarios/fort_benning.toml");
        let scenario = config::load_scenario(&file).expect("scenario");
        let map = Map::from_spec(&scenario.map);
        // One team that splits at 10 s; the snapshots read nothing else of the plan.
        let path = config::ReferencePath {
            start_time_s: 0.0,
            step_s: 0.1,
            positions_m: vec![[-100.0, 100.0, 4.0]],
            velocities_mps: vec![[5.0, 0.0, 0.0]],
        };
        let team = config::plan::TeamPlan {
            team: 0,
            name: "A".into(),
            common: path,
            waypoints_m: Vec::new(),
            split_time_s: 10.0,
            split_speed_mps: 5.0,
        };
        let plan = PlanFile {
            plan: MissionPlan {
                teams: vec![team],
                vehicles: Vec::new(),
                expanded_nodes: 0,
                tested_nodes: 0,
            },
            mouths: Vec::new(),
        };
        // One vehicle flying east along y = 100 from x = −100 at 5 m/s for 60 s.
        let ticks: Vec<Tick> = (0..=600)
            .map(|k| {
                let t = k as f64 * 0.1;
                Tick {
                    time_s: t,
                    positions: vec![(0, [-100.0 + 5.0 * t, 100.0, 4.0])],
                }
            })
            .collect();
        let tracks = BTreeMap::from([(0, ticks.iter().map(|t| (t.time_s, t.positions[0].1)).collect())]);
        let log = FlightLog {
            ticks,
            tracks,
            interventions: Vec::new(),
        };
        let arrival_row = || EventRow {
            time_s: 50.0,
            kind: EventKind::Arrival.as_str().into(),
            vehicle: 0,
            other: None,
            value_m: Some(1.0),
            detail: String::new(),
        };
        let times = snapshot_times(&scenario, &plan.plan, &log, &[arrival_row()]);
        assert!(times.windows(2).all(|w| w[0].0 <= w[1].0), "{times:?}");
        assert_eq!((times[0].0, times[5].0), (0.0, 50.0));
        let svg = snapshots_svg(&scenario, &map, &plan, &log, &[arrival_row()]);
        assert_eq!(svg.matches("(a) formation, t = 0.0 s").count(), 1);
        assert_eq!(svg.matches("(f) arrival, t = 50.0 s").count(), 1);
        // One vehicle: one dot per panel, and a trail in each panel but the first, where the
        // vehicle has not moved yet (a line of one point draws nothing).
        assert_eq!(
            svg.matches("stroke=\"#222\" stroke-width=\"0.8\"").count(),
            6,
            "a dot per panel"
        );
        assert_eq!(
            svg.matches("stroke-opacity=\"0.8\"").count(),
            5,
            "a trail per panel after the first"
        );
    }
}
