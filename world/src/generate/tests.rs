//! The generator's tests: every size validates, round-trips and plans; density and seeds.

use super::*;
use config::Map;
use std::path::Path;
use teams::team_name;

#[test]
fn generated_scenarios_of_4_to_256_agents_validate_round_trip_and_plan() {
    for agents in [4, 16, 64, 256] {
        let s = generate_scenario(agents, 7);
        let path = format!("generated_{agents}.toml");
        config::check_scenario(&s, Path::new(&path)).unwrap_or_else(|e| panic!("{agents} agents: {e}"));
        let text = scenario_toml(&s).expect("serialise");
        let parsed = config::parse_scenario(&text, Path::new(&path)).expect("parse back");
        assert_eq!(parsed, s, "{agents} agents: TOML round trip");
        let map = Map::from_spec(&s.map);
        let plan = crate::planner::plan_scenario(&s, &map);
        assert!(plan.is_ok(), "{agents} agents: {:?}", plan.err());
        let teams = s.teams.len() as u32;
        assert_eq!(teams, agents.div_ceil(6));
        assert!(s.teams.iter().all(|t| t.members.len() == t.cells.len()));
    }
}

#[test]
fn town_area_per_vehicle_stays_near_fort_benning() {
    for agents in [16, 64, 256] {
        let s = generate_scenario(agents, 1);
        let (lo, hi) = s.cells.extent_m();
        let per_vehicle = (hi[0] - lo[0]) * (hi[1] - lo[1]) / agents as f64;
        assert!(
            (2_500.0..4_000.0).contains(&per_vehicle),
            "{agents}: {per_vehicle} m²"
        );
    }
}

#[test]
fn same_seed_same_scenario_other_seed_other_town() {
    assert_eq!(generate_scenario(32, 3), generate_scenario(32, 3));
    assert_ne!(generate_scenario(32, 3).map, generate_scenario(32, 4).map);
}

#[test]
fn team_names_run_past_z() {
    assert_eq!(team_name(0), "A");
    assert_eq!(team_name(25), "Z");
    assert_eq!(team_name(26), "AA");
}
