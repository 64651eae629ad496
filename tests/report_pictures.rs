//! Pictures for any map: for 1, 3, 8 and 43 teams, 4 to 256 vehicles, a 50 m yard, 5 km strips
//! east-west and north-south and an imported city, every text of every picture lies inside its
//! canvas (by its estimated extent) and the canvas stays a screen's size or a few, and no
//! picture of another scenario tells Fort Benning's story.

use std::collections::BTreeMap;

use config::plan::MissionPlan;
use config::{Map, Scenario};
use report::run::{FlightLog, Tick, separation_curve, separation_svg, snapshots, top_view_svg};
use report::svg::{BOLD_WIDEN, CHAR_WIDTH_EM};
use world::planner::plan_scenario;

/// A 50 m yard: one shed, four vehicles in one team.
const YARD: &str = r#"
name = "yard_50m"
[map]
min_m = [0.0, 0.0, 0.0]
max_m = [50.0, 50.0, 25.0]
[[map.buildings]]
name = "shed"
height_m = 6.0
center_m = [34.0, 25.0]
size_m = [6.0, 8.0]
[cells]
origin_m = [24.0, 10.0]
size_m = 10.0
columns = 2
rows = 3
[vehicles]
count = 4
radius_m = 1.0
cruise_speed_mps = 4.0
max_speed_mps = 6.0
max_climb_mps = 2.0
max_accel_mps2 = 3.0
[vehicles.formation]
center_m = [8.0, 25.0, 8.0]
columns = 2
rows = 2
spacing_m = 5.0
heading_deg = 0.0
speed_mps = 3.0
[[teams]]
name = "A"
band = "below_roof_line"
altitude_min_m = 3.0
altitude_max_m = 5.0
members = [0, 1, 2, 3]
cells = [1, 2, 5, 6]
split_m = [16.0, 25.0, 4.0]
[mission]
time_limit_s = 60.0
"#;

/// Every vehicle flies its reference exactly, sampled every half second.
fn flown_as_planned(plan: &MissionPlan) -> FlightLog {
    let end_s = plan.vehicles.iter().map(|v| v.duration_s).fold(0.0, f64::max);
    let ticks: Vec<Tick> = (0..=(end_s / 0.5).ceil() as usize)
        .map(|k| {
            let t = k as f64 * 0.5;
            Tick {
                time_s: t,
                positions: plan
                    .vehicles
                    .iter()
                    .map(|v| (v.id, v.reference.at(t).0))
                    .collect(),
            }
        })
        .collect();
    let mut tracks: BTreeMap<u32, Vec<(f64, [f64; 3])>> = BTreeMap::new();
    for tick in &ticks {
        for &(id, p) in &tick.positions {
            tracks.entry(id).or_default().push((tick.time_s, p));
        }
    }
    FlightLog {
        ticks,
        tracks,
        interventions: Vec::new(),
    }
}

/// (viewBox left, top, right, bottom) of a document.
fn view_box(svg: &str) -> [f64; 4] {
    let start = svg.find("viewBox=\"").expect("a viewBox") + 9;
    let v: Vec<f64> = svg[start..]
        .split('"')
        .next()
        .expect("closed")
        .split(' ')
        .map(|n| n.parse().expect("number"))
        .collect();
    [v[0], v[1], v[0] + v[2], v[1] + v[3]]
}

fn attr<'a>(element: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = element.find(&key)? + key.len();
    element[i..].split('"').next()
}

fn unescape(text: &str) -> String {
    text.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

/// Every `<text>` of the document: its estimated box and its content.
fn texts(svg: &str) -> Vec<([f64; 4], String)> {
    let mut out = Vec::new();
    for chunk in svg.split("<text").skip(1) {
        let (head, rest) = chunk.split_once('>').expect("a text element");
        let content = unescape(rest.split("</text>").next().expect("closed text"));
        let x: f64 = attr(head, "x").expect("x").parse().expect("x");
        let y: f64 = attr(head, "y").expect("y").parse().expect("y");
        let size: f64 = attr(head, "font-size").map_or(16.0, |s| s.parse().expect("size"));
        let bold = attr(head, "font-weight") == Some("bold");
        let w = content.chars().count() as f64 * size * CHAR_WIDTH_EM * if bold { BOLD_WIDEN } else { 1.0 };
        let rotated = head.contains("rotate(-90");
        let (w_x, w_y) = if rotated { (size, w) } else { (w, size) };
        let left = match attr(head, "text-anchor") {
            Some("middle") => x - w_x / 2.0,
            Some("end") => x - w_x,
            _ => x,
        };
        let top = if rotated { y - w_y / 2.0 } else { y - w_y };
        out.push(([left, top, left + w_x, top + w_y + 0.3 * size], content));
    }
    out
}

/// The largest canvas side (px) a picture may have: fitting its texts by growing without end
/// would be no fit.
const MAX_CANVAS_PX: f64 = 4_500.0;

fn assert_fits(name: &str, picture: &str, svg: &str, foreign: bool) {
    let [l, t, r, b] = view_box(svg);
    assert!(
        r - l <= MAX_CANVAS_PX && b - t <= MAX_CANVAS_PX,
        "{name} {picture}: a canvas of {:.0} × {:.0} px",
        r - l,
        b - t
    );
    let all = texts(svg);
    assert!(!all.is_empty(), "{name} {picture}: no text at all");
    for (e, content) in &all {
        assert!(
            e[0] >= l - 0.5 && e[1] >= t - 0.5 && e[2] <= r + 0.5 && e[3] <= b + 0.5,
            "{name} {picture}: '{content}' at {e:?} leaves the canvas {:?}",
            [l, t, r, b]
        );
        if foreign {
            for story in ["Benning", "formation splits into", "three teams", "the town"] {
                assert!(
                    !content.contains(story),
                    "{name} {picture}: '{content}' tells another map's story"
                );
            }
        }
    }
}

fn check_pictures(name: &str, scenario: &Scenario, foreign: bool) {
    config::check_scenario(scenario, std::path::Path::new(name)).expect("a valid scenario");
    let map = Map::from_spec(&scenario.map);
    let plan = world::mob::plan_file(plan_scenario(scenario, &map).expect("planned"), &map);
    let log = flown_as_planned(&plan.plan);
    assert_fits(
        name,
        "map.svg",
        &report::map_plot::scenario_svg(scenario),
        foreign,
    );
    assert_fits(
        name,
        "top_view.svg",
        &top_view_svg(scenario, &map, &plan, &log, &[]),
        foreign,
    );
    assert_fits(
        name,
        "snapshots.svg",
        &snapshots::snapshots_svg(scenario, &map, &plan, &log, &[]),
        foreign,
    );
    let curve = separation_curve(&log, scenario);
    assert_fits(
        name,
        "separation.svg",
        &separation_svg(&curve, scenario, &[]),
        foreign,
    );
}

#[test]
fn every_text_fits_its_canvas_on_any_map_and_swarm() {
    let yard = config::parse_scenario(YARD, std::path::Path::new("yard.toml")).expect("the yard parses");
    assert_eq!((yard.teams.len(), yard.vehicles.count), (1, 4));
    check_pictures("yard_50m", &yard, true);
    for (agents, teams) in [(16, 3), (48, 8), (256, 43)] {
        let s = world::generate::generate_scenario(agents, 1);
        assert_eq!(s.teams.len(), teams);
        check_pictures(&s.name.clone(), &s, true);
    }
    // A 5 km strip: the town at its west end, open country beyond.
    let mut strip = world::generate::generate_scenario(8, 2);
    strip.name = "strip_5km".into();
    strip.map.max_m[0] = strip.map.min_m[0] + 5_000.0;
    check_pictures("strip_5km", &strip, true);
    // And one 5 km long north-south.
    let mut tall = world::generate::generate_scenario(8, 3);
    tall.name = "strip_5km_north".into();
    tall.map.max_m[1] = tall.map.min_m[1] + 5_000.0;
    check_pictures("strip_5km_north", &tall, true);
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let berlin =
        config::load_scenario(&root.join("config/scenarios/berlin_potsdamer_platz.toml")).expect("Berlin");
    check_pictures("berlin", &berlin, true);
    let fort = config::load_scenario(&root.join("config/scenarios/fort_benning.toml")).expect("Fort Benning");
    check_pictures("fort_benning", &fort, false);
}
