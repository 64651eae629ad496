//! Property: a leg planned from any clear point of the village to a team-A cell keeps
//! radius + margin from every building and stays in the band inside the town.

use std::path::PathBuf;

use config::Map;
use nalgebra::Vector3;
use proptest::prelude::*;
use world::planner::{LegRequest, Planner, PlannerSettings};

fn scenario_and_map() -> (config::Scenario, Map) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let scenario = config::load_scenario(&path).expect("scenario loads");
    let map = Map::from_spec(&scenario.map);
    (scenario, map)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(1),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn legs_from_random_clear_points_keep_radius_plus_margin_and_the_band(
        x in 0.0f64..200.0,
        y in 0.0f64..200.0,
        z in 3.0f64..5.0,
        cell_index in 0usize..6,
    ) {
        let (scenario, map) = scenario_and_map();
        let from = Vector3::new(x, y, z);
        // Only starts the planner promises to handle fully: 1.6 m clear of every building.
        prop_assume!(map.clearance(from, 1.6).is_none_or(|c| c.distance_m >= 1.6));
        let team = &scenario.teams[0];
        let cell = team.cells[cell_index];
        let mut planner = Planner::new(&scenario, &map, PlannerSettings::default());
        let leg = planner
            .plan_leg(&LegRequest {
                vehicle: team.members[0],
                cell,
                from_m: [x, y, z],
                velocity_mps: [0.0; 3],
                start_time_s: 0.0,
            })
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let r = &leg.reference;
        prop_assert_eq!(r.positions_m[0], [x, y, z]);
        prop_assert_eq!(*r.positions_m.last().unwrap(), leg.target_m);
        for w in r.positions_m.windows(2) {
            let (a, b) = (Vector3::from(w[0]), Vector3::from(w[1]));
            let n = ((b - a).norm() / 0.5).ceil().max(1.0) as usize;
            for k in 0..=n {
                let p = a + (b - a) * (k as f64 / n as f64);
                if let Some(c) = map.clearance(p, 2.0) {
                    prop_assert!(c.distance_m >= 1.5, "{:?} is {} m from a building", p, c.distance_m);
                }
                prop_assert!(p.z >= team.altitude_min_m - 1e-9 && p.z <= team.altitude_max_m + 1e-9);
            }
        }
    }
}
