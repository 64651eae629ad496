//! The antipodal benchmark flown end to end (one process per vehicle over iceoryx2): sixteen
//! vehicles on a circle crossing through its centre, which the replanner's penalties alone do
//! not get through without collisions and the safety filter does.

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
fn sixteen_vehicles_crossing_through_one_point_collide_without_the_safety_filter_and_not_with_it() {
    let off = OutDir::new("antipodal-off");
    let (code_off, s_off) = fly(&off.0, &["--safety", "off"]);
    assert_eq!(s_off["safety_interventions"], 0);
    let collisions = s_off["vehicle_collisions"].as_u64().expect("count");
    assert!(
        collisions > 0 && code_off == Some(3),
        "the crossing no longer needs the filter ({collisions} collisions): the test shows nothing"
    );
    let on = OutDir::new("antipodal-on");
    let (code_on, s_on) = fly(&on.0, &[]);
    assert_eq!(code_on, Some(0), "{s_on}");
    assert_eq!(s_on["arrived"], 16);
    for key in ["vehicle_collisions", "building_collisions", "ground_collisions"] {
        assert_eq!(s_on[key], 0, "{key}");
    }
    assert!(s_on["min_separation_m"].as_f64().expect("separation") >= 2.0);
    assert!(s_on["safety_interventions"].as_u64().expect("count") > 0);
}
