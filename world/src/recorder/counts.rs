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
        use config::summary::{SAFETY_GROUND, SAFETY_NEIGHBOURS, SAFETY_SURFACES};
        self.surfaces += u64::from(per_cause[SAFETY_SURFACES]);
        self.ground += u64::from(per_cause[SAFETY_GROUND]);
        self.neighbours += u64::from(per_cause[SAFETY_NEIGHBOURS]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_names_each_cause_as_the_wire_counts_it() {
        let mut causes = SafetyCauses::default();
        causes.add(&[1, 20, 300]);
        let json = serde_json::to_value(causes).expect("serialises");
        let mut keys: Vec<&str> = json
            .as_object()
            .expect("an object")
            .keys()
            .map(String::as_str)
            .collect();
        let mut names = config::summary::SAFETY_CAUSES.to_vec();
        keys.sort();
        names.sort();
        assert_eq!(keys, names);
        for (i, name) in config::summary::SAFETY_CAUSES.iter().enumerate() {
            assert_eq!(json[name], [1, 20, 300][i], "{name}");
        }
    }
}
