//! The planner's knobs and the values chosen for them.

/// Knobs of the planner; [`PlannerSettings::default`] documents the chosen values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerSettings {
    /// Clearance kept beyond the vehicle radius (m).
    pub margin_m: f64,
    /// Lattice spacing along every axis (m).
    pub resolution_m: f64,
    /// Extra clearance of lattice nodes so every 18-connected move keeps radius + margin (m).
    pub lattice_allowance_m: f64,
    /// Extra clearance of checked samples so the pieces between them keep radius + margin (m).
    pub sample_allowance_m: f64,
    /// Most nodes one A* search may expand.
    pub node_budget: usize,
    /// How far around the cells' extent the band holds (m).
    pub town_margin_m: f64,
    /// Straight flight along the formation heading before the common path turns (s).
    pub lead_in_s: f64,
    /// Longest distance from a corner at which its rounding starts (m).
    pub max_blend_m: f64,
    /// Level straight run on each side of a split point, along the common's last heading, so
    /// common and legs join without a corner (m).
    pub split_run_m: f64,
    /// Lattice nodes searched around an off-lattice start or goal, per axis.
    pub snap_reach_nodes: i32,
    /// Below this clearance the speed is `narrow_speed_mps` (m).
    pub narrow_clearance_m: f64,
    /// Speed in narrow passages (m/s).
    pub narrow_speed_mps: f64,
    /// From this clearance on the cruise speed applies (m).
    pub open_clearance_m: f64,
    /// Share of the vehicle's acceleration limit the reference may use.
    pub accel_fraction: f64,
    /// Time step of the reference paths (s).
    pub step_s: f64,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        PlannerSettings {
            // 1 m radius + 0.5 m leaves 5 − 2 × 1.5 = 2 m of the 5 m alley for the centre.
            margin_m: 0.5,
            resolution_m: 1.0,
            // Nodes 1.7 m clear: a 5 m corridor keeps a 1.6 m wide strip of them, which
            // always holds a whole-metre node whatever the corridor's alignment.
            lattice_allowance_m: 0.2,
            sample_allowance_m: 0.01,
            node_budget: 400_000,
            town_margin_m: config::layout::TOWN_MARGIN_M,
            lead_in_s: 2.0,
            max_blend_m: 6.0,
            split_run_m: 10.0,
            snap_reach_nodes: 2,
            narrow_clearance_m: 3.0,
            narrow_speed_mps: 4.0,
            open_clearance_m: 6.0,
            // Half the vehicle's limit: the tracking controller keeps the other half.
            accel_fraction: 0.5,
            step_s: 0.1,
        }
    }
}
