//! The scenario file schema: what a user writes in TOML, exactly as it is parsed.
//!
//! Every struct denies unknown fields so a typo is an error, not a silently ignored option.
//! Units are in the field names (SI, right-handed ENU: x east, y north, z up).

use serde::{Deserialize, Serialize};

/// A whole scenario: map, cells, vehicles, teams, radio, replanner, clock and mission end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used in run summaries.
    pub name: String,
    /// Seed of every random choice in a run (radio impairments, random kills).
    #[serde(default = "crate::scenario_defaults::default_seed")]
    pub seed: u64,
    /// The known building map.
    pub map: MapSpec,
    /// The numbered cells that partition the area.
    pub cells: CellGrid,
    /// The vehicles: size, limits and start formation.
    pub vehicles: VehicleSpec,
    /// The teams: members, altitude band, designated cells, split point.
    pub teams: Vec<TeamSpec>,
    /// The state broadcast between vehicles.
    #[serde(default)]
    pub radio: RadioSpec,
    /// The model predictive replanner run on every vehicle.
    #[serde(default)]
    pub replanner: ReplannerSpec,
    /// How simulated time advances.
    #[serde(default)]
    pub clock: ClockSpec,
    /// When a mission ends.
    #[serde(default)]
    pub mission: MissionSpec,
    /// The vehicles' onboard obstacle sensor and whether they share what it sees.
    #[serde(default)]
    pub sensing: SensingSpec,
    /// The safety filter between each vehicle's replanner and its controller.
    #[serde(default)]
    pub safety: SafetySpec,
    /// Obstacles the map does not hold: unmapped buildings, pop-up threats, moving vehicles.
    /// Only the world knows them; a vehicle learns of one only by sensing it or being told.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleSpec>,
}

/// The safety filter between the replanner and the tracking controller (docs/REPLANNER.md §6):
/// a braking-aware control barrier on the commanded acceleration that keeps every vehicle out
/// of buildings, the ground and sensed obstacles (first) and apart from its neighbours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetySpec {
    /// Whether the filter acts (false only for ablations: the crowd can then override walls).
    pub enabled: bool,
    /// Clearance the filter keeps beyond the vehicle radius (and beyond two radii from a
    /// neighbour) (m).
    pub margin_m: f64,
    /// Reaction lag between a commanded and a flown acceleration (s).
    pub lag_s: f64,
    /// Class-K gain α of ḣ ≥ −α h: how fast a barrier may be approached (1/s).
    pub rate_ps: f64,
    /// Share of the acceleration the controller can deliver along a surface normal that the
    /// filter counts on for braking (0..1].
    pub braking_share: f64,
}

impl Default for SafetySpec {
    fn default() -> SafetySpec {
        SafetySpec {
            enabled: true,
            margin_m: 0.3,
            lag_s: 0.4,
            rate_ps: 1.0,
            braking_share: 0.75,
        }
    }
}

pub use crate::replanner_choices::{InputSetKind, PlanConstraints};

/// The onboard obstacle sensor (paper §II-B: a laser range finder) and the cooperative map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensingSpec {
    /// Range within which an obstacle's nearest surface is detected (m).
    pub range_m: f64,
    /// Horizontal field of regard centred on the direction of flight (deg); 360 sees all round.
    pub field_of_regard_deg: f64,
    /// Standard deviation of the reported obstacle position (m); 0 is exact.
    pub noise_m: f64,
    /// Whether vehicles share what they sense with neighbours in range and with the world,
    /// which then updates its map and replans the vehicles affected.
    pub share: bool,
}

impl Default for SensingSpec {
    fn default() -> SensingSpec {
        SensingSpec {
            range_m: 30.0,
            field_of_regard_deg: 360.0,
            noise_m: 0.0,
            share: true,
        }
    }
}

/// What an unmapped obstacle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// A fixed object missing from the map: a building, a crane, a tree.
    Static,
    /// A threat that appears at `appear_s` with a keep-out radius.
    Popup,
    /// An object moving along `path_m` at `speed_mps`: a ground vehicle, an aircraft.
    Moving,
}

/// The solid an obstacle occupies (vertical prism from `base_m` to `height_m`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleShape {
    /// An axis-aligned box of `size_m`.
    Box,
    /// A vertical cylinder of `radius_m`.
    Cylinder,
}

/// One obstacle the map does not hold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Name shown in events, tables and pictures.
    pub name: String,
    /// Static, pop-up threat or moving.
    pub kind: ObstacleKind,
    /// Box or cylinder.
    pub shape: ObstacleShape,
    /// Centre of the footprint (m); for a moving obstacle, where it is at `appear_s`.
    pub center_m: [f64; 2],
    /// East-west and north-south size of a box (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 2]>,
    /// Radius of a cylinder, or a threat's keep-out radius (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<f64>,
    /// Bottom of the solid above the ground (m).
    #[serde(default)]
    pub base_m: f64,
    /// Top of the solid above the ground (m).
    pub height_m: f64,
    /// When it appears (s); before that it is not there.
    #[serde(default)]
    pub appear_s: f64,
    /// Waypoints a moving obstacle drives through after `center_m` (m).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub path_m: Vec<[f64; 2]>,
    /// Speed along the path (m/s); it stops at the last waypoint.
    #[serde(default)]
    pub speed_mps: f64,
}

/// Bounds of the simulated volume and the buildings in it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// South-west-bottom corner of the simulated volume (m).
    pub min_m: [f64; 3],
    /// North-east-top corner of the simulated volume (m).
    pub max_m: [f64; 3],
    /// The buildings, each a prism over a footprint (none: open air).
    #[serde(default)]
    pub buildings: Vec<BuildingSpec>,
}

/// One building: a vertical prism from the ground to `height_m` over a footprint.
///
/// Give either `footprint_m` (a simple polygon, counter-clockwise or clockwise) or a box as
/// `center_m` + `size_m` (axis-aligned), never both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuildingSpec {
    /// Name shown in tables, pictures and error messages.
    pub name: String,
    /// Roof height above the ground (m).
    pub height_m: f64,
    /// Footprint polygon vertices (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub footprint_m: Option<Vec<[f64; 2]>>,
    /// Centre of an axis-aligned box footprint (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center_m: Option<[f64; 2]>,
    /// East-west and north-south size of a box footprint (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 2]>,
}

/// A regular grid of numbered square cells; cell 1 is the south-west one, numbers run east
/// along a row, then north row by row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellGrid {
    /// South-west corner of cell 1 (m).
    pub origin_m: [f64; 2],
    /// Side of one square cell (m).
    pub size_m: f64,
    /// Cells along x (east).
    pub columns: u32,
    /// Cells along y (north).
    pub rows: u32,
}

/// The vehicles of the swarm; all alike.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// Number of vehicles; their ids are 0..count.
    pub count: u32,
    /// Radius of the sphere that contains a vehicle with its rotor (m).
    pub radius_m: f64,
    /// Cruise speed along the reference path (m/s).
    pub cruise_speed_mps: f64,
    /// Horizontal speed limit (m/s).
    pub max_speed_mps: f64,
    /// Vertical speed limit (m/s).
    pub max_climb_mps: f64,
    /// Acceleration limit per axis (m/s²).
    pub max_accel_mps2: f64,
    /// Where the vehicles start.
    pub formation: FormationSpec,
    /// Explicit start positions, one per vehicle in id order (m), hovering; when given they
    /// replace the formation's places (benchmarks such as the antipodal crossing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub starts_m: Option<Vec<[f64; 3]>>,
}

/// A rectangular start formation; vehicle ids run along a rank (across the heading), then rank
/// by rank from the front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationSpec {
    /// Centre of the formation (m).
    pub center_m: [f64; 3],
    /// Vehicles across the heading in one rank.
    pub columns: u32,
    /// Ranks along the heading.
    pub rows: u32,
    /// Distance between neighbouring vehicles (m).
    pub spacing_m: f64,
    /// Direction of flight, counter-clockwise from east (deg).
    pub heading_deg: f64,
    /// Initial speed along the heading (m/s).
    pub speed_mps: f64,
    /// Each vehicle starts displaced from its formation slot by up to this, horizontally, in a
    /// direction and by an amount drawn from the run seed (m); 0: exactly on the slot.
    #[serde(default)]
    pub position_jitter_m: f64,
    /// Each vehicle's start speed differs from `speed_mps` by up to ± this, drawn from the run
    /// seed (m/s); 0: every vehicle at `speed_mps`.
    #[serde(default)]
    pub speed_jitter_mps: f64,
}

/// Where a team flies relative to the roofs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AltitudeBand {
    /// Between the buildings, under the roof line.
    BelowRoofLine,
    /// Over the roof line ([`crate::Map::roof_line_m`]), going around the towers above it.
    AboveRoofs,
}

/// One team: its members fly one common reference to the split, then each its own leg.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamSpec {
    /// Team name ("A", "B", ...).
    pub name: String,
    /// Below the roof line or above the roofs.
    pub band: AltitudeBand,
    /// Lowest altitude of the band (m).
    pub altitude_min_m: f64,
    /// Highest altitude of the band (m).
    pub altitude_max_m: f64,
    /// Vehicle ids in the team, in priority order.
    pub members: Vec<u32>,
    /// Designated cell of each member, same order; the order is also the cells' priority.
    pub cells: Vec<u32>,
    /// End of the team's common reference, where members take their own legs (m).
    pub split_m: [f64; 3],
}

/// The inter-vehicle state broadcast and its impairments (applied by the receiver).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RadioSpec {
    /// Period of each vehicle's state broadcast (ms).
    pub broadcast_period_ms: u32,
    /// A broadcast is heard only within this distance (m).
    pub sensing_range_m: f64,
    /// Fixed delivery latency (ms).
    #[serde(default)]
    pub latency_ms: u32,
    /// Uniform extra delay on top of the latency, up to this much (ms).
    #[serde(default)]
    pub jitter_ms: u32,
    /// Probability that one message is lost (the long-run rate, when losses come in bursts).
    #[serde(default)]
    pub loss_probability: f64,
    /// Mean length of a burst of lost messages (Gilbert–Elliott channel); 0 or 1 means
    /// independent losses.
    #[serde(default)]
    pub burst_length: f64,
    /// Most vehicles one radio cell may hold at once: its iceoryx2 service is sized for this,
    /// not for the swarm, and a cell that holds more stops the run. Derived from the start
    /// formation when left out ([`crate::layout::radio_cell_capacity`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell_capacity: Option<u32>,
}

/// How an agent predicts its neighbours over the horizon.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NeighbourPrediction {
    /// Eq. 8: constant velocity from the last report.
    #[default]
    ConstantVelocity,
    /// A constant-velocity Kalman filter on the reports.
    Kalman,
    /// The last reported position, held.
    HoldLast,
    /// The neighbour's shared intent (its plan's positions ahead), shifted by the report's
    /// age; constant velocity beyond it or without one.
    Intent,
}

/// Which optimiser solves the replanning problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// The paper's projected gradient descent on the input box.
    ProjectedGradient,
    /// PANOC from optimization_engine, fed the same cost and gradient.
    Panoc,
    /// Projected Gauss-Newton with a Riccati step over the horizon (docs/REPLANNER.md §7).
    GaussNewton,
}

/// When the collision penalty P(x, η) of Eq. 7 is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PenaltyGate {
    /// Everywhere: keep as far from obstacles as possible (§II-B case 1).
    Always,
    /// Only closer than σ_min: arbitrarily close as long as no conflict (§II-B case 2).
    SigmaMin,
}

/// The model predictive replanner (paper §II-A), its weights and its budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplannerSpec {
    /// Prediction step (s).
    pub dt_s: f64,
    /// Horizon length N (steps).
    pub horizon: u32,
    /// Replan period (ms); a multiple of the clock tick.
    pub period_ms: u32,
    /// Q on position error, per axis.
    pub q_position: [f64; 3],
    /// Q on velocity error, per axis.
    pub q_velocity: [f64; 3],
    /// R on the acceleration command, per axis.
    pub r_accel: [f64; 3],
    /// Weight of S(x), the penalty on states outside the allowed set.
    pub s_weight: f64,
    /// Terminal weight F, a multiple of Q.
    pub terminal_weight: f64,
    /// G of Eq. 7 for other vehicles, per axis (1/m²).
    pub vehicle_g: [f64; 3],
    /// ε of Eq. 7 for other vehicles.
    pub vehicle_epsilon: f64,
    /// G of Eq. 7 for building walls, per axis (1/m²).
    pub wall_g: [f64; 3],
    /// ε of Eq. 7 for building walls.
    pub wall_epsilon: f64,
    /// Distance from a wall beyond which its P(x, η) is off (m), so walls can be strong where
    /// they matter without bending paths in open streets.
    pub wall_influence_m: f64,
    /// Weight of the contact penalty that keeps the vehicle's hull out of buildings and sensed
    /// obstacles, which Eq. 7 alone (bounded) cannot guarantee under a crowd's push (1/m²);
    /// 0 turns it off.
    pub contact_weight: f64,
    /// Clearance beyond the vehicle radius inside which the contact penalty acts (m).
    pub contact_margin_m: f64,
    /// Minimum safety distance σ_min between vehicles (m).
    pub sigma_min_m: f64,
    /// When P(x, η) is active.
    pub gate: PenaltyGate,
    /// How neighbours are predicted over the horizon.
    #[serde(default)]
    pub prediction: NeighbourPrediction,
    /// Which optimiser.
    pub solver: SolverKind,
    /// The input set the plan is optimised over.
    #[serde(default)]
    pub input_set: InputSetKind,
    /// Whether the ground, band and walls are constraints of the plan or only penalties.
    #[serde(default)]
    pub constraints: PlanConstraints,
    /// Each neighbour's predicted track is displaced this far to the left of the relative
    /// velocity, so a head-on pair passes on the right (m; 0 disables it).
    pub pass_right_bias_m: f64,
    /// Weight of the line of sight to the neighbour in the side the bias takes (m/s): a pair
    /// stopped face to face, whose relative velocity is noise, still passes on the right
    /// (docs/REPLANNER.md §7). 0, the default, turns it off and is left out of a written
    /// scenario.
    #[serde(default, skip_serializing_if = "crate::scenario_defaults::is_zero")]
    pub pass_right_sight_mps: f64,
    /// Position error beyond which the tracking pull grows linearly (pseudo-Huber) instead of
    /// quadratically (m); [`QUADRATIC_TRACKING_BEYOND_M`] or more is the paper's quadratic.
    pub tracking_linear_beyond_m: f64,
    /// How much faster than the reference's planned speed the plan may fly (m/s; absent: off;
    /// docs/REPLANNER.md §7). Left out of a written scenario when off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub catch_up_mps: Option<f64>,
    /// Coordination (docs/COORDINATION.md): hold at a corridor mouth for a neighbour planned
    /// first; under `intent`, plan around the intents of neighbours ranked before this one only.
    /// Left out of a written scenario when off, so files written before it read the same.
    #[serde(default, skip_serializing_if = "crate::scenario_defaults::is_false")]
    pub corridor_order: bool,
    /// Solve again at the next control step after a solve that stopped at the iteration cap
    /// (docs/REPLANNER.md §7). Left out of a written scenario when off.
    #[serde(default, skip_serializing_if = "crate::scenario_defaults::is_false")]
    pub resume_capped_solves: bool,
    /// Guard each pair of horizon steps (k − 1, k) with the wall planes found around step
    /// k − 1 of the warm start, as the safety filter sees a surface from the state it filters;
    /// off, around step k (docs/REPLANNER.md §7). Left out of a written scenario when off.
    #[serde(default, skip_serializing_if = "crate::scenario_defaults::is_false")]
    pub walls_from_step_start: bool,
    /// Iteration cap of one solve.
    pub max_iterations: u32,
    /// Wall-time budget of one solve (ms).
    pub time_budget_ms: f64,
}

/// A `tracking_linear_beyond_m` at or beyond this is the paper's quadratic tracking term (m).
pub const QUADRATIC_TRACKING_BEYOND_M: f64 = 1e6;

/// Lockstep (deterministic, as fast as possible) or wall-clock pacing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockMode {
    /// The world issues ticks; every live agent steps once per tick.
    Lockstep,
    /// Every agent paces itself on the monotonic clock.
    Wall,
}

impl ClockMode {
    /// The mode's name in scenario files and on command lines.
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Lockstep => "lockstep",
            ClockMode::Wall => "wall",
        }
    }
}

/// How simulated time advances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClockSpec {
    /// Lockstep or wall.
    pub mode: ClockMode,
    /// One simulation tick (ms).
    pub tick_ms: u32,
}

/// When a mission ends and what counts as arrived.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionSpec {
    /// A vehicle has arrived when its centre is this close to its designated point (m).
    pub arrival_radius_m: f64,
    /// The mission ends at this simulated time at the latest (s).
    pub time_limit_s: f64,
}
