//! Two choices of the replanner's `[replanner]` table that ablations switch: the input set and
//! how the plan keeps the ground, the band, the walls and the neighbours (re-exported by
//! [`crate::scenario`]).

use serde::{Deserialize, Serialize};

/// How the horizon problem keeps the ground, the altitude band, the walls and the neighbours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanConstraints {
    /// The safety filter's braking barriers as constraints of the horizon problem, solved by an
    /// augmented Lagrangian outer loop (docs/REPLANNER.md §7).
    #[default]
    Barriers,
    /// Penalties only: S(x), Eq. 7 and the contact term, as in the paper (for ablations).
    Penalties,
}

/// The replanner's input set U of Eq. 6.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputSetKind {
    /// What the tracking controller can follow: a horizontal disk from its tilt limit and a
    /// vertical interval (docs/REPLANNER.md §6).
    #[default]
    Tilt,
    /// The paper's box |a_i| ≤ max_accel_mps2 per axis (for ablations; a diagonal asks for
    /// √2 times the limit).
    Box,
}
