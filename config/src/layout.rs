//! Quantities derived from a scenario: start states, team membership, designated points.

use crate::scenario::{Scenario, TeamSpec};

/// Margin around the cells' extent inside which a team's altitude band holds (m): the global
/// planner's bands and the agent's replanner use the same one, so the replanner never fights
/// the reference on the approach.
pub const TOWN_MARGIN_M: f64 = 10.0;

/// Clearance from a sensed obstacle, beyond the vehicle's radius, under which a reference counts
/// as blocked (m): the agent asks for a replan by it and the world replans every vehicle whose
/// reference passes that close to a shared obstacle.
pub const PATH_BLOCK_MARGIN_M: f64 = 1.0;

/// The least density limit of a radio cell (vehicles): Fort Benning's whole 4 × 4 formation
/// fits in one cell.
pub const MIN_CELL_CAPACITY: u32 = 16;
/// How many times the densest radio cell of the start a cell may hold later.
pub const CELL_CAPACITY_FACTOR: u32 = 2;

/// The radio cell, of side `side_m` (the sensing range), that holds `position_m`.
pub fn radio_cell(position_m: [f64; 3], side_m: f64) -> (i32, i32) {
    (
        (position_m[0] / side_m).floor() as i32,
        (position_m[1] / side_m).floor() as i32,
    )
}

/// A vehicle's state at the start of a mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartState {
    /// Position (m).
    pub position_m: [f64; 3],
    /// Velocity (m/s).
    pub velocity_mps: [f64; 3],
}

/// A number in [0, 1) drawn from (seed, vehicle, draw): SplitMix64 of the three mixed, so
/// every vehicle's start perturbation is fixed by the run seed and independent of the others.
fn unit_draw(seed: u64, id: u32, k: u64) -> f64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(u64::from(id).wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(k.wrapping_mul(0x94D0_49BB_1331_11EB))
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

impl Scenario {
    /// Start position and velocity of vehicle `id` in the formation.
    ///
    /// Ranks are perpendicular to the heading; vehicle 0 is at the front rank, on the left.
    pub fn start_state(&self, id: u32) -> StartState {
        let f = &self.vehicles.formation;
        let heading = f.heading_deg.to_radians();
        let forward = [heading.cos(), heading.sin()];
        let left = [-forward[1], forward[0]];
        let (rank, file) = ((id / f.columns) as f64, (id % f.columns) as f64);
        let along = ((f.rows as f64 - 1.0) / 2.0 - rank) * f.spacing_m;
        let across = ((f.columns as f64 - 1.0) / 2.0 - file) * f.spacing_m;
        // Seeded differences between two deployments (zero unless the scenario asks): a
        // uniform point of the jitter disk and a uniform speed offset, per vehicle and seed.
        let draw = |k: u64| unit_draw(self.seed, id, k);
        let radius = f.position_jitter_m * draw(0).sqrt();
        let angle = std::f64::consts::TAU * draw(1);
        let speed = f.speed_mps + f.speed_jitter_mps * (2.0 * draw(2) - 1.0);
        if let Some(p) = self.vehicles.starts_m.as_ref().and_then(|s| s.get(id as usize)) {
            return StartState {
                position_m: [p[0] + radius * angle.cos(), p[1] + radius * angle.sin(), p[2]],
                velocity_mps: [0.0; 3],
            };
        }
        StartState {
            position_m: [
                f.center_m[0] + along * forward[0] + across * left[0] + radius * angle.cos(),
                f.center_m[1] + along * forward[1] + across * left[1] + radius * angle.sin(),
                f.center_m[2],
            ],
            velocity_mps: [speed * forward[0], speed * forward[1], 0.0],
        }
    }

    /// The team of vehicle `id` and the member's index in it, if it has one.
    pub fn team_of(&self, id: u32) -> Option<(usize, usize)> {
        self.teams
            .iter()
            .enumerate()
            .find_map(|(t, team)| team.members.iter().position(|&m| m == id).map(|k| (t, k)))
    }

    /// Ticks between two radio broadcasts of a vehicle: it broadcasts at every tick that is a
    /// multiple of this, and what it sends is heard from the next tick on.
    pub fn broadcast_every_ticks(&self) -> u64 {
        u64::from((self.radio.broadcast_period_ms / self.clock.tick_ms).max(1))
    }

    /// The most vehicles one radio cell may hold: `radio.cell_capacity`, else as many as fit
    /// in one layer of the cell σ_min apart (a square lattice, (side / σ_min + 1)²), or twice
    /// the densest cell of the start if more, and at least [`MIN_CELL_CAPACITY`]. A radio
    /// cell's service is sized for it, so its cost follows local density, not the swarm.
    pub fn radio_cell_capacity(&self) -> u32 {
        if let Some(c) = self.radio.cell_capacity {
            return c;
        }
        let lattice = (self.radio.sensing_range_m / self.replanner.sigma_min_m + 1.0).powi(2);
        let packed = if lattice.is_finite() {
            lattice.ceil().min(f64::from(crate::MAX_VEHICLES)) as u32
        } else {
            crate::MAX_VEHICLES
        };
        let side_m = self.radio.sensing_range_m;
        let mut counts: std::collections::BTreeMap<(i32, i32), u32> = std::collections::BTreeMap::new();
        for id in 0..self.vehicles.count {
            *counts
                .entry(radio_cell(self.start_state(id).position_m, side_m))
                .or_default() += 1;
        }
        let densest = counts.values().copied().max().unwrap_or(0);
        (CELL_CAPACITY_FACTOR * densest)
            .max(packed)
            .max(MIN_CELL_CAPACITY)
    }

    /// Designated point of `cell` for a member of `team`: the cell centre at the band's middle.
    pub fn designated_point(&self, team: &TeamSpec, cell: u32) -> Option<[f64; 3]> {
        let c = self.cells.center_m(cell)?;
        Some([c[0], c[1], team.cruise_altitude_m()])
    }
}

impl TeamSpec {
    /// Altitude the team cruises at inside the town: the middle of its band (m).
    pub fn cruise_altitude_m(&self) -> f64 {
        (self.altitude_min_m + self.altitude_max_m) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    fn fort_benning() -> crate::Scenario {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/fort_benning.toml");
        crate::load_scenario(&path).expect("scenario loads")
    }

    #[test]
    fn without_jitter_every_seed_starts_on_the_slots() {
        let mut s = fort_benning();
        let a = s.start_state(5);
        s.seed = 99;
        assert_eq!(s.start_state(5), a);
    }

    #[test]
    fn jitter_moves_each_vehicle_within_its_disk_differently_per_seed_and_repeatably() {
        let mut s = fort_benning();
        let slot = s.start_state(5);
        s.vehicles.formation.position_jitter_m = 2.0;
        s.vehicles.formation.speed_jitter_mps = 1.0;
        let a = s.start_state(5);
        assert_eq!(s.start_state(5), a, "same seed, same start");
        let offset = ((a.position_m[0] - slot.position_m[0]).powi(2)
            + (a.position_m[1] - slot.position_m[1]).powi(2))
        .sqrt();
        assert!(offset > 0.0 && offset <= 2.0, "{offset}");
        assert!((a.velocity_mps[0] - 10.0).abs() <= 1.0);
        assert_eq!(a.position_m[2], slot.position_m[2]);
        s.seed += 1;
        assert_ne!(s.start_state(5), a, "another seed, another start");
        s.seed -= 1;
        // Over the swarm the offsets fill the disk: none beyond it, not all at its rim.
        let offsets: Vec<f64> = (0..16)
            .map(|id| {
                let mut nominal = s.clone();
                nominal.vehicles.formation.position_jitter_m = 0.0;
                let (p, q) = (s.start_state(id).position_m, nominal.start_state(id).position_m);
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
            })
            .collect();
        assert!(offsets.iter().all(|&d| d <= 2.0));
        assert!(offsets.iter().any(|&d| d < 1.5));
    }

    #[test]
    fn a_radio_cell_holds_what_fits_sigma_min_apart_unless_the_file_says() {
        let mut s = fort_benning();
        // 30 m cells, σ_min 4 m: (30 / 4 + 1)² = 72.25 → 73; the 4 × 4 start needs only 32.
        assert_eq!(s.radio_cell_capacity(), 73);
        s.replanner.sigma_min_m = 15.0;
        // (30 / 15 + 1)² = 9, but the start puts all sixteen in a few cells: twice the densest.
        let densest = (0..16)
            .map(|id| super::radio_cell(s.start_state(id).position_m, 30.0))
            .fold(std::collections::BTreeMap::new(), |mut m, c| {
                *m.entry(c).or_insert(0u32) += 1;
                m
            })
            .into_values()
            .max()
            .expect("vehicles");
        assert_eq!(
            s.radio_cell_capacity(),
            (2 * densest).max(super::MIN_CELL_CAPACITY)
        );
        s.radio.cell_capacity = Some(5);
        assert_eq!(s.radio_cell_capacity(), 5);
    }
}
