//! The antipodal benchmark flown end to end (one process per vehicle over iceoryx2): sixteen
//! vehicles on a circle crossing through its centre. The replanner's penalties alone do not
//! get through without collisions; with the barrier constraints (docs/REPLANNER.md §7) the
//! replanner does, without the safety filter and with it.

use std::path::Path;
#[path = "common.rs"]
mod common;
use common::{OutDir, summary, swarm_run};

const ANTIPODAL_16: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/scenarios/antipodal_16.toml"
);

fn fly(out: &Path, extra: &[&str]) -> (Option<i32>, serde_json::Value) {
    let r = swarm_run(ANTIPODAL_16, out, extra);
    assert!(
        matches!(r.status.code(), Some(0 | 3)),
        "stderr: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    (r.status.code(), summary(out))
}

#[test]
fn sixteen_vehicles_crossing_through_one_point_collide_with_penalties_alone_and_not_with_barriers() {
    // The paper's replanner: penalties only, no filter.
    let penalties = OutDir::new("antipodal-penalties");
    let text = std::fs::read_to_string(ANTIPODAL_16).expect("scenario");
    std::fs::create_dir_all(&penalties.0).expect("the output directory");
    let scenario = penalties.0.join("antipodal_16_penalties.toml");
    let text = text.replacen("[replanner]", "[replanner]\nconstraints = \"penalties\"", 1);
    std::fs::write(&scenario, text).expect("write the scenario");
    let flown = penalties.0.join("run");
    let r = swarm_run(scenario.to_str().expect("utf-8"), &flown, &["--safety", "off"]);
    assert_eq!(r.status.code(), Some(3), "{}", String::from_utf8_lossy(&r.stderr));
    let s_pen = summary(&flown);
    let collisions = s_pen["vehicle_collisions"].as_u64().expect("count");
    assert!(
        collisions > 0,
        "penalties alone no longer collide: the comparison shows nothing"
    );
    // The replanner with its barriers, without the filter and with it.
    for (name, extra) in [
        ("antipodal-off", &["--safety", "off"][..]),
        ("antipodal-on", &[][..]),
    ] {
        let out = OutDir::new(name);
        let (code, s) = fly(&out.0, extra);
        assert_eq!(code, Some(0), "{name}: {s}");
        assert_eq!(s["arrived"], 16, "{name}");
        for key in ["vehicle_collisions", "building_collisions", "ground_collisions"] {
            assert_eq!(s[key], 0, "{name}: {key}");
        }
        assert!(
            s["min_separation_m"].as_f64().expect("separation") >= 2.0,
            "{name}"
        );
        if extra.is_empty() {
            // 16 vehicles, every tick of the flight: the rate's denominator.
            assert!(s["control_steps"].as_u64().expect("steps") >= 16 * 50);
            assert!(s["safety_interventions_per_1000_steps"].as_f64().is_some());
        } else {
            assert_eq!(s["safety_interventions"], 0);
        }
    }
}
