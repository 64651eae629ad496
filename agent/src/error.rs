//! Typed errors of the agent library.

use thiserror::Error;

/// What can go wrong when building or running one vehicle's agent.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AgentError {
    /// The scenario's horizon does not fit the fixed-capacity arrays.
    #[error("replanner horizon {horizon} exceeds the supported maximum {max}; lower [replanner] horizon")]
    HorizonTooLong {
        /// Requested horizon N.
        horizon: u32,
        /// Largest supported N.
        max: usize,
    },
    /// The horizon is zero or the prediction step is not positive.
    #[error("replanner horizon must be >= 1 and dt_s > 0 (got horizon {horizon}, dt_s {dt_s})")]
    InvalidHorizon {
        /// Requested horizon N.
        horizon: u32,
        /// Requested prediction step (s).
        dt_s: f64,
    },
    /// The vehicle id is outside the scenario's fleet.
    #[error("vehicle id {id} is not in the scenario (count {count})")]
    UnknownVehicle {
        /// Requested id.
        id: u32,
        /// Number of vehicles in the scenario.
        count: u32,
    },
    /// The optimiser reported a numerical failure (non-finite cost or gradient).
    #[error("replanner solve failed: {reason}")]
    SolveFailed {
        /// What the optimiser said.
        reason: String,
    },
}
