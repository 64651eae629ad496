//! Unmapped obstacles end to end: `fort_benning_popup` flown with the cooperative map on and
//! off. Every obstacle is sensed, every blocked vehicle replanned, nothing collides, and no
//! vehicle ever senses an obstacle beyond its sensor's range.

use std::path::Path;

use config::scenario::ObstacleKind;
use nalgebra::Vector3;

#[path = "common.rs"]
mod common;
use common::{OutDir, flight_rows, summary, swarm_run};

const POPUP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../config/scenarios/fort_benning_popup.toml"
);

fn fly(out: &Path, extra: &[&str]) {
    let run = swarm_run(POPUP, out, extra);
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
}

/// One row of `events.csv`: time, kind, vehicle, other, value, detail.
type EventRow = (f64, String, u32, Option<u32>, Option<f64>, String);

/// Every event of a run.
fn events(out: &Path) -> Vec<EventRow> {
    let text = std::fs::read_to_string(out.join("events.csv")).expect("events.csv");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.splitn(6, ',').collect();
            (
                f[0].parse().expect("time"),
                f[1].to_string(),
                f[2].parse().expect("vehicle"),
                f[3].parse().ok(),
                f[4].parse().ok(),
                f[5].trim_matches('"').to_string(),
            )
        })
        .collect()
}

#[test]
fn popup_obstacles_are_sensed_avoided_and_shared_and_sharing_changes_the_run() {
    let scenario = config::load_scenario(Path::new(POPUP)).expect("scenario");
    let (shared, alone) = (OutDir::new("popup-shared"), OutDir::new("popup-alone"));
    fly(&shared.0, &[]);
    fly(&alone.0, &["--sharing", "off"]);

    for out in [&shared.0, &alone.0] {
        let s = summary(out);
        assert_eq!(s["arrived"], 16, "{s}");
        for key in ["vehicle_collisions", "building_collisions", "obstacle_collisions"] {
            assert_eq!(s[key], 0, "{key}: {s}");
        }
        assert!(s["min_threat_clearance_m"].as_f64().is_some_and(|c| c > 0.0));
        let ev = events(out);
        for (k, o) in scenario.obstacles.iter().enumerate() {
            let sensed = ev
                .iter()
                .filter(|e| e.1 == "detection" && e.3 == Some(k as u32))
                .count();
            assert!(sensed > 0, "{} never sensed", o.name);
            if o.kind != ObstacleKind::Moving {
                assert!(
                    ev.iter().any(|e| e.1 == "replan" && e.3 == Some(k as u32)),
                    "nobody replanned around {}",
                    o.name
                );
            }
        }
    }

    let (on, off) = (summary(&shared.0), summary(&alone.0));
    let (ev_on, ev_off) = (events(&shared.0), events(&alone.0));
    assert!(
        ev_on.iter().any(|e| e.1 == "shared"),
        "sharing on maps what is sensed"
    );
    assert!(
        !ev_off.iter().any(|e| e.1 == "shared"),
        "sharing off maps nothing"
    );
    // With sharing, a vehicle is replanned before it senses the obstacle itself, so its first
    // replan comes earlier than without.
    let first_replan = |ev: &[EventRow], v: u32| {
        ev.iter()
            .find(|e| e.1 == "replan" && e.2 == v && e.5.contains("around"))
            .map(|e| e.0)
    };
    let earlier = (0..16).any(|v| match (first_replan(&ev_on, v), first_replan(&ev_off, v)) {
        (Some(a), Some(b)) => a < b,
        (Some(_), None) => true,
        _ => false,
    });
    assert!(earlier, "sharing never got a vehicle replanned earlier");
    assert_ne!(on["mission_time_s"], off["mission_time_s"]);
}

#[test]
fn no_vehicle_ever_senses_an_obstacle_beyond_its_range() {
    let scenario = config::load_scenario(Path::new(POPUP)).expect("scenario");
    let out = OutDir::new("popup-range");
    fly(&out.0, &["--sharing", "off"]);
    let range_m = scenario.sensing.range_m;
    let rows = flight_rows(&out.0);
    let ev = events(&out.0);
    let tick_s = f64::from(scenario.clock.tick_ms) / 1000.0;
    for (k, o) in scenario.obstacles.iter().enumerate() {
        for v in 0..scenario.vehicles.count {
            // The closest this vehicle's true position ever came to the obstacle's true solid
            // (sensing at tick t uses the position logged at t − 1).
            let closest = rows
                .iter()
                .filter(|r| r.id == v)
                .filter_map(|r| {
                    o.at(r.time_s)
                        .map(|(solid, _)| solid.nearest_point(Vector3::from(r.p)).1)
                })
                .fold(f64::INFINITY, f64::min);
            let detections: Vec<_> = ev
                .iter()
                .filter(|e| e.1 == "detection" && e.2 == v && e.3 == Some(k as u32))
                .collect();
            for d in &detections {
                let at = d.4.expect("a detection has its range");
                assert!(at <= range_m, "{} sensed at {at} m", o.name);
            }
            if closest > range_m + 12.0 * tick_s {
                assert!(
                    detections.is_empty(),
                    "vehicle {v} sensed {} though never within {closest:.1} m",
                    o.name
                );
            }
        }
    }
    // The range is a real limit here: some vehicle stayed beyond it of some obstacle.
    assert!(ev.iter().filter(|e| e.1 == "detection").count() < 16 * scenario.obstacles.len());
}
