//! Scenario generator for scaling studies: an urban grid of box buildings and streets whose
//! area grows with the swarm, so the vehicle density stays that of Fort Benning.
//!
//! Layout, all from `agents`, `seed` and the [`TownOptions`] (whose defaults give today's
//! town, byte for byte):
//! - the town is `blocks × blocks` blocks of 40 m: a street `street_m` wide (20 m by default,
//!   8–20 m) along each block's west and south side, centred 10 m into the block, and a square
//!   building (6–12 m tall, one block in ten left empty as a square) filling the rest of the
//!   40 m pitch, centred 30 m into the block: a narrower street widens the buildings, which
//!   then reach (20 − `street_m`) / 2 beyond the town's east and north edges;
//!   `blocks = ⌈1.25 √N⌉`, about 2 500 m² of town per vehicle as Fort Benning's 200 m square
//!   holds sixteen;
//! - 20 m cells, two per block and axis: a cell whose column or row is even has its centre on a
//!   street's centre line, whatever the street's width;
//! - the vehicles start west of the town, flying east in a formation of ⌈√N⌉ columns 10 m apart
//!   (15 m beyond sixteen vehicles, so that the number of neighbours in radio range stays that
//!   of Fort Benning's 4 × 4 block);
//! - teams of about six consecutive ids, alternately below the roof line (designated street
//!   cells, each at least 2 m from every building) and above the roofs (any cell, the band
//!   5–9 m over the tallest roof, the map's ceiling at least 11 m over the band); each team
//!   owns one rectangle of a grid of regions over the town, its members' cells are drawn from
//!   it, and its split point lies 25 m west of the town on one of the region's east-west
//!   streets (teams of one region row take different streets where the region has several).
//!
//! Options for towns that stress a replanner, each drawn from the seed by a stream of its own
//! (so the default town keeps its draws, and one option never moves another's features):
//! - `alleys`: about one building in three is cut in two by a 5 m alley through its middle,
//!   north-south or east-west; the alley's centre is the block's odd cell, which teams below the
//!   roofs may then be sent to, and each such team sends one member down an alley of its region;
//! - `towers`: about one building in five (at least one) is a tower 30–60 m tall;
//! - `irregular`: half the buildings' walls (drawn) move inwards by up to a fifth of the
//!   regular side, so sizes and offsets vary; streets only ever widen, the other walls keep
//!   them at `street_m`, and alleys stay on their cells;
//! - `corner_entry`: the split points of teams below the roofs lie between two east-west
//!   streets, in line with a row of buildings, so the team must turn into a street at the
//!   town's edge instead of flying straight down one.

//!
//! Files: this one holds the options and the scenario around the town; [`town`] the buildings;
//! [`teams`] the teams, their cells and split points.

mod teams;
pub(crate) use teams::{team_band, team_name};
mod town;

use config::scenario::{
    CellGrid, ClockMode, ClockSpec, FormationSpec, MapSpec, MissionSpec, RadioSpec, ReplannerSpec,
    VehicleSpec,
};
use config::{Map, Scenario};
use teams::{TeamLayout, generate_teams};
use town::generate_town;

/// Side of one block: street plus building (m).
const BLOCK_M: f64 = 40.0;
/// Default width of the street along a block's west and south sides (m).
pub const DEFAULT_STREET_M: f64 = 20.0;
/// Narrowest street a generated town may have (m).
pub const MIN_STREET_M: f64 = 8.0;
/// Widest street a generated town may have (m): the building then fills half the block.
pub const MAX_STREET_M: f64 = 20.0;
/// Where a street's centre line lies in its block (m): on the centre of the block's even cells.
const STREET_CENTRE_M: f64 = 10.0;
/// Width of an alley cut through a building (m), as Fort Benning's courtyard alley.
pub const ALLEY_M: f64 = 5.0;
/// Share of the buildings cut by an alley, about.
const ALLEY_SHARE: f64 = 0.3;
/// Share of the buildings that are towers, about.
const TOWER_SHARE: f64 = 0.2;
/// Lowest and highest tower (m).
const TOWER_HEIGHT_M: (f64, f64) = (30.0, 60.0);
/// Largest inward move of an irregular building's wall, as a share of its regular side.
const IRREGULAR_INSET_SHARE: f64 = 0.2;
/// Least distance from a below-roof team's designated point to every building (m).
pub(crate) const CELL_CLEARANCE_M: f64 = 2.0;
/// Bottom and top of the above-roofs band over the tallest roof (m).
pub(crate) const ABOVE_ROOFS_BAND_M: (f64, f64) = (5.0, 9.0);
/// Least headroom between the above-roofs band's top and the map's ceiling (m).
pub(crate) const CEILING_HEADROOM_M: f64 = 11.0;
/// The map's ceiling when the roofs are low (m).
pub(crate) const LOW_TOWN_CEILING_M: f64 = 40.0;
/// Side of a numbered cell (m); two cells per block and axis.
pub(crate) const CELL_M: f64 = 20.0;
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
pub(crate) const SPLIT_X_M: f64 = -25.0;
/// Vehicles per team, about.
pub(crate) const TEAM_SIZE: u32 = 6;
/// Cruise speed (m/s), as in Fort Benning.
const CRUISE_MPS: f64 = 10.0;

/// A small deterministic generator (SplitMix64): the same seed gives the same town.
pub(crate) struct SplitMix64(pub(crate) u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..n (n ≥ 1).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// How hard a generated town is; [`TownOptions::default`] is the regular town of 20 m streets.
#[derive(Debug, Clone, PartialEq)]
pub struct TownOptions {
    /// Width of every street between buildings (m), [`MIN_STREET_M`] to [`MAX_STREET_M`].
    pub street_m: f64,
    /// Cut 5 m alleys through about one building in three.
    pub alleys: bool,
    /// Raise about one building in five to a tower 30–60 m tall.
    pub towers: bool,
    /// Give buildings seeded sizes and offsets within their blocks.
    pub irregular: bool,
    /// Put the split points of teams below the roofs off the street centre lines.
    pub corner_entry: bool,
}

impl Default for TownOptions {
    fn default() -> Self {
        TownOptions {
            street_m: DEFAULT_STREET_M,
            alleys: false,
            towers: false,
            irregular: false,
            corner_entry: false,
        }
    }
}

impl TownOptions {
    /// Every option on, with streets `street_m` wide.
    pub fn hard(street_m: f64) -> TownOptions {
        TownOptions {
            street_m,
            alleys: true,
            towers: true,
            irregular: true,
            corner_entry: true,
        }
    }

    /// `Ok` when a town can be built with these options.
    pub fn check(&self) -> Result<(), TownOptionsError> {
        if !(MIN_STREET_M..=MAX_STREET_M).contains(&self.street_m) {
            return Err(TownOptionsError::StreetWidth(self.street_m));
        }
        Ok(())
    }

    /// What the scenario's name adds for these options: nothing for the defaults.
    fn name_suffix(&self) -> String {
        let mut suffix = String::new();
        if self.street_m != DEFAULT_STREET_M {
            suffix += &format!("_street_{}m", self.street_m);
        }
        for (on, word) in [
            (self.alleys, "alleys"),
            (self.towers, "towers"),
            (self.irregular, "irregular"),
            (self.corner_entry, "corner_entry"),
        ] {
            if on {
                suffix += "_";
                suffix += word;
            }
        }
        suffix
    }
}

/// Why [`generate_scenario_with`] refused its options.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TownOptionsError {
    /// The street width is outside [`MIN_STREET_M`]..=[`MAX_STREET_M`].
    #[error(
        "street width {0} m is outside {MIN_STREET_M}..={MAX_STREET_M} m (a 40 m block needs room for its building, a vehicle room to pass)"
    )]
    StreetWidth(f64),
}

/// Blocks along each side of the town for `agents` vehicles.
fn blocks_per_side(agents: u32) -> u32 {
    ((1.25 * (agents as f64).sqrt()).ceil() as u32).max(2)
}

/// A scenario of `agents` vehicles (at least one) in a generated town; `seed` drives the town
/// and the cell draw, and becomes the scenario's seed.
pub fn generate_scenario(agents: u32, seed: u64) -> Scenario {
    build_scenario(agents, seed, &TownOptions::default())
}

/// As [`generate_scenario`], in a town shaped by `options`.
pub fn generate_scenario_with(
    agents: u32,
    seed: u64,
    options: &TownOptions,
) -> Result<Scenario, TownOptionsError> {
    options.check()?;
    Ok(build_scenario(agents, seed, options))
}

/// The scenario, for options that passed [`TownOptions::check`].
fn build_scenario(agents: u32, seed: u64, options: &TownOptions) -> Scenario {
    let agents = agents.max(1);
    let mut rng = SplitMix64(seed ^ 0x005E_ED0F_7077);
    let blocks = blocks_per_side(agents);
    let town = generate_town(blocks, seed, options, &mut rng);
    let tallest = town.buildings.iter().map(|b| b.height_m).fold(0.0, f64::max);
    let cells = CellGrid {
        origin_m: [0.0, 0.0],
        size_m: CELL_M,
        columns: 2 * blocks,
        rows: 2 * blocks,
    };
    let town_m = blocks as f64 * BLOCK_M;
    let ceiling_m = (tallest + ABOVE_ROOFS_BAND_M.1 + CEILING_HEADROOM_M).max(LOW_TOWN_CEILING_M);
    let (formation, map) =
        formation_and_map(agents, ([0.0, 0.0], [town_m, town_m]), ceiling_m, town.buildings);
    let layout = TeamLayout {
        cells: &cells,
        map: &Map::from_spec(&map),
        tallest_m: tallest,
        alley_cells: &town.alley_cells,
        corner_entry: options.corner_entry,
    };
    let teams = generate_teams(agents, &layout, &mut rng);
    let mut scenario = scenario_of(
        format!("generated_{agents}_seed_{seed}{}", options.name_suffix()),
        seed,
        map,
        cells,
        formation,
        teams,
    );
    scenario.mission.time_limit_s = time_limit_s(&scenario);
    scenario
}

/// A scenario of the project's vehicles and defaults over `map`, with its time limit still 0.
pub(crate) fn scenario_of(
    name: String,
    seed: u64,
    map: MapSpec,
    cells: CellGrid,
    formation: FormationSpec,
    teams: Vec<config::scenario::TeamSpec>,
) -> Scenario {
    Scenario {
        name,
        seed,
        map,
        cells,
        vehicles: VehicleSpec {
            count: teams.iter().map(|t| t.members.len() as u32).sum(),
            radius_m: 1.0,
            cruise_speed_mps: CRUISE_MPS,
            max_speed_mps: 12.0,
            max_climb_mps: 3.0,
            max_accel_mps2: 4.0,
            formation,
            starts_m: None,
        },
        teams,
        radio: RadioSpec::default(),
        replanner: ReplannerSpec::default(),
        clock: ClockSpec {
            mode: ClockMode::Lockstep,
            tick_ms: 20,
        },
        mission: MissionSpec {
            arrival_radius_m: 2.0,
            time_limit_s: 0.0,
        },
        sensing: Default::default(),
        safety: Default::default(),
        obstacles: Vec::new(),
    }
}

/// The formation of `agents` west of the town `(south-west, north-east)` corners (m), flying
/// east, and the map up to `ceiling_m` that holds both.
pub(crate) fn formation_and_map(
    agents: u32,
    (town_min_m, town_max_m): ([f64; 2], [f64; 2]),
    ceiling_m: f64,
    buildings: Vec<config::scenario::BuildingSpec>,
) -> (FormationSpec, MapSpec) {
    let columns = (agents as f64).sqrt().ceil() as u32;
    let rows = agents.div_ceil(columns);
    let spacing_m = if agents <= 16 {
        FORMATION_SPACING_M
    } else {
        LARGE_FORMATION_SPACING_M
    };
    let depth_m = (rows - 1) as f64 * spacing_m;
    let width_m = (columns - 1) as f64 * spacing_m;
    let centre_y_m = (town_min_m[1] + town_max_m[1]) / 2.0;
    let formation = FormationSpec {
        center_m: [town_min_m[0] - FORMATION_GAP_M - depth_m / 2.0, centre_y_m, 12.0],
        columns,
        rows,
        spacing_m,
        heading_deg: 0.0,
        speed_mps: CRUISE_MPS,
        position_jitter_m: 0.0,
        speed_jitter_mps: 0.0,
    };
    let map = MapSpec {
        min_m: [
            formation.center_m[0] - depth_m / 2.0 - 40.0,
            (centre_y_m - width_m / 2.0 - 20.0).min(town_min_m[1] - 20.0),
            0.0,
        ],
        max_m: [
            town_max_m[0] + 20.0,
            (centre_y_m + width_m / 2.0 + 20.0).max(town_max_m[1] + 20.0),
            ceiling_m,
        ],
        buildings,
    };
    (formation, map)
}

/// Twice the longest start → split → cell distance at cruise speed, plus a minute.
pub(crate) fn time_limit_s(s: &Scenario) -> f64 {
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

/// `scenario` as a scenario file (TOML).
pub fn scenario_toml(scenario: &Scenario) -> Result<String, toml::ser::Error> {
    toml::to_string(scenario)
}

#[cfg(test)]
mod tests;
