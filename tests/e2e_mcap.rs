//! `flight.mcap` of the default mission, read back with an MCAP reader (the `mcap` crate) as a
//! viewer would: known schemas on every channel, one pose per vehicle per logged tick at the
//! flight log's times, monotonic simulated time, the scenario's buildings in the scene, the
//! referee's events one for one, and the scenario and summary attached.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use common::{OutDir, swarm_run};

const DEFAULT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../config/scenarios/fort_benning.toml"
);

/// Schema names a viewer knows: Foxglove's well-known ones and our plotted sample.
const KNOWN: [&str; 7] = [
    "foxglove.SceneUpdate",
    "foxglove.FrameTransforms",
    "foxglove.PoseInFrame",
    "foxglove.Log",
    "urban_swarm.VehicleSample",
    "urban_swarm.Solve",
    "urban_swarm.Separation",
];

/// (topic, log time in ns, JSON) of every message, in file order.
fn messages(bytes: &[u8]) -> Vec<(String, u64, serde_json::Value)> {
    mcap::MessageStream::new(bytes)
        .expect("an MCAP file")
        .map(|m| {
            let m = m.expect("a whole message");
            let schema = m.channel.schema.as_ref().expect("every channel has a schema");
            assert!(
                KNOWN.contains(&schema.name.as_str()),
                "unknown schema {}",
                schema.name
            );
            assert_eq!(schema.encoding, "jsonschema");
            assert_eq!(m.channel.message_encoding, "json");
            let json = serde_json::from_slice(&m.data).expect("a JSON message");
            (m.channel.topic.clone(), m.log_time, json)
        })
        .collect()
}

/// The attachments' names and bytes.
fn attachments(bytes: &[u8]) -> BTreeMap<String, Vec<u8>> {
    let mut found = BTreeMap::new();
    for record in mcap::read::LinearReader::new(bytes).expect("an MCAP file") {
        if let mcap::records::Record::Attachment { header, data, .. } = record.expect("a record") {
            found.insert(header.name.clone(), data.into_owned());
        }
    }
    found
}

fn summary_of(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).expect("summary.json")).expect("JSON")
}

/// Foxglove's own packages read `path` (tests/foxglove/check.mjs): every channel's schema is
/// the published one and parses as Foxglove Studio parses it, and all `messages` validate.
fn conforms_to_foxglove(path: &Path, messages: usize) {
    let check = common::foxglove_check(&["mcap", path.to_str().expect("a UTF-8 path")]);
    assert_eq!(check["exit"], 0, "{check}");
    assert_eq!(check["failures"], 0, "{check}");
    assert_eq!(check["runs"][0]["messages"], messages, "{check}");
    // The checker rejects what Foxglove rejects, so its passing says something.
    let selftest = common::foxglove_check(&["selftest"]);
    assert_eq!(selftest["exit"], 0, "{selftest}");
}

fn nanoseconds(text: &str) -> u64 {
    (text.parse::<f64>().expect("a time") * 1e9).round() as u64
}

#[test]
fn the_default_missions_recording_reads_back_with_the_flight_log_and_the_events() {
    let out = OutDir::new("mcap");
    let r = swarm_run(DEFAULT, &out.0, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let bytes = std::fs::read(out.0.join("flight.mcap")).expect("flight.mcap");
    let all = messages(&bytes);

    // One pose per vehicle per row of flight.csv, at the row's time, in order.
    let flight = std::fs::read_to_string(out.0.join("flight.csv")).expect("flight.csv");
    let mut rows: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    let mut ticks = BTreeSet::new();
    for line in flight.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        rows.entry(f[1].to_string()).or_default().push(nanoseconds(f[0]));
        ticks.insert(nanoseconds(f[0]));
    }
    assert_eq!(rows.len(), 16);
    for (id, times) in &rows {
        let topic = format!("/uav/{id}/pose");
        let poses: Vec<u64> = all.iter().filter(|m| m.0 == topic).map(|m| m.1).collect();
        assert_eq!(&poses, times, "{topic} against flight.csv");
        // The state for plots every fifth tick (10 Hz).
        let every_fifth = times
            .iter()
            .filter(|&&t| (t / 20_000_000).is_multiple_of(5))
            .count();
        let states = all.iter().filter(|m| m.0 == format!("/uav/{id}/state")).count();
        assert_eq!(states, every_fifth);
        // Every solve: its predicted trajectory (a scene entity of the vehicle's) and figures.
        let solves: Vec<&serde_json::Value> = all
            .iter()
            .filter(|m| m.0 == format!("/uav/{id}/solve"))
            .map(|m| &m.2)
            .collect();
        let predictions = all
            .iter()
            .filter(|m| m.0 == "/scene/predictions")
            .filter(|m| m.2["entities"][0]["id"] == format!("prediction/{id}"))
            .count();
        assert!(solves.len() > 100, "vehicle {id}: {} solves", solves.len());
        assert_eq!(predictions, solves.len());
        assert!(
            solves
                .iter()
                .all(|s| s["solve_time_ms"].as_f64().is_some_and(|t| t > 0.0))
        );
    }
    let tf: Vec<&(String, u64, serde_json::Value)> = all.iter().filter(|m| m.0 == "/tf").collect();
    assert_eq!(tf.len(), ticks.len(), "one transform message per logged tick");
    assert!(
        tf.windows(2).all(|w| w[0].1 < w[1].1),
        "/tf in increasing simulated time"
    );
    let mut last: BTreeMap<&str, u64> = BTreeMap::new();
    for (topic, t, _) in &all {
        let before = last.insert(topic, *t).unwrap_or(0);
        assert!(before <= *t, "{topic}: {t} ns after {before} ns");
    }
    // The smallest separation of each tick, never below the referee's smallest of the run.
    let smallest = summary_of(&out.0)["min_separation_m"]
        .as_f64()
        .expect("min separation");
    let separations: Vec<f64> = all
        .iter()
        .filter(|m| m.0 == "/referee/separation")
        .map(|m| m.2["min_separation_m"].as_f64().expect("a number"))
        .collect();
    assert_eq!(separations.len(), ticks.len());
    let least = separations.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        (least - smallest).abs() < 1e-3,
        "{least} against the summary's {smallest}"
    );
    let first = &tf[0].2["transforms"];
    assert_eq!(first.as_array().map(Vec::len), Some(16));

    // The scene: one entity per building of the scenario, as tall as the building.
    let scenario = config::load_scenario(Path::new(DEFAULT)).expect("scenario");
    let map = config::Map::from_spec(&scenario.map);
    let scene = &all.iter().find(|m| m.0 == "/scene/map").expect("the map scene").2;
    let buildings: Vec<&serde_json::Value> = scene["entities"]
        .as_array()
        .expect("entities")
        .iter()
        .filter(|e| e["id"].as_str().is_some_and(|id| id.starts_with("building/")))
        .collect();
    assert_eq!(buildings.len(), map.buildings.len());
    for (e, b) in buildings.iter().zip(&map.buildings) {
        assert!(e["id"].as_str().is_some_and(|id| id.ends_with(&b.name)));
        let top = e["triangles"][0]["points"]
            .as_array()
            .expect("walls")
            .iter()
            .filter_map(|p| p["z"].as_f64())
            .fold(0.0, f64::max);
        assert!(
            (top - b.height_m).abs() < 1e-3,
            "{}: {top} m against {} m",
            b.name,
            b.height_m
        );
    }
    let bodies = &all
        .iter()
        .find(|m| m.0 == "/scene/vehicles")
        .expect("the bodies")
        .2;
    assert_eq!(bodies["entities"].as_array().map(Vec::len), Some(16));

    // The events, one for one with events.csv.
    let events = std::fs::read_to_string(out.0.join("events.csv")).expect("events.csv");
    let kinds: Vec<(u64, String)> = events
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.splitn(3, ',').collect();
            (nanoseconds(f[0]), f[1].to_string())
        })
        .collect();
    let logged: Vec<(u64, String)> = all
        .iter()
        .filter(|m| m.0 == "/events")
        .map(|m| (m.1, m.2["name"].as_str().expect("a name").to_string()))
        .collect();
    assert!(!kinds.is_empty());
    assert_eq!(logged, kinds);

    let attached = attachments(&bytes);
    let summary: serde_json::Value = serde_json::from_slice(&attached["summary.json"]).expect("summary");
    let on_disk: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.0.join("summary.json")).expect("summary.json"))
            .expect("json");
    assert_eq!(summary, on_disk);
    let toml = String::from_utf8(attached["scenario.toml"].clone()).expect("utf-8");
    assert!(toml.contains("[replanner]"), "the effective scenario is attached");
    conforms_to_foxglove(&out.0.join("flight.mcap"), all.len());
}

#[test]
fn no_mcap_writes_none() {
    let out = OutDir::new("nomcap");
    let r = swarm_run(common::FOUR, &out.0, &["--no-mcap"]);
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(out.0.join("flight.csv").exists());
    assert!(!out.0.join("flight.mcap").exists());
}

#[test]
fn the_pop_up_threats_are_in_the_scene_while_they_exist() {
    let popup = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../config/scenarios/fort_benning_popup.toml"
    );
    let out = OutDir::new("mcap-popup");
    let r = swarm_run(popup, &out.0, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let bytes = std::fs::read(out.0.join("flight.mcap")).expect("flight.mcap");
    let scenario = config::load_scenario(Path::new(popup)).expect("scenario");
    let mut seen = BTreeSet::new();
    let all = messages(&bytes);
    conforms_to_foxglove(&out.0.join("flight.mcap"), all.len());
    for (topic, _, v) in all {
        if topic == "/scene/obstacles" {
            for e in v["entities"].as_array().expect("entities") {
                seen.insert(e["id"].as_str().expect("id").to_string());
            }
        }
    }
    assert!(!scenario.obstacles.is_empty());
    for (k, o) in scenario.obstacles.iter().enumerate() {
        assert!(
            seen.contains(&format!("obstacle/{k}/{}", o.name)),
            "{} not in {seen:?}",
            o.name
        );
    }
}
