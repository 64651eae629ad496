//! The flight recorder writes parseable flight.csv, events.csv and summary.json.

use std::path::PathBuf;

use config::wire::TelemetrySample;
use config::{Map, Scenario};
use world::events::{Event, EventKind};
use world::recorder::{EVENTS_HEADER, FLIGHT_HEADER, FLUSH_EVERY_ROWS, FlightRecorder, RunSummary};
use world::referee::{Referee, RefereeSettings};

fn fort_benning() -> (Scenario, Map) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let s = config::load_scenario(&path).expect("scenario loads");
    let map = Map::from_spec(&s.map);
    (s, map)
}

fn scratch_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("world-recorder-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn telemetry(id: u32, k: u64) -> TelemetrySample {
    let t = k as f64 * 0.02;
    TelemetrySample {
        tick: k,
        time_s: t,
        position_m: [-150.0 + 10.0 * t, 40.0 + id as f64 * 10.0, 12.0],
        velocity_mps: [10.0, 0.0, 0.0],
        attitude_rad: [0.0, -0.05, 0.0],
        reference_m: [-150.0 + 10.0 * t, 40.0 + id as f64 * 10.0, 12.0],
        id,
        mode: if k == 0 { 0 } else { 1 },
        safety: 0,
        reserved: 0,
    }
}

#[test]
fn flight_csv_has_one_parseable_row_per_agent_per_sample_and_is_flushed_as_it_goes() {
    let dir = scratch_dir("flight");
    let mut recorder = FlightRecorder::create(&dir).expect("directory is writable");
    let rows = FLUSH_EVERY_ROWS as u64 + 10;
    for k in 0..rows / 2 {
        for id in 0..2 {
            recorder.record_sample(&telemetry(id, k)).expect("write");
        }
    }
    // Before the end, everything but the last partial buffer is already on disk.
    let early = std::fs::read_to_string(dir.join("flight.csv")).expect("readable");
    assert_eq!(early.lines().count(), 1 + FLUSH_EVERY_ROWS);
    recorder.flush().expect("flush");
    let text = std::fs::read_to_string(dir.join("flight.csv")).expect("readable");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(FLIGHT_HEADER));
    let body: Vec<&str> = lines.collect();
    assert_eq!(body.len() as u64, rows);
    assert_eq!(
        body[0],
        "0.0000,0,-150.0000,40.0000,12.0000,10.0000,0.0000,0.0000,0.0000,-0.0500,0.0000,-150.0000,40.0000,12.0000,cruise,0"
    );
    for line in &body {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), 16);
        for f in &fields[..14] {
            f.parse::<f64>().expect("numeric field");
        }
        assert!(fields[14] == "cruise" || fields[14] == "arrived");
    }
    assert_eq!(recorder.rows(), (rows, 0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn events_csv_quotes_details_and_summary_json_has_every_key() {
    let (s, map) = fort_benning();
    let dir = scratch_dir("events");
    let mut recorder = FlightRecorder::create(&dir).expect("directory is writable");
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    let (a, b) = ([-150.0, 50.0, 10.0], [-150.0, 51.0, 10.0]);
    let mut pa = telemetry(0, 1);
    pa.position_m = a;
    let mut pb = telemetry(1, 1);
    pb.position_m = b;
    referee.observe_tick(&[pa, pb]);
    for e in referee.new_events().to_vec() {
        recorder.record_event(&e).expect("write");
    }
    recorder
        .record_event(&Event {
            time_s: 2.5,
            kind: EventKind::Kill,
            vehicle: 7,
            other: None,
            value_m: None,
            detail: "schedule, \"t=2.5\"".into(),
        })
        .expect("write");
    let mut summary = RunSummary::new(&s, &referee.summary(), 0);
    summary.wall_s = 1.25;
    let path = recorder.finish(&summary).expect("summary written");
    let events = std::fs::read_to_string(dir.join("events.csv")).expect("readable");
    let lines: Vec<&str> = events.lines().collect();
    assert_eq!(lines[0], EVENTS_HEADER);
    assert_eq!(lines[1], "0.0200,vehicle_collision,0,1,1.0000,");
    assert_eq!(lines[2], "0.0200,conflict,0,1,1.0000,");
    assert_eq!(lines[3], "2.5000,kill,7,,,\"schedule, \"\"t=2.5\"\"\"");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("readable")).expect("valid JSON");
    // The writer's keys are the contract's, no more and no fewer: the sweep reads them by
    // that list.
    fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(map) => {
                for (k, x) in map {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}_{k}")
                    };
                    flatten(&key, x, out);
                }
            }
            _ => out.push(prefix.to_string()),
        }
    }
    let mut keys = Vec::new();
    flatten("", &json, &mut keys);
    keys.sort();
    let mut contract = config::summary::SUMMARY_KEYS.to_vec();
    contract.sort_unstable();
    assert_eq!(keys, contract);
    assert_eq!(json["scenario"], "fort_benning");
    assert_eq!(json["clock"], "lockstep");
    assert_eq!(json["vehicle_collisions"], 1);
    assert_eq!(json["min_separation_m"], 1.0);
    assert_eq!(json["min_building_clearance_m"], serde_json::Value::Null);
    assert_eq!(json["mpc_solve_ms"]["p99"], 0.0);
    assert_eq!(json["messages"]["out_of_range"], 0);
    assert_eq!(json["messages"]["lost"], 0);
    assert_eq!(json["wall_s"], 1.25);
    assert!(!dir.join("summary.json.tmp").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
