//! The events of a run, as the referee and the supervisor report them and `events.csv` lists
//! them.

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum EventKind {
    /// Two vehicle spheres met: centre distance under 2 × radius.
    VehicleCollision,
    /// A vehicle sphere met a building.
    BuildingCollision,
    /// A vehicle sphere met the ground: its centre lower than its radius.
    GroundCollision,
    /// Two vehicles came closer than σ_min.
    Conflict,
    /// A vehicle came within the arrival radius of its designated point.
    Arrival,
    /// A vehicle was declared lost.
    Lost,
    /// A vehicle was killed on purpose.
    Kill,
    /// A vehicle was restarted.
    Restart,
    /// A survivor took over a lost vehicle's cell.
    Reassignment,
    /// A vehicle's sensor detected an unmapped obstacle for the first time.
    Detection,
    /// A shared obstacle entered the world's map.
    Shared,
    /// A vehicle got a new global plan around an obstacle.
    Replan,
    /// A vehicle sphere met an unmapped obstacle or entered a threat's keep-out.
    ObstacleCollision,
}

impl EventKind {
    /// Name in `events.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::VehicleCollision => "vehicle_collision",
            EventKind::BuildingCollision => "building_collision",
            EventKind::GroundCollision => "ground_collision",
            EventKind::Conflict => "conflict",
            EventKind::Arrival => "arrival",
            EventKind::Lost => "lost",
            EventKind::Kill => "kill",
            EventKind::Restart => "restart",
            EventKind::Reassignment => "reassignment",
            EventKind::Detection => "detection",
            EventKind::Shared => "shared",
            EventKind::Replan => "replan",
            EventKind::ObstacleCollision => "obstacle_collision",
        }
    }
}

/// One event of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Simulated time (s).
    pub time_s: f64,
    /// What happened.
    pub kind: EventKind,
    /// The vehicle it happened to.
    pub vehicle: u32,
    /// The other vehicle of a pair event.
    pub other: Option<u32>,
    /// The distance that triggered it (m): separation, clearance or distance to the target.
    pub value_m: Option<f64>,
    /// Free text: a building's name, a cell, a reason.
    pub detail: String,
}
