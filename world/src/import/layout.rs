//! The scenario around imported buildings: cells over the built area, a formation west of it,
//! teams below and above the roofs whose designated cells can be reached in their band.

use std::collections::VecDeque;

use config::Map;
use config::scenario::{AltitudeBand, BuildingSpec, CellGrid, Scenario, TeamSpec};
use nalgebra::Vector3;

use super::ImportError;
use crate::generate::{
    ABOVE_ROOFS_BAND_M, CEILING_HEADROOM_M, CELL_CLEARANCE_M, CELL_M, LOW_TOWN_CEILING_M, SPLIT_X_M,
    SplitMix64, TEAM_SIZE, formation_and_map, scenario_of, team_band, time_limit_s,
};

/// The highest ceiling (m): the validator's tallest map.
const MAX_CEILING_M: f64 = 1_000.0;
/// Where the teams split, west of the cells (m), as in the generated towns.
const SPLIT_GAP_M: f64 = -SPLIT_X_M;
/// Most grid points along a side of the reachability grid: past it the grid coarsens.
const MAX_GRID_SIDE: f64 = 700.0;

/// The scenario, and warnings for the user.
pub(super) fn scenario_around(
    name: String,
    buildings: Vec<BuildingSpec>,
    agents: u32,
    seed: u64,
) -> Result<(Scenario, Vec<String>), ImportError> {
    let (lo, hi) = extent(&buildings);
    let tallest = buildings.iter().max_by(|a, b| a.height_m.total_cmp(&b.height_m));
    let tallest_m = tallest.map_or(0.0, |b| b.height_m);
    // The ceiling stays over the bands as high as the tallest roof would put them, so that a
    // map holds its towers; the above-roofs bands fly over the roof line and around the towers.
    let ceiling_m = (tallest_m + ABOVE_ROOFS_BAND_M.1 + CEILING_HEADROOM_M).max(LOW_TOWN_CEILING_M);
    if let Some(b) = tallest.filter(|_| ceiling_m > MAX_CEILING_M) {
        return Err(ImportError::Layout(format!(
            "building '{}' is {} m tall: a map holding it under its ceiling would be {ceiling_m} m high, at most {MAX_CEILING_M} m; cap the roofs with --max-height-m",
            b.name, b.height_m
        )));
    }
    let columns = (((hi[0] - lo[0]) / CELL_M).ceil() as u32).max(1);
    let rows = (((hi[1] - lo[1]) / CELL_M).ceil() as u32).max(1);
    let cells = CellGrid {
        origin_m: lo,
        size_m: CELL_M,
        columns,
        rows,
    };
    let cells_hi = [lo[0] + columns as f64 * CELL_M, lo[1] + rows as f64 * CELL_M];
    let (formation, map) = formation_and_map(agents, (lo, cells_hi), ceiling_m, buildings);
    let mut scenario = scenario_of(name, seed, map, cells, formation, Vec::new());
    scenario.vehicles.count = agents;
    let roof_line_m = Map::from_spec(&scenario.map).roof_line_m();
    let above = (
        roof_line_m + ABOVE_ROOFS_BAND_M.0,
        roof_line_m + ABOVE_ROOFS_BAND_M.1,
    );
    // The map's size is the validator's to judge before any grid is built over it.
    config::check_scenario(
        &scenario_for_check(&scenario, above),
        std::path::Path::new("the imported area"),
    )
    .map_err(super::refused)?;
    let map = Map::from_spec(&scenario.map);
    let mut warnings = Vec::new();
    // What the global planner keeps from walls: the vehicle's radius and its margin.
    let clearance_m = scenario.vehicles.radius_m + crate::planner::PlannerSettings::default().margin_m;
    scenario.teams = teams(
        &scenario.cells,
        &map,
        agents,
        roof_line_m,
        clearance_m,
        seed,
        &mut warnings,
    )?;
    scenario.mission.time_limit_s = time_limit_s(&scenario);
    Ok((scenario, warnings))
}

/// The scenario with one placeholder team, so the map's checks run before the teams exist.
fn scenario_for_check(s: &Scenario, (low_m, high_m): (f64, f64)) -> Scenario {
    let mut s = s.clone();
    s.vehicles.count = 1;
    s.mission.time_limit_s = 1.0;
    s.teams = vec![TeamSpec {
        name: "A".into(),
        band: AltitudeBand::AboveRoofs,
        altitude_min_m: low_m,
        altitude_max_m: high_m,
        members: vec![0],
        cells: vec![1],
        split_m: [s.map.min_m[0] + 1.0, s.map.min_m[1] + 1.0, low_m],
    }];
    s
}

/// South-west and north-east corners of the cells: all footprints and a cell around them (m).
fn extent(buildings: &[BuildingSpec]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for v in buildings.iter().flat_map(|b| b.footprint_m.iter().flatten()) {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    // Whole metres keep the file readable; one cell beyond the buildings on every side gives
    // the teams streets around even a lone building.
    (lo.map(|v| v.floor() - CELL_M), hi.map(|v| v.ceil() + CELL_M))
}

/// The cells a team cruising at `altitude_m` can be sent to: clear of every building and
/// reachable from outside the town within its band.
fn reachable_cells(cells: &CellGrid, map: &Map, altitude_m: f64, clearance_m: f64) -> Vec<u32> {
    let (lo, hi) = cells.extent_m();
    let margin = config::layout::TOWN_MARGIN_M + 5.0;
    let origin = [lo[0] - margin, lo[1] - margin];
    let side = (hi[0] - lo[0]).max(hi[1] - lo[1]) + 2.0 * margin;
    let step = (side / MAX_GRID_SIDE).max(1.0);
    let nx = ((hi[0] - lo[0] + 2.0 * margin) / step).ceil() as usize + 1;
    let ny = ((hi[1] - lo[1] + 2.0 * margin) / step).ceil() as usize + 1;
    let at = |i: usize, j: usize| {
        Vector3::new(
            origin[0] + i as f64 * step,
            origin[1] + j as f64 * step,
            altitude_m,
        )
    };
    let clear = |p: Vector3<f64>, need: f64| map.clearance(p, need).is_none_or(|c| c.distance_m >= need);
    let mut seen = vec![false; nx * ny];
    let mut queue = VecDeque::new();
    for i in 0..nx {
        for j in 0..ny {
            let border = i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
            if border && clear(at(i, j), clearance_m) {
                seen[j * nx + i] = true;
                queue.push_back((i, j));
            }
        }
    }
    while let Some((i, j)) = queue.pop_front() {
        let next = [
            (i.wrapping_sub(1), j),
            (i + 1, j),
            (i, j.wrapping_sub(1)),
            (i, j + 1),
        ];
        for (a, b) in next {
            if a < nx && b < ny && !seen[b * nx + a] && clear(at(a, b), clearance_m) {
                seen[b * nx + a] = true;
                queue.push_back((a, b));
            }
        }
    }
    (1..=cells.count())
        .filter(|&cell| {
            let Some([x, y]) = cells.center_m(cell) else {
                return false;
            };
            let i = ((x - origin[0]) / step).round() as usize;
            let j = ((y - origin[1]) / step).round() as usize;
            i < nx && j < ny && seen[j * nx + i] && clear(Vector3::new(x, y, altitude_m), CELL_CLEARANCE_M)
        })
        .collect()
}

/// Teams of about six consecutive ids, alternately below and above the roofs, each drawing its
/// cells from its own region of the cells; all above the roofs when no street below is wide
/// enough for them.
fn teams(
    cells: &CellGrid,
    map: &Map,
    agents: u32,
    roof_line_m: f64,
    clearance_m: f64,
    seed: u64,
    warnings: &mut Vec<String>,
) -> Result<Vec<TeamSpec>, ImportError> {
    let count = agents.div_ceil(TEAM_SIZE);
    let size = |t: u32| agents / count + u32::from(t < agents % count);
    let cruise = |t: u32| {
        let (_, lo, hi) = team_band(t, roof_line_m);
        (lo + hi) / 2.0
    };
    // Teams 0, 4, … and 2, 6, … fly the two bands below the roofs.
    let reach_low = reachable_cells(cells, map, cruise(0), clearance_m);
    let reach_high = reachable_cells(cells, map, cruise(2), clearance_m);
    let reach_above = reachable_cells(cells, map, cruise(1), clearance_m);
    let below_need: u32 = (0..count).step_by(2).map(size).sum();
    let below_ok = reach_low.len().min(reach_high.len()) as u32 >= below_need;
    if !below_ok {
        warnings.push(format!(
            "only {} cells can be reached below the roofs, {below_need} vehicles would fly there: every team flies above the roofs",
            reach_low.len().min(reach_high.len())
        ));
    }
    let region_columns = (count as f64).sqrt().ceil() as u32;
    let region_rows = count.div_ceil(region_columns);
    let mut taken = vec![false; cells.count() as usize + 1];
    let mut rng = SplitMix64(seed ^ 0x1A4B_0417);
    let mut teams = Vec::with_capacity(count as usize);
    let mut next_id = 0;
    for t in 0..count {
        let members: Vec<u32> = (next_id..next_id + size(t)).collect();
        next_id += size(t);
        let (band, altitude_min_m, altitude_max_m) = band_of(t, below_ok, roof_line_m);
        let reach = match (band, t % 4) {
            (AltitudeBand::AboveRoofs, _) => &reach_above,
            (_, 0) => &reach_low,
            _ => &reach_high,
        };
        let span = |index: u32, parts: u32, of: u32| (index * of / parts, (index + 1) * of / parts);
        let (c0, c1) = span(t % region_columns, region_columns, cells.columns);
        let (r0, r1) = span(t / region_columns, region_rows, cells.rows);
        let in_region = |cell: u32| {
            let (c, r) = ((cell - 1) % cells.columns, (cell - 1) / cells.columns);
            (c0..c1).contains(&c) && (r0..r1).contains(&r)
        };
        let Some(chosen) = draw_cells(reach, &in_region, members.len(), &mut taken, &mut rng) else {
            let band_words = match band {
                AltitudeBand::BelowRoofLine => "below the roofs",
                AltitudeBand::AboveRoofs => "above the roofs",
            };
            return Err(ImportError::Layout(format!(
                "team {} needs {} cells {band_words} and fewer free ones can be reached: import fewer --agents or a larger area",
                crate::generate::team_name(t),
                members.len(),
            )));
        };
        let (lo, hi) = cells.extent_m();
        let region_y = lo[1] + (r0 + r1) as f64 / 2.0 * cells.size_m;
        teams.push(TeamSpec {
            name: crate::generate::team_name(t),
            band,
            altitude_min_m,
            altitude_max_m,
            members,
            cells: chosen,
            split_m: [
                lo[0] - SPLIT_GAP_M,
                region_y.clamp(lo[1], hi[1]),
                (altitude_min_m + altitude_max_m) / 2.0,
            ],
        });
    }
    Ok(teams)
}

/// Team `t`'s band and altitudes as in a generated town, over the roof line rather than the
/// tallest roof, or above the roofs for every team when no street below them is wide enough.
fn band_of(t: u32, below_ok: bool, roof_line_m: f64) -> (AltitudeBand, f64, f64) {
    team_band(if below_ok { t } else { 1 }, roof_line_m)
}

/// `count` cells drawn from the reachable ones not yet taken, from the team's region first;
/// `None` when too few are left.
fn draw_cells(
    reach: &[u32],
    in_region: &dyn Fn(u32) -> bool,
    count: usize,
    taken: &mut [bool],
    rng: &mut SplitMix64,
) -> Option<Vec<u32>> {
    let free = |c: &u32| !taken[*c as usize];
    let mut region: Vec<u32> = reach
        .iter()
        .copied()
        .filter(|&c| in_region(c))
        .filter(free)
        .collect();
    if region.len() < count {
        region.extend(reach.iter().copied().filter(|&c| !in_region(c)).filter(free));
    }
    if region.len() < count {
        return None;
    }
    let mut chosen = Vec::with_capacity(count);
    while chosen.len() < count {
        let cell = region.swap_remove(rng.below(region.len()));
        taken[cell as usize] = true;
        chosen.push(cell);
    }
    Some(chosen)
}
