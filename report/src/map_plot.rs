//! The top-view picture of a scenario: buildings shaded by height, numbered cells, start
//! formation, designated cells and split points in team colours, with a legend.

use config::map::Map;
use config::plan::MissionPlan;
use config::scenario::{AltitudeBand, TeamSpec};
use config::{ReferencePath, Scenario};

use crate::svg::{Svg, View, count, fit_scale, scale_bar_m};

/// Team colours (Tableau 10), cycled when there are more teams.
pub const TEAM_COLOURS: [&str; 6] = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2"];

const MARGIN_LEFT_PX: f64 = 60.0;
const MARGIN_TOP_PX: f64 = 56.0;
const MARGIN_BOTTOM_PX: f64 = 50.0;
const LEGEND_PX: f64 = 250.0;
/// Pixels per metre of the plot: a 200 m village is about 500 px.
const SCALE_PX_PER_M: f64 = 2.6;
/// The longer side of a map's plot is at least this long (px): a 50 m yard is enlarged.
pub const MIN_PLOT_PX: f64 = 480.0;
/// The longer side of a map's plot is at most this long (px): a city is shrunk to a screen.
pub const MAX_PLOT_PX: f64 = 1600.0;
/// Cells smaller than this on the picture (px) are not numbered.
const MIN_NUMBERED_CELL_PX: f64 = 18.0;
/// Buildings smaller than this on the picture (px, wide and high) carry no height label.
const MIN_LABELLED_BUILDING_PX: (f64, f64) = (26.0, 14.0);
/// Teams listed one by one in a legend; more are summed up in a line.
const LEGEND_TEAMS: usize = 12;
/// Roof heights listed one by one in a legend; more are shown as a ramp of this many.
const LEGEND_HEIGHTS: usize = 8;

/// Colour of a team by its index.
pub fn team_colour(team: usize) -> &'static str {
    TEAM_COLOURS[team % TEAM_COLOURS.len()]
}

/// Grey of a roof: taller is darker, so heights read at a glance.
pub fn roof_fill(height_m: f64, tallest_m: f64) -> String {
    let t = if tallest_m > 0.0 {
        (height_m / tallest_m).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let level = (225.0 - 150.0 * t).round() as u8;
    format!("rgb({level},{level},{})", level.saturating_add(8))
}

/// A plot frame for the whole map: the canvas, its view, and the map drawn on it.
pub struct MapCanvas {
    /// The document.
    pub svg: Svg,
    /// World → pixel mapping.
    pub view: View,
    /// Right edge of the plot area (px): the legend starts here.
    pub legend_left_px: f64,
}

/// Draws the map (ground, cells, buildings, axes) and leaves room for overlays and a legend.
pub fn map_canvas(scenario: &Scenario, map: &Map, title: &str) -> MapCanvas {
    let (w_m, h_m) = (map.max_m[0] - map.min_m[0], map.max_m[1] - map.min_m[1]);
    let scale = fit_scale(SCALE_PX_PER_M, [w_m, h_m], MIN_PLOT_PX, MAX_PLOT_PX);
    let plot_w = w_m * scale;
    let plot_h = h_m * scale;
    let width = MARGIN_LEFT_PX + plot_w + LEGEND_PX;
    let height = (MARGIN_TOP_PX + plot_h + MARGIN_BOTTOM_PX).max(460.0);
    let view = View {
        x0_m: map.min_m[0],
        y1_m: map.max_m[1],
        scale_px_per_m: scale,
        left_px: MARGIN_LEFT_PX,
        top_px: MARGIN_TOP_PX,
    };
    let mut svg = Svg::new(width, height);
    svg.text(
        (MARGIN_LEFT_PX, 24.0),
        title,
        "font-size=\"16\" font-weight=\"bold\"",
    );
    draw_map(
        &mut svg,
        &view,
        scenario,
        map,
        [map.min_m[0], map.min_m[1]],
        [map.max_m[0], map.max_m[1]],
    );
    MapCanvas {
        svg,
        view,
        legend_left_px: MARGIN_LEFT_PX + plot_w + 16.0,
    }
}

/// Draws the ground, cells, buildings and axes of the window `lo`..`hi` (m) of the map in `view`.
pub fn draw_map(svg: &mut Svg, view: &View, scenario: &Scenario, map: &Map, lo: [f64; 2], hi: [f64; 2]) {
    let (left, top) = view.px(lo[0], hi[1]);
    svg.rect(
        left,
        top,
        view.len(hi[0] - lo[0]),
        view.len(hi[1] - lo[1]),
        "fill=\"#f3f0e8\" stroke=\"#888\"",
    );
    draw_cells(svg, view, scenario);
    draw_buildings(svg, view, map);
    draw_axes(svg, view, lo, hi);
}

fn draw_cells(svg: &mut Svg, view: &View, s: &Scenario) {
    let c = &s.cells;
    let (lo, hi) = c.extent_m();
    for k in 0..=c.columns {
        let x = lo[0] + k as f64 * c.size_m;
        svg.line(
            view.px(x, lo[1]),
            view.px(x, hi[1]),
            "stroke=\"#c9c4b8\" stroke-width=\"0.8\"",
        );
    }
    for k in 0..=c.rows {
        let y = lo[1] + k as f64 * c.size_m;
        svg.line(
            view.px(lo[0], y),
            view.px(hi[0], y),
            "stroke=\"#c9c4b8\" stroke-width=\"0.8\"",
        );
    }
    let font = (view.len(c.size_m) * 0.22).clamp(6.0, 11.0);
    // Numbers in cells too small to hold them would only be a grey smudge.
    if view.len(c.size_m) < MIN_NUMBERED_CELL_PX {
        return;
    }
    for cell in 1..=c.count() {
        let Some(centre) = c.center_m(cell) else { continue };
        let (x, y) = view.px(centre[0] - c.size_m / 2.0, centre[1] + c.size_m / 2.0);
        svg.text(
            (x + 2.0, y + font + 1.0),
            &cell.to_string(),
            &format!("font-size=\"{font:.1}\" fill=\"#8a8474\""),
        );
    }
}

fn draw_buildings(svg: &mut Svg, view: &View, map: &Map) {
    let tallest = map.tallest_roof_m();
    for b in &map.buildings {
        let pts: Vec<(f64, f64)> = b.footprint_m.iter().map(|v| view.px(v[0], v[1])).collect();
        let style = format!(
            "fill=\"{}\" stroke=\"#3c3c3c\" stroke-width=\"1\"",
            roof_fill(b.height_m, tallest)
        );
        svg.polygon(&pts, &style);
        let cx = (b.bbox_min_m[0] + b.bbox_max_m[0]) / 2.0;
        let cy = (b.bbox_min_m[1] + b.bbox_max_m[1]) / 2.0;
        let (x, y) = view.px(cx, cy);
        let (w_px, h_px) = (
            view.len(b.bbox_max_m[0] - b.bbox_min_m[0]),
            view.len(b.bbox_max_m[1] - b.bbox_min_m[1]),
        );
        if w_px < MIN_LABELLED_BUILDING_PX.0 || h_px < MIN_LABELLED_BUILDING_PX.1 {
            continue;
        }
        let ink = if b.height_m / tallest.max(1e-9) > 0.55 {
            "#fff"
        } else {
            "#222"
        };
        svg.text(
            (x, y - 6.0),
            &format!("{:.0} m", b.height_m),
            &format!("font-size=\"11\" font-weight=\"bold\" text-anchor=\"middle\" fill=\"{ink}\""),
        );
    }
}

fn draw_axes(svg: &mut Svg, view: &View, lo: [f64; 2], hi: [f64; 2]) {
    let step = scale_bar_m(view.scale_px_per_m);
    let (x_lo, x_hi, y_lo, y_hi) = (lo[0], hi[0], lo[1], hi[1]);
    let mut x = (x_lo / step).ceil() * step;
    while x <= x_hi {
        let (px, py) = view.px(x, y_lo);
        svg.line((px, py), (px, py + 5.0), "stroke=\"#555\"");
        svg.text(
            (px, py + 18.0),
            &format!("{:.0}", x + 0.0),
            "font-size=\"11\" text-anchor=\"middle\" fill=\"#444\"",
        );
        x += step;
    }
    let mut y = (y_lo / step).ceil() * step;
    while y <= y_hi {
        let (px, py) = view.px(x_lo, y);
        svg.line((px - 5.0, py), (px, py), "stroke=\"#555\"");
        svg.text(
            (px - 8.0, py + 4.0),
            &format!("{:.0}", y + 0.0),
            "font-size=\"11\" text-anchor=\"end\" fill=\"#444\"",
        );
        y += step;
    }
    let (_, bottom) = view.px(x_lo, y_lo);
    svg.text(
        (view.left_px + view.len(x_hi - x_lo) / 2.0, bottom + 38.0),
        "x east (m)",
        "font-size=\"12\" text-anchor=\"middle\" fill=\"#444\"",
    );
    // Along the axis, left of the tick labels: above the plot it would run into a panel's title.
    let (left, top) = view.px(x_lo, y_hi);
    let (x, y) = (left - 42.0, top + view.len(y_hi - y_lo) / 2.0);
    svg.text(
        (x, y),
        "y north (m)",
        &format!(
            "font-size=\"12\" text-anchor=\"middle\" fill=\"#444\" transform=\"rotate(-90 {x:.1} {y:.1})\""
        ),
    );
}

/// Draws the legend column: teams, roof heights and the given marker explanations.
pub fn draw_legend(canvas: &mut MapCanvas, scenario: &Scenario, map: &Map, markers: &[(&str, &str)]) {
    let x = canvas.legend_left_px;
    let y = draw_team_legend(&mut canvas.svg, x, MARGIN_TOP_PX + 8.0, scenario);
    let y = draw_height_legend(&mut canvas.svg, x, y + 6.0, map);
    let svg = &mut canvas.svg;
    let mut y = y + 14.0;
    svg.text((x, y), "Symbols", "font-size=\"13\" font-weight=\"bold\"");
    y += 6.0;
    for (marker, label) in markers {
        svg.raw(&format!(
            "<g transform=\"translate({:.1},{:.1})\">{marker}</g>",
            x + 10.0,
            y + 10.0
        ));
        svg.text((x + 26.0, y + 14.0), label, "font-size=\"11\"");
        y += 22.0;
    }
    draw_scale_and_north(svg, &canvas.view, x, y + 12.0);
}

/// The teams, each with its colour, size and band, from `y` down; returns the next free `y`.
fn draw_team_legend(svg: &mut Svg, x: f64, mut y: f64, scenario: &Scenario) -> f64 {
    svg.text((x, y), "Teams", "font-size=\"13\" font-weight=\"bold\"");
    y += 20.0;
    for (t, team) in scenario.teams.iter().enumerate().take(LEGEND_TEAMS) {
        svg.rect(x, y - 11.0, 14.0, 14.0, &format!("fill=\"{}\"", team_colour(t)));
        let band = match team.band {
            AltitudeBand::BelowRoofLine => "below roofs",
            AltitudeBand::AboveRoofs => "above roofs",
        };
        svg.text(
            (x + 20.0, y),
            &format!("{} — {} vehicles", team.name, team.members.len()),
            "font-size=\"12\"",
        );
        svg.text(
            (x + 20.0, y + 15.0),
            &format!("{band}, {:.0}–{:.0} m", team.altitude_min_m, team.altitude_max_m),
            "font-size=\"11\" fill=\"#555\"",
        );
        y += 36.0;
    }
    if scenario.teams.len() > LEGEND_TEAMS {
        let rest = &scenario.teams[LEGEND_TEAMS..];
        let vehicles: usize = rest.iter().map(|t| t.members.len()).sum();
        svg.text(
            (x, y),
            &format!("… {} more teams, {vehicles} vehicles", rest.len()),
            "font-size=\"12\"",
        );
        y += 22.0;
    }
    y
}

/// The roof heights' greys, from `y` down; returns the next free `y`.
fn draw_height_legend(svg: &mut Svg, x: f64, mut y: f64, map: &Map) -> f64 {
    svg.text((x, y), "Roof height", "font-size=\"13\" font-weight=\"bold\"");
    y += 8.0;
    let tallest = map.tallest_roof_m();
    let mut heights: Vec<f64> = map.buildings.iter().map(|b| b.height_m).collect();
    heights.sort_by(f64::total_cmp);
    heights.dedup_by(|a, b| format!("{a:.0}") == format!("{b:.0}"));
    if heights.len() > LEGEND_HEIGHTS {
        // A ramp from the lowest to the tallest roof.
        let (low, high) = (heights[0], tallest);
        heights = (0..LEGEND_HEIGHTS)
            .map(|k| low + (high - low) * k as f64 / (LEGEND_HEIGHTS - 1) as f64)
            .collect();
    }
    for h in heights {
        svg.rect(
            x,
            y,
            22.0,
            12.0,
            &format!("fill=\"{}\" stroke=\"#3c3c3c\"", roof_fill(h, tallest)),
        );
        svg.text((x + 28.0, y + 10.5), &format!("{h:.0} m"), "font-size=\"11\"");
        y += 15.0;
    }
    y
}

/// A scale bar of a round length and a north arrow at `y`.
fn draw_scale_and_north(svg: &mut Svg, view: &View, x: f64, y: f64) {
    let bar_m = scale_bar_m(view.scale_px_per_m);
    let bar = view.len(bar_m);
    svg.line((x, y), (x + bar, y), "stroke=\"#222\" stroke-width=\"3\"");
    svg.text(
        (x + bar / 2.0, y + 15.0),
        &format!("{bar_m:.0} m"),
        "font-size=\"11\" text-anchor=\"middle\"",
    );
    let (nx, ny) = (x + bar + 40.0, y + 8.0);
    svg.polygon(
        &[(nx, ny - 26.0), (nx - 7.0, ny), (nx + 7.0, ny)],
        "fill=\"#222\"",
    );
    svg.text(
        (nx, ny + 14.0),
        "N",
        "font-size=\"12\" font-weight=\"bold\" text-anchor=\"middle\"",
    );
}

/// Pixel points of a reference path from time `from_s` on.
pub fn reference_points(view: &View, r: &ReferencePath, from_s: f64) -> Vec<(f64, f64)> {
    let first = ((from_s - r.start_time_s) / r.step_s).floor().max(0.0) as usize;
    r.positions_m
        .iter()
        .skip(first)
        .map(|p| view.px(p[0], p[1]))
        .collect()
}

/// Each vehicle's designated cell, tinted in its team colour.
pub fn draw_designated_cells(svg: &mut Svg, view: &View, scenario: &Scenario, plan: &MissionPlan) {
    let size = scenario.cells.size_m;
    for v in &plan.vehicles {
        let colour = team_colour(v.team);
        let Some(c) = scenario.cells.center_m(v.cell) else {
            continue;
        };
        let (x, y) = view.px(c[0] - size / 2.0, c[1] + size / 2.0);
        svg.rect(
            x + 1.5,
            y + 1.5,
            view.len(size) - 3.0,
            view.len(size) - 3.0,
            &format!("fill=\"{colour}\" fill-opacity=\"0.14\" stroke=\"{colour}\" stroke-width=\"2\""),
        );
    }
}

/// Each vehicle's designated point with its label `v<id>`.
pub fn draw_targets(svg: &mut Svg, view: &View, plan: &MissionPlan) {
    for v in &plan.vehicles {
        let colour = team_colour(v.team);
        let (cx, cy) = view.px(v.target_m[0], v.target_m[1]);
        svg.circle((cx, cy), 3.0, &format!("fill=\"{colour}\" stroke=\"#222\""));
        svg.text(
            (cx, cy - 6.0),
            &format!("v{}", v.id),
            &format!("font-size=\"12\" font-weight=\"bold\" text-anchor=\"middle\" fill=\"{colour}\" stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\""),
        );
    }
}

/// Each team's split point with its altitude and time.
pub fn draw_split_points(svg: &mut Svg, view: &View, scenario: &Scenario, plan: &MissionPlan) {
    for t in &plan.teams {
        let colour = team_colour(t.team);
        let split = scenario.teams[t.team].split_m;
        let (sx, sy) = view.px(split[0], split[1]);
        svg.polygon(
            &[(sx, sy - 7.0), (sx + 7.0, sy), (sx, sy + 7.0), (sx - 7.0, sy)],
            &format!("fill=\"{colour}\" stroke=\"#222\""),
        );
        svg.text(
            (sx, sy - 11.0),
            &format!("split {} {:.0} m, {:.1} s", t.name, split[2], t.split_time_s),
            "font-size=\"11\" text-anchor=\"middle\" stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\"",
        );
    }
}

/// Each vehicle's start position in its team colour, with its id.
pub fn draw_start_positions(svg: &mut Svg, view: &View, scenario: &Scenario) {
    for id in 0..scenario.vehicles.count {
        let start = scenario.start_state(id);
        let colour = scenario.team_of(id).map_or("#777", |(t, _)| team_colour(t));
        let (x, y) = view.px(start.position_m[0], start.position_m[1]);
        svg.circle((x, y), 4.5, &format!("fill=\"{colour}\" stroke=\"#222\""));
        svg.text(
            (x, y - 7.0),
            &id.to_string(),
            "font-size=\"10\" text-anchor=\"middle\"",
        );
    }
}

/// Marker for a start position.
pub const START_MARKER: &str = "<circle r=\"5\" fill=\"#777\" stroke=\"#222\"/>";
/// Marker for a team's split point.
pub const SPLIT_MARKER: &str = "<polygon points=\"0,-7 7,0 0,7 -7,0\" fill=\"#777\" stroke=\"#222\"/>";
/// Marker for a designated cell.
pub const CELL_MARKER: &str = "<rect x=\"-8\" y=\"-8\" width=\"16\" height=\"16\" fill=\"#7772\" stroke=\"#777\" stroke-width=\"2.5\"/>";

/// Team `t`'s split point and label; labels of teams splitting at one point are stacked.
fn draw_split(svg: &mut Svg, view: &View, scenario: &Scenario, t: usize) {
    let team = &scenario.teams[t];
    let (sx, sy) = view.px(team.split_m[0], team.split_m[1]);
    svg.polygon(
        &[(sx, sy - 8.0), (sx + 8.0, sy), (sx, sy + 8.0), (sx - 8.0, sy)],
        &format!("fill=\"{}\" stroke=\"#222\"", team_colour(t)),
    );
    let near = |o: &&TeamSpec| {
        let (ox, oy) = view.px(o.split_m[0], o.split_m[1]);
        (ox - sx).abs() < 60.0 && (oy - sy).abs() < 14.0
    };
    let below = scenario.teams[..t].iter().filter(near).count();
    svg.text(
        (sx, sy - 12.0 - 14.0 * below as f64),
        &format!("split {} ({:.0} m)", team.name, team.split_m[2]),
        "font-size=\"11\" text-anchor=\"middle\"",
    );
}

/// The scenario's top view as an SVG document.
pub fn scenario_svg(scenario: &Scenario) -> String {
    let map = Map::from_spec(&scenario.map);
    let title = format!(
        "{} — {}, {}, {} in {}",
        scenario.name,
        count(map.buildings.len(), "building"),
        count(scenario.cells.count() as usize, "cell"),
        count(scenario.vehicles.count as usize, "vehicle"),
        count(scenario.teams.len(), "team")
    );
    let mut canvas = map_canvas(scenario, &map, &title);
    let view = canvas.view;
    let svg = &mut canvas.svg;
    let size = scenario.cells.size_m;
    for (t, team) in scenario.teams.iter().enumerate() {
        let colour = team_colour(t);
        for (&id, &cell) in team.members.iter().zip(&team.cells) {
            let Some(c) = scenario.cells.center_m(cell) else {
                continue;
            };
            let (x, y) = view.px(c[0] - size / 2.0, c[1] + size / 2.0);
            svg.rect(
                x + 1.5,
                y + 1.5,
                view.len(size) - 3.0,
                view.len(size) - 3.0,
                &format!("fill=\"{colour}\" fill-opacity=\"0.18\" stroke=\"{colour}\" stroke-width=\"2.5\""),
            );
            let (cx, cy) = view.px(c[0], c[1]);
            // A white halo keeps the label readable over a roof and its height label.
            svg.text((cx, cy + 5.0), &format!("v{id}"), &format!("font-size=\"13\" font-weight=\"bold\" text-anchor=\"middle\" fill=\"{colour}\" stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\""));
        }
        draw_split(svg, &view, scenario, t);
    }
    for id in 0..scenario.vehicles.count {
        let start = scenario.start_state(id);
        let colour = scenario.team_of(id).map_or("#777", |(t, _)| team_colour(t));
        let (x, y) = view.px(start.position_m[0], start.position_m[1]);
        svg.circle((x, y), 5.5, &format!("fill=\"{colour}\" stroke=\"#222\""));
        svg.text(
            (x, y - 8.0),
            &id.to_string(),
            "font-size=\"10\" text-anchor=\"middle\"",
        );
    }
    let f = &scenario.vehicles.formation;
    let (fx, fy) = view.px(
        f.center_m[0],
        f.center_m[1] - f.spacing_m * f.columns as f64 / 2.0 - 6.0,
    );
    svg.text(
        (fx, fy + 10.0),
        &format!(
            "start: {}×{} at {:.0} m, {:.0} m/s",
            f.rows, f.columns, f.center_m[2], f.speed_mps
        ),
        "font-size=\"11\" text-anchor=\"middle\"",
    );
    draw_legend(
        &mut canvas,
        scenario,
        &map,
        &[
            (START_MARKER, "start position (id)"),
            (SPLIT_MARKER, "team split point"),
            (CELL_MARKER, "designated cell (vehicle)"),
        ],
    );
    canvas.svg.finish()
}
