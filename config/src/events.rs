//! The kinds of event a run's `events.csv` lists, by the names it lists them with: the referee's
//! judgments and the world's actions. The world writes them; the pictures read them back.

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
    /// A vehicle was pushed away from a corridor mouth its reference led into (docs/COORDINATION.md).
    Pushed,
    /// A vehicle entered a corridor mouth before one whose reference was to enter first.
    Inversion,
    /// A vehicle stopped before arriving, after moving.
    StopAndGo,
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
            EventKind::Pushed => "pushed",
            EventKind::Inversion => "inversion",
            EventKind::StopAndGo => "stop_and_go",
        }
    }
}
