//! The mob on the top view: the corridor mouths of the planned references (from `plan.json`), and where each
//! push-away, entry-order inversion and stop-and-go of `events.csv` happened.

use config::events::EventKind;
use config::plan::Mouth;

use super::log::{EventRow, FlightLog};
use crate::svg::{Svg, View};

/// Colour of the mob's marks.
pub const MOB_COLOUR: &str = "#8e44ad";

/// What a mark shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MobMarkKind {
    /// A corridor mouth on the planned references.
    Mouth,
    /// A vehicle pushed away from a mouth.
    Pushed,
    /// A vehicle entering a mouth before one planned to enter first.
    Inversion,
    /// A vehicle stopping before it arrived.
    StopAndGo,
}

/// One mark: what, where (m) and its label.
#[derive(Debug, Clone, PartialEq)]
pub struct MobMark {
    /// What it shows.
    pub kind: MobMarkKind,
    /// Where (m).
    pub at_m: [f64; 2],
    /// Vehicle ids, or empty.
    pub label: String,
    /// When it happened (s); none for a mouth.
    pub time_s: Option<f64>,
}

/// Legend entries of the marks: marker SVG and meaning.
pub const MOB_LEGEND: [(&str, &str); 4] = [
    (
        "<path d=\"M -5 -5 L 5 -5 M -5 5 L 5 5\" stroke=\"#8e44ad\" stroke-width=\"2\"/>",
        "corridor mouth (planned)",
    ),
    (
        "<path d=\"M 0 -6 L 5 4 L -5 4 Z\" fill=\"#8e44ad\" fill-opacity=\"0.6\"/>",
        "pushed away from a mouth",
    ),
    (
        "<circle r=\"5\" fill=\"none\" stroke=\"#8e44ad\" stroke-width=\"2\"/>",
        "entered before its turn (overtaken id)",
    ),
    (
        "<rect x=\"-4\" y=\"-4\" width=\"8\" height=\"8\" fill=\"none\" stroke=\"#8e44ad\" stroke-width=\"1.5\"/>",
        "stop-and-go",
    ),
];

/// The marks of one run.
pub fn mob_marks(mouths: &[Mouth], log: &FlightLog, events: &[EventRow]) -> Vec<MobMark> {
    let mut marks: Vec<MobMark> = mouths
        .iter()
        .map(|m| MobMark {
            kind: MobMarkKind::Mouth,
            at_m: [m.at_m[0], m.at_m[1]],
            label: String::new(),
            time_s: None,
        })
        .collect();
    for e in events {
        let kind = match e.kind.as_str() {
            k if k == EventKind::Pushed.as_str() => MobMarkKind::Pushed,
            k if k == EventKind::Inversion.as_str() => MobMarkKind::Inversion,
            k if k == EventKind::StopAndGo.as_str() => MobMarkKind::StopAndGo,
            _ => continue,
        };
        let tick = log.ticks.get(log.tick_at_or_after(e.time_s));
        let Some(p) = tick.and_then(|t| t.position(e.vehicle)) else {
            continue;
        };
        let label = match (kind, e.other) {
            (MobMarkKind::Inversion, Some(other)) => format!("{} before {other}", e.vehicle),
            _ => e.vehicle.to_string(),
        };
        marks.push(MobMark {
            kind,
            at_m: [p[0], p[1]],
            label,
            time_s: Some(e.time_s),
        });
    }
    marks
}

/// Draws `marks` on a panel.
pub fn draw_mob_marks<'m>(svg: &mut Svg, view: &View, marks: impl IntoIterator<Item = &'m MobMark>) {
    let halo = "stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\"";
    for m in marks {
        let (x, y) = view.px(m.at_m[0], m.at_m[1]);
        let shape = match m.kind {
            MobMarkKind::Mouth => MOB_LEGEND[0].0,
            MobMarkKind::Pushed => MOB_LEGEND[1].0,
            MobMarkKind::Inversion => MOB_LEGEND[2].0,
            MobMarkKind::StopAndGo => MOB_LEGEND[3].0,
        };
        svg.raw(&format!(
            "<g class=\"mob-marker\" transform=\"translate({x:.1},{y:.1})\">{shape}</g>"
        ));
        if !m.label.is_empty() {
            svg.text(
                (x + 7.0, y + 12.0),
                &m.label,
                &format!("font-size=\"10\" fill=\"{MOB_COLOUR}\" {halo}"),
            );
        }
    }
}
