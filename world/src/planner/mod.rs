//! The offline global planner (paper Fig. 2, upper layer): one common reference per team
//! from its formation centroid to its split point, then a leg per vehicle to its designated
//! point, each clear of the buildings by the vehicle radius plus a margin, kept to the team's
//! altitude band inside the town, and timed into a [`config::ReferencePath`].
//!
//! A leg is: snap both ends to the free-space lattice, A* between them (from the goal, so a
//! walled-in goal is found out after expanding only its own pocket), line-of-sight
//! shortcutting, corner rounding, then the speed profile.
//!
//! The search and the shortcuts minimise flight time, not length: each metre counts as many
//! times as the speed profile's limit at its clearance is below cruise speed
//! ([`SpeedLimits::slowdown`]). A route so keeps to the middle of a street where that lets
//! the reference fly faster, and hugs a wall only where the way round is slower.

mod error;
mod lattice;
mod output;
mod plan;
mod search;
mod settings;
mod shortcut;
mod timing;

pub use error::PlanError;
pub use lattice::{BandRegion, FreeSpaceLattice, Node};
pub use output::{LegRequest, MissionPlan, TeamPlan, VehiclePlan};
pub use plan::Planner;
pub use settings::PlannerSettings;
pub use shortcut::{CHECK_STEP_M, PathCheck};
pub use timing::{SpeedLimits, TimedCurve};

use config::{Map, Scenario};

/// Plans every team's common reference and every vehicle's leg with default settings.
pub fn plan_scenario(scenario: &Scenario, map: &Map) -> Result<MissionPlan, PlanError> {
    Planner::new(scenario, map, PlannerSettings::default()).plan_scenario()
}

/// Plans one vehicle's leg from an arbitrary state (reallocation after a loss), default settings.
pub fn plan_leg(scenario: &Scenario, map: &Map, request: &LegRequest) -> Result<VehiclePlan, PlanError> {
    Planner::new(scenario, map, PlannerSettings::default()).plan_leg(request)
}
