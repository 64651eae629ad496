//! What the planner produces: team commons, vehicle references, and the request for a
//! leg from an arbitrary state.

use config::ReferencePath;

/// A team's common reference: from the formation centroid to the split point.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamPlan {
    /// Index of the team in the scenario.
    pub team: usize,
    /// Team name.
    pub name: String,
    /// The common reference, from time 0.
    pub common: ReferencePath,
    /// Corner points of the common path (m).
    pub waypoints_m: Vec<[f64; 3]>,
    /// Time the team reaches its split point (s).
    pub split_time_s: f64,
    /// Speed at the split point (m/s).
    pub split_speed_mps: f64,
}

/// One vehicle's plan: its team's common part and its own leg, continuous in time.
#[derive(Debug, Clone, PartialEq)]
pub struct VehiclePlan {
    /// Vehicle id.
    pub id: u32,
    /// Index of its team.
    pub team: usize,
    /// Designated cell.
    pub cell: u32,
    /// Designated point (m).
    pub target_m: [f64; 3],
    /// The whole reference, common part and leg.
    pub reference: ReferencePath,
    /// Corner points of the leg, from its start to the designated point (m).
    pub leg_waypoints_m: Vec<[f64; 3]>,
    /// Time the leg starts (s): the split time, or the request's start time.
    pub leg_start_s: f64,
    /// Length of the whole reference (m).
    pub length_m: f64,
    /// Duration of the whole reference (s).
    pub duration_s: f64,
    /// Smallest clearance from any building along the reference (m); infinite when none
    /// lies within 30 m.
    pub min_clearance_m: f64,
    /// A* nodes expanded for the leg.
    pub expanded_nodes: usize,
}

/// The plan of a whole mission.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionPlan {
    /// One per scenario team, in scenario order.
    pub teams: Vec<TeamPlan>,
    /// One per vehicle, by id.
    pub vehicles: Vec<VehiclePlan>,
    /// A* nodes expanded over all searches.
    pub expanded_nodes: usize,
    /// Lattice nodes whose freeness was computed.
    pub tested_nodes: usize,
}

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
