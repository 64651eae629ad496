//! The teams: about six consecutive ids each, alternately below and above the roofs, with cells
//! drawn from their own region of the town and a split point west of it.

use config::Map;
use config::scenario::{AltitudeBand, CellGrid, TeamSpec};
use nalgebra::Vector3;

use super::*;

/// What the teams are drawn from: the cells, the town, and where split points go.
pub(super) struct TeamLayout<'a> {
    pub cells: &'a CellGrid,
    pub map: &'a Map,
    pub tallest_m: f64,
    /// Sorted.
    pub alley_cells: &'a [u32],
    pub corner_entry: bool,
}

impl TeamLayout<'_> {
    /// Whether `cell`'s centre lies on a street's centre line (its column or row is even).
    fn is_street(&self, cell: u32) -> bool {
        let k = cell - 1;
        (k % self.cells.columns).is_multiple_of(2) || (k / self.cells.columns).is_multiple_of(2)
    }

    fn is_alley(&self, cell: u32) -> bool {
        self.alley_cells.binary_search(&cell).is_ok()
    }

    /// The map's word on a below-roof cell: its designated point keeps 2 m from every wall.
    fn clear_below_roofs(&self, cell: u32, altitude_m: f64) -> bool {
        self.cells.center_m(cell).is_some_and(|[x, y]| {
            self.map
                .clearance(Vector3::new(x, y, altitude_m), CELL_CLEARANCE_M)
                .is_none_or(|c| c.distance_m >= CELL_CLEARANCE_M)
        })
    }

    /// Team `t`'s band and its altitude limits (m).
    fn band(&self, t: u32) -> (AltitudeBand, f64, f64) {
        team_band(t, self.tallest_m)
    }

    /// The split point's north coordinate for a team of region row `r0..r1`, column `rx`: on
    /// an east-west street crossing the region (centre lines at 40k + 10 m; teams of one
    /// region row take different ones where there are several), or, entering at a corner, in
    /// line with the row of buildings north of it (south of it at the town's north edge).
    fn split_y_m(&self, band: AltitudeBand, rx: u32, (r0, r1): (u32, u32)) -> f64 {
        let cells = self.cells;
        let first_street = (r0 * cells.size_m as u32).div_ceil(BLOCK_M as u32);
        let end_street = (r1 * cells.size_m as u32)
            .div_ceil(BLOCK_M as u32)
            .max(first_street + 1);
        let street = first_street + rx % (end_street - first_street);
        let street_y = street as f64 * BLOCK_M + STREET_CENTRE_M;
        match band {
            AltitudeBand::BelowRoofLine if self.corner_entry => {
                if street_y + BLOCK_M / 2.0 < cells.extent_m().1[1] {
                    street_y + BLOCK_M / 2.0
                } else {
                    street_y - BLOCK_M / 2.0
                }
            }
            _ => street_y,
        }
    }
}

/// Team `t`'s band and altitude limits over roofs up to `tallest_m`: odd teams 5–9 m above the
/// tallest roof, the others below the roof line, alternately 3–5 and 4–6 m.
pub(crate) fn team_band(t: u32, tallest_m: f64) -> (AltitudeBand, f64, f64) {
    if t % 2 == 1 {
        let (lo, hi) = ABOVE_ROOFS_BAND_M;
        (AltitudeBand::AboveRoofs, tallest_m + lo, tallest_m + hi)
    } else if t.is_multiple_of(4) {
        (AltitudeBand::BelowRoofLine, 3.0, 5.0)
    } else {
        (AltitudeBand::BelowRoofLine, 4.0, 6.0)
    }
}

/// Teams of about six consecutive ids, alternating below / above the roofs, each with its
/// cells drawn from its own region of the town.
pub(super) fn generate_teams(agents: u32, layout: &TeamLayout, rng: &mut SplitMix64) -> Vec<TeamSpec> {
    let cells = layout.cells;
    let count = agents.div_ceil(TEAM_SIZE);
    let region_columns = (count as f64).sqrt().ceil() as u32;
    let region_rows = count.div_ceil(region_columns);
    let mut taken = vec![false; cells.count() as usize + 1];
    let mut teams = Vec::with_capacity(count as usize);
    let mut next_id = 0;
    for t in 0..count {
        let size = agents / count + u32::from(t < agents % count);
        let members: Vec<u32> = (next_id..next_id + size).collect();
        next_id += size;
        let (band, altitude_min_m, altitude_max_m) = layout.band(t);
        let altitude = (altitude_min_m + altitude_max_m) / 2.0;
        let eligible = |cell: u32| {
            band == AltitudeBand::AboveRoofs
                || ((layout.is_street(cell) || layout.is_alley(cell))
                    && layout.clear_below_roofs(cell, altitude))
        };
        let (rx, ry) = (t % region_columns, t / region_columns);
        let span = |index: u32, parts: u32, of: u32| (index * of / parts, (index + 1) * of / parts);
        let (c0, c1) = span(rx, region_columns, cells.columns);
        let rows = span(ry, region_rows, cells.rows);
        let mut region: Vec<u32> = (rows.0..rows.1)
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
        let below = band == AltitudeBand::BelowRoofLine;
        let chosen = draw_cells(layout, &mut region, members.len(), below, &mut taken, rng);
        teams.push(TeamSpec {
            name: team_name(t),
            band,
            altitude_min_m,
            altitude_max_m,
            members,
            cells: chosen,
            split_m: [SPLIT_X_M, layout.split_y_m(band, rx, rows), altitude],
        });
    }
    teams
}

/// Draws `count` cells from `region` and marks them taken; below the roofs, one member flies
/// down an alley of the region where it has one.
fn draw_cells(
    layout: &TeamLayout,
    region: &mut Vec<u32>,
    count: usize,
    below_roofs: bool,
    taken: &mut [bool],
    rng: &mut SplitMix64,
) -> Vec<u32> {
    let mut chosen = Vec::with_capacity(count);
    let alleys: Vec<usize> = (0..region.len())
        .filter(|&k| layout.is_alley(region[k]))
        .collect();
    if below_roofs && !alleys.is_empty() {
        let cell = region.swap_remove(alleys[rng.below(alleys.len())]);
        taken[cell as usize] = true;
        chosen.push(cell);
    }
    while chosen.len() < count && !region.is_empty() {
        let cell = region.swap_remove(rng.below(region.len()));
        taken[cell as usize] = true;
        chosen.push(cell);
    }
    chosen
}

/// "A" … "Z", then "AA", "AB", …
pub(crate) fn team_name(index: u32) -> String {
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
