//! Scenario generator for scaling studies: an urban grid of box buildings and streets whose
//! area grows with the swarm, so the vehicle density stays that of Fort Benning.
//!
//! Layout, all from `agents` and `seed`:
//! - the town is `blocks × blocks` blocks of 40 m: a street 20 m wide along each block's west
//!   and south side, and a 20 m square building (6–12 m tall, one block in ten left empty as a
//!   square) in the rest; `blocks = ⌈1.25 √N⌉`, about 2 500 m² of town per vehicle as Fort
//!   Benning's 200 m square holds sixteen;
//! - 20 m cells, two per block and axis: a cell whose column or row is even has its centre on a
//!   street's centre line;
//! - the vehicles start west of the town, flying east in a formation of ⌈√N⌉ columns 10 m apart
//!   (15 m beyond sixteen vehicles, so that the number of neighbours in radio range stays that
//!   of Fort Benning's 4 × 4 block);
//! - teams of about six consecutive ids, alternately below the roof line (designated street
//!   cells) and above the roofs (any cell); each team owns one rectangle of a grid of regions
//!   over the town, its members' cells are drawn from it, and its split point lies 25 m west of
//!   the town on one of the region's east-west streets (teams of one region row take different
//!   streets where the region has several).

use config::Scenario;
use config::scenario::{
    AltitudeBand, BuildingSpec, CellGrid, ClockMode, ClockSpec, FormationSpec, MapSpec, MissionSpec,
    NeighbourPrediction, PenaltyGate, RadioSpec, ReplannerSpec, SolverKind, TeamSpec, VehicleSpec,
};

/// Side of one block: street plus building (m).
const BLOCK_M: f64 = 40.0;
/// Width of the street along a block's west and south sides (m).
const STREET_M: f64 = 20.0;
/// Side of a numbered cell (m); two cells per block and axis.
const CELL_M: f64 = 20.0;
/// Distance between neighbouring vehicles of a start formation of at most sixteen (m), as in
/// Fort Benning.
const FORMATION_SPACING_M: f64 = 10.0;
/// Distance between neighbouring vehicles of a larger start formation (m): a vehicle inside a
/// 15 m lattice has 12 others within the 30 m radio range, as many as one of Fort Benning's
/// 4 × 4 block at 10 m has on average (12.25); at 10 m it would have 28.
const LARGE_FORMATION_SPACING_M: f64 = 15.0;
/// Gap between the formation's front rank and the town's west edge (m).
const FORMATION_GAP_M: f64 = 60.0;
/// Where the teams split, west of the town (m).
const SPLIT_X_M: f64 = -25.0;
/// Vehicles per team, about.
const TEAM_SIZE: u32 = 6;
/// Cruise speed (m/s), as in Fort Benning.
const CRUISE_MPS: f64 = 10.0;

/// A small deterministic generator (SplitMix64): the same seed gives the same town.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..n (n ≥ 1).
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// Blocks along each side of the town for `agents` vehicles.
fn blocks_per_side(agents: u32) -> u32 {
    ((1.25 * (agents as f64).sqrt()).ceil() as u32).max(2)
}

/// A scenario of `agents` vehicles (at least one) in a generated town; `seed` drives the town
/// and the cell draw, and becomes the scenario's seed.
pub fn generate_scenario(agents: u32, seed: u64) -> Scenario {
    let agents = agents.max(1);
    let mut rng = SplitMix64(seed ^ 0x005E_ED0F_7077);
    let blocks = blocks_per_side(agents);
    let town_m = blocks as f64 * BLOCK_M;

    let mut buildings = Vec::new();
    for by in 0..blocks {
        for bx in 0..blocks {
            let (height, empty) = (6.0 + (rng.unit() * 6.0).round(), rng.unit() < 0.1);
            if empty {
                continue;
            }
            let half = (BLOCK_M - STREET_M) / 2.0;
            buildings.push(BuildingSpec {
                name: format!("block_{bx}_{by}"),
                height_m: height,
                footprint_m: None,
                center_m: Some([
                    bx as f64 * BLOCK_M + STREET_M + half,
                    by as f64 * BLOCK_M + STREET_M + half,
                ]),
                size_m: Some([BLOCK_M - STREET_M, BLOCK_M - STREET_M]),
            });
        }
    }
    let tallest = buildings.iter().map(|b| b.height_m).fold(0.0, f64::max);

    let cells = CellGrid {
        origin_m: [0.0, 0.0],
        size_m: CELL_M,
        columns: 2 * blocks,
        rows: 2 * blocks,
    };

    let columns = (agents as f64).sqrt().ceil() as u32;
    let rows = agents.div_ceil(columns);
    let spacing_m = if agents <= 16 {
        FORMATION_SPACING_M
    } else {
        LARGE_FORMATION_SPACING_M
    };
    let depth_m = (rows - 1) as f64 * spacing_m;
    let width_m = (columns - 1) as f64 * spacing_m;
    let formation = FormationSpec {
        center_m: [-FORMATION_GAP_M - depth_m / 2.0, town_m / 2.0, 12.0],
        columns,
        rows,
        spacing_m,
        heading_deg: 0.0,
        speed_mps: CRUISE_MPS,
    };

    let teams = generate_teams(agents, &cells, tallest, &mut rng);

    let map = MapSpec {
        min_m: [
            formation.center_m[0] - depth_m / 2.0 - 40.0,
            (town_m / 2.0 - width_m / 2.0 - 20.0).min(-20.0),
            0.0,
        ],
        max_m: [
            town_m + 20.0,
            (town_m / 2.0 + width_m / 2.0 + 20.0).max(town_m + 20.0),
            40.0,
        ],
        buildings,
    };
    let mut scenario = Scenario {
        name: format!("generated_{agents}_seed_{seed}"),
        seed,
        map,
        cells,
        vehicles: VehicleSpec {
            count: agents,
            radius_m: 1.0,
            cruise_speed_mps: CRUISE_MPS,
            max_speed_mps: 12.0,
            max_climb_mps: 3.0,
            max_accel_mps2: 4.0,
            formation,
        },
        teams,
        radio: RadioSpec {
            broadcast_period_ms: 40,
            sensing_range_m: 30.0,
            latency_ms: 0,
            jitter_ms: 0,
            loss_probability: 0.0,
            burst_length: 0.0,
        },
        replanner: fort_benning_replanner(),
        clock: ClockSpec {
            mode: ClockMode::Lockstep,
            tick_ms: 20,
        },
        mission: MissionSpec {
            arrival_radius_m: 2.0,
            time_limit_s: 0.0,
        },
        sensing: Default::default(),
        obstacles: Vec::new(),
    };
    scenario.mission.time_limit_s = time_limit_s(&scenario);
    scenario
}

/// Teams of about six consecutive ids, alternating below / above the roofs, each with its
/// cells drawn from its own region of the town.
fn generate_teams(agents: u32, cells: &CellGrid, tallest_m: f64, rng: &mut SplitMix64) -> Vec<TeamSpec> {
    let count = agents.div_ceil(TEAM_SIZE);
    let region_columns = (count as f64).sqrt().ceil() as u32;
    let region_rows = count.div_ceil(region_columns);
    let is_street = |cell: u32| {
        let k = cell - 1;
        (k % cells.columns).is_multiple_of(2) || (k / cells.columns).is_multiple_of(2)
    };
    let mut taken = vec![false; cells.count() as usize + 1];
    let mut teams = Vec::with_capacity(count as usize);
    let mut next_id = 0;
    for t in 0..count {
        let size = agents / count + u32::from(t < agents % count);
        let members: Vec<u32> = (next_id..next_id + size).collect();
        next_id += size;
        let band = if t % 2 == 0 {
            AltitudeBand::BelowRoofLine
        } else {
            AltitudeBand::AboveRoofs
        };
        let (altitude_min_m, altitude_max_m) = match band {
            AltitudeBand::BelowRoofLine if t % 4 == 0 => (3.0, 5.0),
            AltitudeBand::BelowRoofLine => (4.0, 6.0),
            AltitudeBand::AboveRoofs => (tallest_m + 5.0, tallest_m + 9.0),
        };
        let eligible = |cell: u32| band == AltitudeBand::AboveRoofs || is_street(cell);
        let (rx, ry) = (t % region_columns, t / region_columns);
        let span = |index: u32, parts: u32, of: u32| (index * of / parts, (index + 1) * of / parts);
        let (c0, c1) = span(rx, region_columns, cells.columns);
        let (r0, r1) = span(ry, region_rows, cells.rows);
        let mut region: Vec<u32> = (r0..r1)
            .flat_map(|r| (c0..c1).map(move |c| r * cells.columns + c + 1))
            .filter(|&cell| eligible(cell) && !taken[cell as usize])
            .collect();
        // A region too small for its team (never at the sizes generated) borrows free cells.
        if region.len() < members.len() {
            let extra: Vec<u32> = (1..=cells.count())
                .filter(|&c| eligible(c) && !taken[c as usize] && !region.contains(&c))
                .collect();
            region.extend(extra);
        }
        let mut chosen = Vec::with_capacity(members.len());
        while chosen.len() < members.len() && !region.is_empty() {
            let cell = region.swap_remove(rng.below(region.len()));
            taken[cell as usize] = true;
            chosen.push(cell);
        }
        // East-west streets (centre lines at 40k + 10 m) crossing the region; teams of one
        // region row take different ones where there are several.
        let first_street = (r0 * cells.size_m as u32).div_ceil(BLOCK_M as u32);
        let end_street = (r1 * cells.size_m as u32)
            .div_ceil(BLOCK_M as u32)
            .max(first_street + 1);
        let street = first_street + rx % (end_street - first_street);
        let altitude = (altitude_min_m + altitude_max_m) / 2.0;
        teams.push(TeamSpec {
            name: team_name(t),
            band,
            altitude_min_m,
            altitude_max_m,
            members,
            cells: chosen,
            split_m: [SPLIT_X_M, street as f64 * BLOCK_M + STREET_M / 2.0, altitude],
        });
    }
    teams
}

/// "A" … "Z", then "AA", "AB", …
fn team_name(index: u32) -> String {
    let mut name = Vec::new();
    let mut n = index + 1;
    while n > 0 {
        n -= 1;
        name.push(b'A' + (n % 26) as u8);
        n /= 26;
    }
    name.reverse();
    String::from_utf8_lossy(&name).into_owned()
}

/// Twice the longest start → split → cell distance at cruise speed, plus a minute.
fn time_limit_s(s: &Scenario) -> f64 {
    let distance = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let longest = s
        .teams
        .iter()
        .flat_map(|team| {
            team.members.iter().zip(&team.cells).map(move |(&id, &cell)| {
                let start = s.start_state(id).position_m;
                let goal = s.designated_point(team, cell).unwrap_or(team.split_m);
                distance(start, team.split_m) + distance(team.split_m, goal)
            })
        })
        .fold(0.0, f64::max);
    (2.0 * longest / CRUISE_MPS + 60.0).ceil()
}

/// The replanner of `config/scenarios/fort_benning.toml`.
fn fort_benning_replanner() -> ReplannerSpec {
    ReplannerSpec {
        dt_s: 0.1,
        horizon: 30,
        period_ms: 100,
        q_position: [0.5, 0.5, 1.0],
        q_velocity: [0.2, 0.2, 0.2],
        r_accel: [0.5, 0.5, 0.5],
        s_weight: 100.0,
        terminal_weight: 5.0,
        vehicle_g: [0.0005, 0.0005, 0.001],
        vehicle_epsilon: 0.0001,
        wall_g: [0.0005, 0.0005, 0.0005],
        wall_epsilon: 0.0001,
        wall_influence_m: 2.5,
        contact_weight: config::scenario::DEFAULT_CONTACT_WEIGHT,
        contact_margin_m: config::scenario::DEFAULT_CONTACT_MARGIN_M,
        sigma_min_m: 4.0,
        gate: PenaltyGate::SigmaMin,
        prediction: NeighbourPrediction::ConstantVelocity,
        solver: SolverKind::ProjectedGradient,
        max_iterations: 50,
        time_budget_ms: 5.0,
    }
}

/// `scenario` as a scenario file (TOML).
pub fn scenario_toml(scenario: &Scenario) -> Result<String, toml::ser::Error> {
    toml::to_string(scenario)
}

#[cfg(test)]
mod tests {
    use super::*;
    use config::Map;
    use std::path::Path;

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
}
