//! The run summary's counters summed over the vehicles' reports: solves by exit and safety
//! interventions by kind.

use serde::Serialize;

/// Replanner solves of all vehicles by how they stopped ([`config::wire::SOLVE_EXITS`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SolveExits {
    /// The optimality measure fell below the tolerance.
    pub converged: u64,
    /// The iteration cap was reached first.
    pub iteration_cap: u64,
    /// The wall-time budget ran out first (wall clock only).
    pub time_budget: u64,
    /// No step lowered the cost any more.
    pub stalled: u64,
}

impl SolveExits {
    /// Adds one agent's per-exit counts.
    pub fn add(&mut self, per_exit: &[u32; config::wire::SOLVE_EXIT_KINDS]) {
        let [a, b, c, d] = per_exit.map(u64::from);
        self.converged += a;
        self.iteration_cap += b;
        self.time_budget += c;
        self.stalled += d;
    }
}

/// Safety interventions of all vehicles by what the command would have broken
/// ([`config::summary::SAFETY_CAUSES`]); one intervention counts under every kind it broke.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SafetyCauses {
    /// A building's or a sensed obstacle's barrier.
    pub surfaces: u64,
    /// The ground's barrier.
    pub ground: u64,
    /// A neighbour's barrier.
    pub neighbours: u64,
}

impl SafetyCauses {
    /// Adds one agent's per-cause counts.
    pub fn add(&mut self, per_cause: &[u32; config::summary::SAFETY_CAUSE_KINDS]) {
        let [a, b, c] = per_cause.map(u64::from);
        self.surfaces += a;
        self.ground += b;
        self.neighbours += c;
    }
}
