//! The global planner on the Fort Benning scenario: clearance, bands, the 5 m alley, timing.

use std::path::PathBuf;

use config::{Map, ReferencePath, Scenario};
use nalgebra::Vector3;
use world::planner::{MissionPlan, PlannerSettings, plan_scenario};

fn fort_benning() -> (Scenario, Map) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let scenario = config::load_scenario(&path).expect("fort_benning.toml loads");
    let map = Map::from_spec(&scenario.map);
    (scenario, map)
}

fn planned() -> (Scenario, Map, MissionPlan) {
    let (scenario, map) = fort_benning();
    let plan = plan_scenario(&scenario, &map).expect("fort_benning plans");
    (scenario, map, plan)
}

/// Points along the reference's polyline at most 0.5 m apart, every sample included.
fn every_half_metre(path: &ReferencePath) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for w in path.positions_m.windows(2) {
        let (a, b) = (Vector3::from(w[0]), Vector3::from(w[1]));
        let n = ((b - a).norm() / 0.5).ceil().max(1.0) as usize;
        out.extend((0..n).map(|k| a + (b - a) * (k as f64 / n as f64)));
    }
    out.extend(path.positions_m.last().map(|&p| Vector3::from(p)));
    out
}

#[test]
fn every_planned_path_keeps_radius_plus_margin_from_every_building_at_half_metre_samples() {
    let (scenario, map, plan) = planned();
    let required = scenario.vehicles.radius_m + PlannerSettings::default().margin_m;
    assert_eq!(required, 1.5);
    let mut worst = f64::INFINITY;
    for v in &plan.vehicles {
        for p in every_half_metre(&v.reference) {
            if let Some(c) = map.clearance(p, 10.0) {
                assert!(
                    c.distance_m >= required,
                    "vehicle {} at {p:?} is {:.3} m from '{}'",
                    v.id,
                    c.distance_m,
                    map.buildings[c.building].name
                );
                worst = worst.min(c.distance_m);
            }
        }
        assert!(v.min_clearance_m >= required);
    }
    assert!(
        worst < 3.0,
        "some path flies a narrow passage (closest {worst} m)"
    );
}

#[test]
fn every_path_stays_inside_its_team_band_inside_the_town() {
    let (scenario, _map, plan) = planned();
    let (lo, hi) = scenario.cells.extent_m();
    let mut inside = 0;
    for v in &plan.vehicles {
        let team = &scenario.teams[v.team];
        for p in every_half_metre(&v.reference) {
            if p.x >= lo[0] && p.x <= hi[0] && p.y >= lo[1] && p.y <= hi[1] {
                inside += 1;
                assert!(
                    p.z >= team.altitude_min_m - 1e-9 && p.z <= team.altitude_max_m + 1e-9,
                    "vehicle {} of team {} at {p:?} leaves the band {}–{} m",
                    v.id,
                    team.name,
                    team.altitude_min_m,
                    team.altitude_max_m
                );
            }
        }
    }
    assert!(inside > 1000, "{inside} samples inside the town");
}

/// Routes are timed, not measured (world::planner): where a street is wide enough for the
/// reference to fly faster off its kerb, the route keeps off it.
#[test]
fn paths_keep_to_the_middle_of_the_streets_the_courtyard_legs_to_the_alley_centre() {
    let (_scenario, _map, plan) = planned();
    for v in &plan.vehicles {
        // The 5 m alley's centre line is 2.5 m from both walls; every street is wider.
        let courtyard = v.cell == 75 || v.cell == 86;
        let least = if courtyard { 2.5 - 0.05 } else { 3.0 };
        assert!(
            v.min_clearance_m >= least,
            "vehicle {} (cell {}) passes {:.2} m from a building",
            v.id,
            v.cell,
            v.min_clearance_m
        );
    }
}

#[test]
fn team_a_paths_to_courtyard_cells_75_and_86_pass_through_the_5m_alley() {
    let (scenario, _map, plan) = planned();
    for cell in [75, 86] {
        let v = plan
            .vehicles
            .iter()
            .find(|v| v.cell == cell)
            .expect("cell is designated");
        assert_eq!(scenario.teams[v.team].name, "A");
        let in_alley: Vec<Vector3<f64>> = every_half_metre(&v.reference)
            .into_iter()
            .filter(|p| p.y > 125.0 && p.y < 135.0 && p.x > 95.0 && p.x < 107.0)
            .collect();
        assert!(!in_alley.is_empty(), "vehicle {} never enters the alley", v.id);
        for p in &in_alley {
            assert!(
                p.x >= 98.5 + 1.5 && p.x <= 103.5 - 1.5,
                "vehicle {} at {p:?}",
                v.id
            );
            assert!(p.z < 8.0, "below the 8 m roofs of the south wing");
        }
        // The alley is the courtyard's only way in below the roofs.
        let end = v.reference.positions_m.last().copied().unwrap();
        assert!(end[0] > 86.0 && end[0] < 116.0 && end[1] > 135.0 && end[1] < 175.0);
        // Narrow passage: the reference slows to the narrow speed in the alley.
        let alley_speed = v
            .reference
            .positions_m
            .iter()
            .zip(&v.reference.velocities_mps)
            .filter(|(p, _)| p[1] > 126.0 && p[1] < 134.0 && p[0] > 95.0 && p[0] < 107.0)
            .map(|(_, v)| Vector3::from(*v).norm())
            .fold(0.0, f64::max);
        assert!(alley_speed <= 4.0 + 1e-6, "{alley_speed} m/s in the alley");
    }
}

#[test]
fn references_start_at_formation_speed_east_share_the_team_common_and_end_at_rest() {
    let (scenario, _map, plan) = planned();
    for team in &plan.teams {
        let (_, v0) = team.common.at(0.0);
        assert!(
            (v0[0] - scenario.vehicles.formation.speed_mps).abs() < 1e-6,
            "{v0:?}"
        );
        assert!(v0[1].abs() < 1e-6 && v0[2].abs() < 1e-6);
        let split = scenario.teams[team.team].split_m;
        let end = *team.common.positions_m.last().unwrap();
        assert!((Vector3::from(end) - Vector3::from(split)).norm() < 1e-9);
    }
    for v in &plan.vehicles {
        let team = &plan.teams[v.team];
        let r = &v.reference;
        assert_eq!(r.start_time_s, 0.0);
        assert_eq!(r.step_s, 0.1);
        // The common part is the same for every member, sample by sample.
        let k = (team.split_time_s / r.step_s).floor() as usize;
        assert_eq!(r.positions_m[..k], team.common.positions_m[..k]);
        // Continuous: no jump between samples beyond the top speed × step.
        let top = scenario.vehicles.max_speed_mps;
        for w in r.positions_m.windows(2) {
            assert!((Vector3::from(w[1]) - Vector3::from(w[0])).norm() <= top * r.step_s + 1e-9);
        }
        let max_dv = r
            .velocities_mps
            .windows(2)
            .map(|w| (Vector3::from(w[1]) - Vector3::from(w[0])).norm() / r.step_s)
            .fold(0.0, f64::max);
        assert!(
            max_dv < scenario.vehicles.max_accel_mps2,
            "vehicle {} Δv/Δt {max_dv}",
            v.id
        );
        let end = Vector3::from(*r.positions_m.last().unwrap());
        assert!((end - Vector3::from(v.target_m)).norm() < 1e-9);
        assert_eq!(*r.velocities_mps.last().unwrap(), [0.0; 3]);
    }
}

#[test]
fn planning_twice_gives_bit_identical_references() {
    let (scenario, map) = fort_benning();
    let a = plan_scenario(&scenario, &map).expect("plans");
    let b = plan_scenario(&scenario, &map).expect("plans");
    assert_eq!(a, b);
    assert_eq!(a.vehicles.len(), 16);
    assert_eq!(a.teams.len(), 3);
}
