//! A goal walled in by buildings ends the search with a clear error, within the budget.

use std::path::{Path, PathBuf};

use config::Map;
use world::planner::{LegRequest, PlanError, Planner, PlannerSettings, plan_scenario};

/// Fort Benning plus four 12 m walls around cell 6 (x 100–120, y 0–20), team C's vehicle 15.
fn walled_in_cell_6() -> config::Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let mut text = std::fs::read_to_string(path).expect("scenario readable");
    for (name, centre, size) in [
        ("ring_west", [103.0, 10.0], [2.0, 16.0]),
        ("ring_east", [117.0, 10.0], [2.0, 16.0]),
        ("ring_south", [110.0, 3.0], [12.0, 2.0]),
        ("ring_north", [110.0, 17.0], [12.0, 2.0]),
    ] {
        text.push_str(&format!(
            "\n[[map.buildings]]\nname = \"{name}\"\nheight_m = 12.0\ncenter_m = {centre:?}\nsize_m = {size:?}\n"
        ));
    }
    config::parse_scenario(&text, Path::new("walled_in.toml")).expect("the walled-in scenario is valid")
}

#[test]
fn walled_in_cell_is_unreachable_naming_vehicle_and_cell_within_the_node_budget() {
    let scenario = walled_in_cell_6();
    let map = Map::from_spec(&scenario.map);
    let err = plan_scenario(&scenario, &map).expect_err("cell 6 is walled in");
    match &err {
        PlanError::Unreachable {
            vehicle,
            cell,
            expanded_nodes,
            ..
        } => {
            assert_eq!((*vehicle, *cell), (15, 6));
            // The pocket inside the walls at 4–6 m: 10 × 10 × 3 nodes 1.7 m clear of them.
            assert!(
                *expanded_nodes > 0 && *expanded_nodes <= 300,
                "{expanded_nodes} nodes"
            );
            assert!(*expanded_nodes < PlannerSettings::default().node_budget);
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
    let text = err.to_string();
    assert!(text.starts_with("vehicle 15 cannot reach cell 6"), "{text}");
    assert!(text.contains("walled in"), "{text}");
}

#[test]
fn search_that_runs_out_of_budget_says_so_naming_vehicle_and_cell() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let scenario = config::load_scenario(&path).expect("scenario loads");
    let map = Map::from_spec(&scenario.map);
    let settings = PlannerSettings {
        node_budget: 50,
        ..PlannerSettings::default()
    };
    let mut planner = Planner::new(&scenario, &map, settings);
    let err = planner
        .plan_leg(&LegRequest {
            vehicle: 0,
            cell: 75,
            from_m: [-25.0, 130.0, 4.0],
            velocity_mps: [10.0, 0.0, 0.0],
            start_time_s: 17.0,
        })
        .expect_err("50 nodes cannot reach the courtyard");
    assert_eq!(
        err,
        PlanError::BudgetExhausted {
            vehicle: 0,
            cell: 75,
            budget_nodes: 50
        }
    );
}

#[test]
fn leg_from_an_arbitrary_position_starts_there_at_the_given_time_and_ends_at_the_cell() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let scenario = config::load_scenario(&path).expect("scenario loads");
    let map = Map::from_spec(&scenario.map);
    let mut planner = Planner::new(&scenario, &map, PlannerSettings::default());
    // Vehicle 4 (team A) on the main street takes over cell 75 in the courtyard.
    let leg = planner
        .plan_leg(&LegRequest {
            vehicle: 4,
            cell: 75,
            from_m: [60.0, 100.0, 4.0],
            velocity_mps: [5.0, 0.0, 0.0],
            start_time_s: 30.0,
        })
        .expect("the courtyard is reachable");
    assert_eq!(leg.reference.start_time_s, 30.0);
    assert_eq!(leg.reference.positions_m[0], [60.0, 100.0, 4.0]);
    assert_eq!(*leg.reference.positions_m.last().unwrap(), [90.0, 150.0, 4.0]);
    // It starts moving at no more than its current speed (its component along the path).
    let v0 = nalgebra::Vector3::from(leg.reference.velocities_mps[0]).norm();
    assert!(v0 > 0.5 && v0 <= 5.0 + 1e-9, "start speed {v0}");
    assert!(leg.min_clearance_m >= 1.5);
    assert!(leg.expanded_nodes > 0);
}
