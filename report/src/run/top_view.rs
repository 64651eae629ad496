//! `top_view.svg`: the paper's Fig. 5 seen from above. Panel (a) is the whole map — the
//! formation, the split into teams and the approach; panel (b) zooms on where the designated
//! cells are, so the paths between the buildings can be read. Both show planned (dashed) and flown (solid)
//! paths, start and end positions, designated cells, collisions and conflicts.

use config::Scenario;
use config::events::EventKind;
use config::map::Map;
use config::plan::{MissionPlan, PlanFile};

use super::log::{EventRow, FlightLog};
use super::mob_marks::{MOB_LEGEND, MobMark, draw_mob_marks, mob_marks};
use super::separation::{COLLISION_COLOUR, SIGMA_COLOUR, closest_approach};
use super::top_view_layout::{Layout, Panel, draw_zoom_frame};
use crate::map_plot::{
    CELL_MARKER, MapCanvas, SPLIT_MARKER, START_MARKER, draw_designated_cells, draw_legend, draw_map,
    draw_split_points, draw_start_positions, draw_targets, reference_points, team_colour,
};
use crate::svg::{Svg, View};

pub(super) const LEFT_PX: f64 = 60.0;
pub(super) const TOP_PX: f64 = 56.0;
pub(super) const LEGEND_PX: f64 = 250.0;
/// Scale of panel (a), as the scenario and plan pictures.
pub(super) const FULL_SCALE_PX_PER_M: f64 = 2.6;
/// Scale of panel (b): the 5 m alley is 25 px wide.
pub(super) const TOWN_SCALE_PX_PER_M: f64 = 5.0;
/// Margin around the cell grid in panel (b) (m).
pub(super) const TOWN_MARGIN_M: f64 = 10.0;
/// Gap between the panels (px), room for axis labels and the panel heading.
pub(super) const PANEL_GAP_PX: f64 = 90.0;
/// Hysteresis of the referee's encounters (m): an encounter ends this far past its threshold.
const RELEASE_M: f64 = 0.5;
/// Time between the dots along the flown paths (s).
const DOT_EVERY_S: f64 = 10.0;

/// Marker for a planned path in the legend.
const PLANNED_MARKER: &str = "<line x1=\"-10\" y1=\"0\" x2=\"10\" y2=\"0\" stroke=\"#777\" stroke-width=\"1.3\" stroke-dasharray=\"4 3\"/>";
/// Marker for a flown path in the legend.
const FLOWN_MARKER: &str =
    "<line x1=\"-10\" y1=\"0\" x2=\"10\" y2=\"0\" stroke=\"#777\" stroke-width=\"2\"/>";
/// Marker for the dots along the flown paths in the legend.
const DOT_MARKER: &str = "<circle r=\"2.2\" fill=\"#777\"/>";
/// Marker for an end position in the legend.
const END_MARKER: &str =
    "<rect x=\"-4.5\" y=\"-4.5\" width=\"9\" height=\"9\" fill=\"#777\" stroke=\"#222\"/>";

/// A collision or conflict to mark, where the pair was closest.
struct Incident {
    collision: bool,
    at_m: [f64; 2],
    label: String,
}

fn incidents(scenario: &Scenario, log: &FlightLog, events: &[EventRow]) -> Vec<Incident> {
    let collision_m = 2.0 * scenario.vehicles.radius_m;
    let sigma_m = scenario.replanner.sigma_min_m;
    let mut out = Vec::new();
    for e in events {
        let pair_release = if e.kind == EventKind::VehicleCollision.as_str() {
            Some(collision_m + RELEASE_M)
        } else if e.kind == EventKind::Conflict.as_str() {
            Some(sigma_m + RELEASE_M)
        } else {
            None
        };
        let collision = e.kind != EventKind::Conflict.as_str();
        match (pair_release, e.other) {
            (Some(release), Some(other)) => {
                if let Some((_, mid, _)) = closest_approach(log, e.vehicle, other, e.time_s, release) {
                    out.push(Incident {
                        collision,
                        at_m: [mid[0], mid[1]],
                        label: format!("{}×{}", e.vehicle, other),
                    });
                }
            }
            _ if e.kind == EventKind::BuildingCollision.as_str() => {
                let tick = log.ticks.get(log.tick_at_or_after(e.time_s));
                if let Some(p) = tick.and_then(|t| t.position(e.vehicle)) {
                    out.push(Incident {
                        collision: true,
                        at_m: [p[0], p[1]],
                        label: e.vehicle.to_string(),
                    });
                }
            }
            _ => {}
        }
    }
    out
}

/// Pixel points of a flown track, thinned to one per 0.7 px of travel.
fn track_points(view: &View, track: &[(f64, [f64; 3])]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(track.len() / 2 + 2);
    for (k, (_, p)) in track.iter().enumerate() {
        let q = view.px(p[0], p[1]);
        let far = pts.last().is_none_or(|l| (l.0 - q.0).hypot(l.1 - q.1) >= 0.7);
        if far || k + 1 == track.len() {
            pts.push(q);
        }
    }
    pts
}

struct Run<'a> {
    scenario: &'a Scenario,
    map: &'a Map,
    plan: &'a MissionPlan,
    log: &'a FlightLog,
    incidents: &'a [Incident],
    mob: &'a [MobMark],
}

fn draw_panel(svg: &mut Svg, p: &Panel, run: &Run) {
    let (view, s) = (&p.view, run.scenario);
    draw_map(svg, view, s, run.map, p.lo, p.hi);
    let (x0, y0) = view.px(p.lo[0], p.hi[1]);
    let (w, h) = (view.len(p.hi[0] - p.lo[0]), view.len(p.hi[1] - p.lo[1]));
    svg.raw(&format!(
        "<clipPath id=\"clip-{id}\"><rect x=\"{x0:.1}\" y=\"{y0:.1}\" width=\"{w:.1}\" height=\"{h:.1}\"/></clipPath>\n<g id=\"panel-{id}\" clip-path=\"url(#clip-{id})\">",
        id = p.id
    ));
    draw_designated_cells(svg, view, s, run.plan);
    draw_obstacles(svg, view, s);
    draw_references(svg, view, run.plan, if p.whole_map { 1.0 } else { 1.3 });
    draw_tracks(svg, p, run);
    if p.whole_map {
        draw_split_points(svg, view, s, run.plan);
        draw_start_positions(svg, view, s);
    }
    draw_interventions(svg, view, run.log);
    draw_end_markers(svg, view, run);
    draw_targets(svg, view, run.plan);
    draw_incidents(svg, view, run.incidents);
    draw_mob_marks(svg, view, run.mob);
    svg.raw("</g>");
    panel_label(svg, p, (x0, y0, w));
}

/// Colour of the safety filter's marks.
const SAFETY_COLOUR: &str = "#8c564b";

/// Marker of one control step at which the safety filter changed the command.
const SAFETY_MARKER: &str = "<circle r=\"1.6\" fill=\"#8c564b\" fill-opacity=\"0.6\"/>";

/// A small dot wherever the safety filter changed a vehicle's command (one per control step),
/// so a cluster shows where the plan asked for more than the filter allows.
fn draw_interventions(svg: &mut Svg, view: &View, log: &FlightLog) {
    for (_, p) in &log.interventions {
        let (x, y) = view.px(p[0], p[1]);
        svg.circle(
            (x, y),
            1.6,
            &format!("class=\"safety-mark\" fill=\"{SAFETY_COLOUR}\" fill-opacity=\"0.6\""),
        );
    }
}

/// The planned references, dashed in team colours: each team's common path and each leg.
fn draw_references(svg: &mut Svg, view: &View, plan: &MissionPlan, thin: f64) {
    for t in &plan.teams {
        let pts = reference_points(view, &t.common, t.common.start_time_s);
        let style = format!(
            "stroke=\"{}\" stroke-width=\"{thin:.1}\" stroke-dasharray=\"4 3\"",
            team_colour(t.team)
        );
        svg.polyline(&pts, &style);
    }
    for v in &plan.vehicles {
        let pts = reference_points(view, &v.reference, v.leg_start_s);
        let style = format!(
            "stroke=\"{}\" stroke-width=\"{thin:.1}\" stroke-dasharray=\"4 3\"",
            team_colour(v.team)
        );
        svg.polyline(&pts, &style);
    }
}

/// Vehicle `id`'s team colour (grey when in no team).
fn colour_of(s: &Scenario, id: u32) -> &'static str {
    s.team_of(id).map_or("#777", |(t, _)| team_colour(t))
}

/// The flown tracks, solid in team colours, with a dot every [`DOT_EVERY_S`].
fn draw_tracks(svg: &mut Svg, p: &Panel, run: &Run) {
    let (view, s) = (&p.view, run.scenario);
    let solid = if p.whole_map { 1.6 } else { 2.2 };
    for (&id, track) in &run.log.tracks {
        let style = format!(
            "stroke=\"{}\" stroke-width=\"{solid:.1}\" stroke-opacity=\"0.9\" stroke-linejoin=\"round\"",
            colour_of(s, id)
        );
        svg.polyline(&track_points(view, track), &style);
        // The team leader's dots carry their time on panel (a), so the approach reads as a
        // sequence of snapshots like the paper's Fig. 5 (a)–(f).
        let leader = p.whole_map && s.team_of(id).is_some_and(|(_, k)| k == 0);
        // The first dot comes after the start, which has its own marker.
        let mut next_dot_s = track
            .first()
            .map_or(0.0, |(t, _)| ((t / DOT_EVERY_S).floor() + 1.0) * DOT_EVERY_S);
        for (t, q) in track {
            if *t + 1e-6 >= next_dot_s {
                let (x, y) = view.px(q[0], q[1]);
                svg.circle((x, y), 2.2, &format!("fill=\"{}\"", colour_of(s, id)));
                if leader {
                    svg.text(
                        (x, y - 6.0),
                        &format!("{next_dot_s:.0} s"),
                        "font-size=\"9\" text-anchor=\"middle\" fill=\"#444\" stroke=\"white\" stroke-width=\"2.5\" paint-order=\"stroke\"",
                    );
                }
                next_dot_s += DOT_EVERY_S;
            }
        }
    }
}

/// Where each vehicle's track ends: a square in its team colour.
fn draw_end_markers(svg: &mut Svg, view: &View, run: &Run) {
    for (&id, track) in &run.log.tracks {
        if let Some((_, q)) = track.last() {
            let (x, y) = view.px(q[0], q[1]);
            svg.rect(
                x - 4.5,
                y - 4.5,
                9.0,
                9.0,
                &format!(
                    "class=\"end-marker\" fill=\"{}\" stroke=\"#222\"",
                    colour_of(run.scenario, id)
                ),
            );
        }
    }
}

/// The panel's title above its top-left corner `x0, y0` and width `w` (px).
fn panel_label(svg: &mut Svg, p: &Panel, (x0, y0, w): (f64, f64, f64)) {
    let label = if p.whole_map {
        "(a) whole map: start, split points, planned and flown paths".to_string()
    } else {
        format!(
            "(b) where the designated cells are: x {:.0} to {:.0} m, y {:.0} to {:.0} m",
            p.lo[0], p.hi[0], p.lo[1], p.hi[1]
        )
    };
    svg.text(
        (x0 + w / 2.0, y0 - 10.0),
        &label,
        "font-size=\"14\" font-weight=\"bold\" text-anchor=\"middle\" fill=\"#333\"",
    );
}

/// The unmapped obstacles in red where they first appear (a moving one's path dotted), named
/// with their appearance time: only the world knew them before the flight.
fn draw_obstacles(svg: &mut Svg, view: &View, s: &Scenario) {
    use config::scenario::ObstacleShape;
    let style = "fill=\"#d62728\" fill-opacity=\"0.35\" stroke=\"#d62728\" stroke-width=\"1.5\"";
    for o in &s.obstacles {
        let solid = o.solid();
        let (cx, cy) = view.px(solid.center_m.x, solid.center_m.y);
        match solid.shape {
            ObstacleShape::Box => {
                let (w, h) = (view.len(2.0 * solid.half_m.x), view.len(2.0 * solid.half_m.y));
                svg.rect(cx - w / 2.0, cy - h / 2.0, w, h, style);
            }
            ObstacleShape::Cylinder => svg.circle((cx, cy), view.len(solid.half_m.x), style),
        }
        if !o.path_m.is_empty() {
            let mut pts = vec![(cx, cy)];
            pts.extend(o.path_m.iter().map(|p| view.px(p[0], p[1])));
            svg.polyline(
                &pts,
                "stroke=\"#d62728\" stroke-width=\"1.2\" stroke-dasharray=\"1 3\"",
            );
        }
        let when = if o.appear_s > 0.0 {
            format!(" from {:.0} s", o.appear_s)
        } else {
            String::new()
        };
        svg.text(
            (cx, cy - view.len(solid.half_m.y) - 4.0),
            &format!("{}{when}", o.name),
            "font-size=\"9\" text-anchor=\"middle\" fill=\"#a01010\" stroke=\"white\" stroke-width=\"2.5\" paint-order=\"stroke\"",
        );
    }
}

fn draw_incidents(svg: &mut Svg, view: &View, incidents: &[Incident]) {
    let halo = "stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\"";
    for i in incidents.iter().filter(|i| !i.collision) {
        let (x, y) = view.px(i.at_m[0], i.at_m[1]);
        svg.circle(
            (x, y),
            4.5,
            &format!("class=\"conflict-marker\" fill=\"{SIGMA_COLOUR}\" fill-opacity=\"0.35\" stroke=\"{SIGMA_COLOUR}\" stroke-width=\"1.8\""),
        );
    }
    for i in incidents.iter().filter(|i| i.collision) {
        let (x, y) = view.px(i.at_m[0], i.at_m[1]);
        svg.raw(&format!(
            "<g class=\"collision-marker\" transform=\"translate({x:.1},{y:.1})\" stroke=\"{COLLISION_COLOUR}\" stroke-width=\"3\"><line x1=\"-7\" y1=\"-7\" x2=\"7\" y2=\"7\"/><line x1=\"-7\" y1=\"7\" x2=\"7\" y2=\"-7\"/></g>"
        ));
        svg.text(
            (x + 9.0, y - 8.0),
            &i.label,
            &format!("font-size=\"12\" font-weight=\"bold\" fill=\"{COLLISION_COLOUR}\" {halo}"),
        );
    }
}

/// Counts of the run's events by kind, and its first conflicts and collisions, as text lines.
fn event_lines(events: &[EventRow]) -> Vec<String> {
    let count = |k: EventKind| events.iter().filter(|e| e.kind == k.as_str()).count();
    let mut lines = vec![
        format!("vehicle collisions: {}", count(EventKind::VehicleCollision)),
        format!("building collisions: {}", count(EventKind::BuildingCollision)),
        format!(
            "obstacle collisions: {}   replans: {}",
            count(EventKind::ObstacleCollision),
            count(EventKind::Replan)
        ),
        format!("conflicts (< σ_min): {}", count(EventKind::Conflict)),
        format!("arrivals: {}", count(EventKind::Arrival)),
        format!(
            "mob: inversions {}, pushed away {}, stop-and-go {}",
            count(EventKind::Inversion),
            count(EventKind::Pushed),
            count(EventKind::StopAndGo)
        ),
        format!(
            "lost: {}   kills: {}",
            count(EventKind::Lost),
            count(EventKind::Kill)
        ),
        String::new(),
    ];
    let pairs = [
        EventKind::VehicleCollision,
        EventKind::BuildingCollision,
        EventKind::ObstacleCollision,
        EventKind::Conflict,
    ];
    let listed: Vec<&EventRow> = events
        .iter()
        .filter(|e| pairs.iter().any(|k| e.kind == k.as_str()))
        .collect();
    for e in listed.iter().take(18) {
        let who = e
            .other
            .map_or(format!("{}", e.vehicle), |o| format!("{}×{}", e.vehicle, o));
        let value = e.value_m.map_or(String::new(), |v| format!(" {v:.2} m"));
        lines.push(format!(
            "{:>7.2} s  {} {who}{value}",
            e.time_s,
            e.kind.replace('_', " ")
        ));
    }
    if listed.len() > 18 {
        lines.push(format!("… and {} more in events.csv", listed.len() - 18));
    }
    lines
}

/// The two-panel top view of a run as an SVG document.
pub fn top_view_svg(
    scenario: &Scenario,
    map: &Map,
    plan: &PlanFile,
    log: &FlightLog,
    events: &[EventRow],
) -> String {
    let layout = Layout::of(scenario, map);
    let incidents = incidents(scenario, log, events);
    let mob = mob_marks(&plan.mouths, log, events);
    let run = Run {
        scenario,
        map,
        plan: &plan.plan,
        log,
        incidents: &incidents,
        mob: &mob,
    };
    let end_s = log.ticks.last().map_or(0.0, |t| t.time_s);
    let mut svg = Svg::new(layout.width_px, layout.height_px);
    svg.text(
        (LEFT_PX, 26.0),
        &format!(
            "{} — {} vehicles flown for {end_s:.1} s: planned (dashed) and flown (solid) paths",
            scenario.name,
            log.tracks.len()
        ),
        "font-size=\"17\" font-weight=\"bold\"",
    );
    draw_panel(&mut svg, &layout.full, &run);
    draw_zoom_frame(&mut svg, &layout.full, &layout.town);
    draw_panel(&mut svg, &layout.town, &run);
    let mut canvas = MapCanvas {
        svg,
        view: layout.full.view,
        legend_left_px: LEFT_PX + layout.full_w_px + 16.0,
    };
    let legend: Vec<(&str, &str)> = LEGEND.iter().chain(&MOB_LEGEND).copied().collect();
    draw_legend(&mut canvas, scenario, map, &legend);
    let mut svg = canvas.svg;
    let box_x = LEFT_PX + layout.town_w_px + 40.0;
    let mut y = layout.town.view.top_px + 14.0;
    svg.text((box_x, y), "Events", "font-size=\"14\" font-weight=\"bold\"");
    for line in event_lines(events) {
        y += 18.0;
        svg.text((box_x, y), &line, "font-size=\"12\"");
    }
    svg.finish()
}

/// The legend's entries beside the whole-map panel: marker and what it means.
const LEGEND: [(&str, &str); 10] = [
    (START_MARKER, "start position (id)"),
    (PLANNED_MARKER, "planned path"),
    (FLOWN_MARKER, "flown path"),
    (DOT_MARKER, "flown position every 10 s"),
    (SPLIT_MARKER, "team split point"),
    (CELL_MARKER, "designated cell (vehicle)"),
    (END_MARKER, "end position"),
    (SAFETY_MARKER, "safety filter acted (one control step)"),
    (
        "<circle r=\"4.5\" fill=\"#ff7f0e\" fill-opacity=\"0.35\" stroke=\"#ff7f0e\" stroke-width=\"1.8\"/>",
        "conflict (< σ_min), closest point",
    ),
    (
        "<g stroke=\"#d62728\" stroke-width=\"3\"><line x1=\"-6\" y1=\"-6\" x2=\"6\" y2=\"6\"/><line x1=\"-6\" y1=\"6\" x2=\"6\" y2=\"-6\"/></g>",
        "collision (vehicle ids)",
    ),
];
