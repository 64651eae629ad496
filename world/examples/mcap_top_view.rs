//! A top view drawn only from what `flight.mcap` holds (docs/VIEWING.md): the building roofs of
//! `/scene/map`, the vehicles' colours from `/scene/vehicles` and every pose of `/uav/<id>/pose`,
//! read back with the `mcap` crate. It proves the recording's content where no viewer can be
//! installed; it is not a viewer's screenshot.
//!
//! `cargo run --release -p world --example mcap_top_view -- RUN_DIR OUT.svg`

use std::collections::BTreeMap;
use std::fmt::Write;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(dir), Some(out)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: mcap_top_view RUN_DIR OUT.svg");
        std::process::exit(2);
    };
    let path = std::path::Path::new(dir).join("flight.mcap");
    let bytes = std::fs::read(&path).unwrap_or_else(|e| {
        eprintln!("{}: {e}", path.display());
        std::process::exit(2);
    });
    let mut roofs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut colours: BTreeMap<u32, String> = BTreeMap::new();
    let mut tracks: BTreeMap<u32, Vec<(f64, f64)>> = BTreeMap::new();
    let stream = mcap::MessageStream::new(&bytes).unwrap_or_else(|e| {
        eprintln!("{}: {e}", path.display());
        std::process::exit(2);
    });
    for m in stream.map_while(Result::ok) {
        let topic = m.channel.topic.as_str();
        let Ok(v) = serde_json::from_slice::<serde_json::Value>(&m.data) else {
            continue;
        };
        let xy = |p: &serde_json::Value| (p["x"].as_f64().unwrap_or(0.0), p["y"].as_f64().unwrap_or(0.0));
        if topic == "/scene/map" {
            for e in v["entities"].as_array().into_iter().flatten() {
                if e["id"].as_str().is_some_and(|id| id.starts_with("building/")) {
                    let outline = e["lines"][0]["points"]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .map(xy)
                        .collect();
                    roofs.push(outline);
                }
            }
        } else if topic == "/scene/vehicles" {
            for e in v["entities"].as_array().into_iter().flatten() {
                let id = e["id"]
                    .as_str()
                    .and_then(|s| s.strip_prefix("uav/"))
                    .and_then(|s| s.parse().ok());
                let c = &e["spheres"][0]["color"];
                let channel = |k: &str| (c[k].as_f64().unwrap_or(0.0) * 255.0).round() as u8;
                if let Some(id) = id {
                    colours.insert(
                        id,
                        format!("#{:02x}{:02x}{:02x}", channel("r"), channel("g"), channel("b")),
                    );
                }
            }
        } else if let Some(Ok(id)) = topic
            .strip_prefix("/uav/")
            .and_then(|t| t.strip_suffix("/pose"))
            .map(str::parse::<u32>)
        {
            tracks.entry(id).or_default().push(xy(&v["pose"]["position"]));
        }
    }
    let points = roofs.iter().flatten().chain(tracks.values().flatten());
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for &(x, y) in points {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let (w, h) = (900.0, 620.0);
    let scale = ((w - 40.0) / (hi.0 - lo.0)).min((h - 70.0) / (hi.1 - lo.1));
    let px = |(x, y): (f64, f64)| (20.0 + (x - lo.0) * scale, h - 20.0 - (y - lo.1) * scale);
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="{w}" height="{h}" fill="white"/>"#
    );
    let _ = write!(
        svg,
        r#"<text x="20" y="22" font-size="14">Read back from flight.mcap: {} building roofs (/scene/map), {} vehicles' poses (/uav/&lt;id&gt;/pose)</text>"#,
        roofs.len(),
        tracks.len()
    );
    for roof in &roofs {
        let pts: Vec<String> = roof
            .iter()
            .map(|&p| px(p))
            .map(|(x, y)| format!("{x:.1},{y:.1}"))
            .collect();
        let _ = write!(
            svg,
            r##"<polygon points="{}" fill="#c8c8cc" stroke="#444"/>"##,
            pts.join(" ")
        );
    }
    for (id, track) in &tracks {
        let colour = colours.get(id).map_or("#000000", String::as_str);
        // Every 10th pose (5 Hz) keeps the file light; the flight is smooth between them.
        let pts: Vec<String> = track
            .iter()
            .step_by(10)
            .map(|&p| px(p))
            .map(|(x, y)| format!("{x:.1},{y:.1}"))
            .collect();
        let _ = write!(
            svg,
            r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.2" stroke-opacity="0.85"/>"#,
            pts.join(" ")
        );
        if let Some(&last) = track.last() {
            let (x, y) = px(last);
            let _ = write!(
                svg,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="3" fill="{colour}"/><text x="{:.1}" y="{:.1}">{id}</text>"#,
                x + 4.0,
                y - 4.0
            );
        }
    }
    svg.push_str("</svg>\n");
    if let Err(e) = std::fs::write(out, svg) {
        eprintln!("{out}: {e}");
        std::process::exit(1);
    }
    println!(
        "{out}: {} roofs, {} tracks, {} poses",
        roofs.len(),
        tracks.len(),
        tracks.values().map(Vec::len).sum::<usize>()
    );
}
