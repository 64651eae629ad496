//! `swarm scenario plot`'s labels: teams that split at one point do not overprint.

use report::map_plot::scenario_svg;

/// The y of the text that reads exactly `label` in `svg`.
fn text_y(svg: &str, label: &str) -> f64 {
    let end = svg.find(&format!(">{label}</text>")).expect(label);
    let start = svg[..end].rfind("<text").expect("a text element");
    let y = &svg[start..end];
    let y = &y[y.find(" y=\"").expect("y") + 4..];
    y[..y.find('"').expect("quote")].parse().expect("a number")
}

#[test]
fn teams_splitting_at_one_point_stack_their_labels() {
    let file =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let mut scenario = config::load_scenario(&file).expect("scenario");
    scenario.teams[1].split_m = scenario.teams[0].split_m;
    let svg = scenario_svg(&scenario);
    let label = |t: &config::scenario::TeamSpec| format!("split {} ({:.0} m)", t.name, t.split_m[2]);
    let (a, b) = (
        text_y(&svg, &label(&scenario.teams[0])),
        text_y(&svg, &label(&scenario.teams[1])),
    );
    assert!((a - b).abs() >= 12.0, "labels at y {a} and {b} overprint");
}
