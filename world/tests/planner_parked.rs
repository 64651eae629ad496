//! A vehicle stuck behind a team-mate parked in a 5 m alley is planned around the block, not
//! down the alley again (the hard towns' one non-arrival, docs/REPLANNER.md §6).

use std::path::{Path, PathBuf};

use config::Map;
use world::obstacles::parked_solid;
use world::planner::{LegRequest, plan_leg};

/// The four-vehicle scenario with its buildings replaced by two 10 m blocks along x, 40 m
/// long, with a 5 m alley between them at y = 50 (team A flies at 3–5 m, under the roofs).
fn alley() -> config::Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/scenarios/four_uavs.toml");
    let text = std::fs::read_to_string(&path).expect("scenario readable");
    let head = text
        .split("[[map.buildings]]")
        .next()
        .expect("text before the buildings");
    let rest = &text[text.find("[cells]").expect("cells table")..];
    let mut blocks = String::new();
    for (name, y) in [("south", 40.0), ("north", 60.0)] {
        blocks.push_str(&format!(
            "[[map.buildings]]\nname = \"{name}\"\nheight_m = 10.0\ncenter_m = [50.0, {y:.1}]\nsize_m = [40.0, 15.0]\n\n"
        ));
    }
    config::parse_scenario(&format!("{head}{blocks}{rest}"), Path::new("alley.toml"))
        .expect("the alley scenario is valid")
}

/// Closest approach of the plan's reference to `p` (m), sampled every 0.1 s.
fn closest_approach_m(plan: &world::planner::VehiclePlan, p: [f64; 3]) -> f64 {
    let steps = (plan.reference.end_time_s() / 0.1).ceil() as usize;
    (0..=steps)
        .map(|k| {
            let (q, _) = plan.reference.at(k as f64 * 0.1);
            ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_leg_through_an_alley_goes_around_the_block_when_a_team_mate_is_parked_in_it() {
    let s = alley();
    let request = LegRequest {
        vehicle: 0,
        cell: 14, // (90, 50): straight through the alley from its west mouth
        from_m: [25.0, 50.0, 4.0],
        velocity_mps: [0.0; 3],
        start_time_s: 10.0,
    };
    let parked_at = [50.0, 50.0, 4.0];
    let open = plan_leg(&s, &Map::from_spec(&s.map), &request).expect("a plan through the open alley");
    assert!(
        closest_approach_m(&open, parked_at) < 1.0,
        "with the alley free the leg goes down it"
    );
    let mut spec = s.map.clone();
    spec.buildings
        .push(parked_solid(2, parked_at, s.vehicles.radius_m));
    let around = plan_leg(&s, &Map::from_spec(&spec), &request).expect("a plan around the block");
    let gap = closest_approach_m(&around, parked_at);
    assert!(gap > 7.5, "the leg keeps out of the alley (closest {gap:.2} m)");
}
