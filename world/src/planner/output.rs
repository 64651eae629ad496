//! What the planner produces (the plan types, which `plan.json` carries, live in
//! `config::plan`) and the request for a leg from an arbitrary state.

pub use config::plan::{MissionPlan, TeamPlan, VehiclePlan};

/// A leg from an arbitrary state, e.g. a survivor taking over a lost vehicle's cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegRequest {
    /// Vehicle id.
    pub vehicle: u32,
    /// Designated cell to fly to.
    pub cell: u32,
    /// Where the vehicle is (m).
    pub from_m: [f64; 3],
    /// Its velocity (m/s): the leg starts at its component along the path.
    pub velocity_mps: [f64; 3],
    /// Simulated time the leg starts (s).
    pub start_time_s: f64,
}
