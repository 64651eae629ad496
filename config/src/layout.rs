//! Quantities derived from a scenario: start states, team membership, designated points.

use crate::scenario::{Scenario, TeamSpec};

/// A vehicle's state at the start of a mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartState {
    /// Position (m).
    pub position_m: [f64; 3],
    /// Velocity (m/s).
    pub velocity_mps: [f64; 3],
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
        StartState {
            position_m: [
                f.center_m[0] + along * forward[0] + across * left[0],
                f.center_m[1] + along * forward[1] + across * left[1],
                f.center_m[2],
            ],
            velocity_mps: [f.speed_mps * forward[0], f.speed_mps * forward[1], 0.0],
        }
    }

    /// The team of vehicle `id` and the member's index in it, if it has one.
    pub fn team_of(&self, id: u32) -> Option<(usize, usize)> {
        self.teams
            .iter()
            .enumerate()
            .find_map(|(t, team)| team.members.iter().position(|&m| m == id).map(|k| (t, k)))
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
