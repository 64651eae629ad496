//! Why a plan could not be made: every error names the vehicle and cell, or the team.

use thiserror::Error;

/// Why a plan could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// A vehicle's goal cannot be reached through free space in its band.
    #[error("vehicle {vehicle} cannot reach cell {cell} at {goal_m:?}: {reason}")]
    Unreachable {
        /// Vehicle id.
        vehicle: u32,
        /// Designated cell.
        cell: u32,
        /// Designated point (m).
        goal_m: [f64; 3],
        /// A* nodes expanded before giving up (0 when an end has no free node near it).
        expanded_nodes: usize,
        /// What the search found.
        reason: String,
    },
    /// The search for a vehicle's leg expanded its whole node budget.
    #[error(
        "vehicle {vehicle}: the search for cell {cell} expanded its budget of {budget_nodes} nodes without reaching it"
    )]
    BudgetExhausted {
        /// Vehicle id.
        vehicle: u32,
        /// Designated cell.
        cell: u32,
        /// The budget (nodes).
        budget_nodes: usize,
    },
    /// A team's split point cannot be reached from its formation.
    #[error("team {team} cannot reach its split point {split_m:?}: {reason}")]
    SplitUnreachable {
        /// Team name.
        team: String,
        /// Split point (m).
        split_m: [f64; 3],
        /// What the search found.
        reason: String,
    },
    /// The vehicle is in no team, or the cell does not exist.
    #[error("vehicle {vehicle}: {reason}")]
    BadRequest {
        /// Vehicle id.
        vehicle: u32,
        /// What is wrong.
        reason: String,
    },
}
