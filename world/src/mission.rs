//! The mission manager: which vehicle flies to which cell, and what happens when one is lost.
//!
//! Reassignment rule (cell priority). A team lists its cells in priority order, first = most
//! important. When a member is lost, its cell is taken over only if it outranks the cell of
//! some surviving member of the same team; then the survivor holding the lowest-priority cell
//! gives that cell up and takes the lost one, and its new leg is planned from where it is. So
//! the most important cells stay covered as long as the team has members, and a loss costs
//! the team its least important cell. A lost vehicle whose cell ranks below every survivor's
//! leaves no reassignment. Survivors without a known position cannot be planned for and are
//! skipped.

use std::collections::BTreeMap;

use config::Scenario;

use crate::planner::{LegRequest, PlanError, Planner, VehiclePlan};

/// Where a vehicle is now: the input for planning its new leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurvivorState {
    /// Vehicle id.
    pub id: u32,
    /// Position (m).
    pub position_m: [f64; 3],
    /// Velocity (m/s).
    pub velocity_mps: [f64; 3],
}

/// One vehicle's current assignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellAssignment {
    /// Index of the team in the scenario.
    pub team: usize,
    /// Designated cell.
    pub cell: u32,
    /// Priority of the cell in its team: 0 is the most important.
    pub priority: usize,
    /// Designated point (m).
    pub target_m: [f64; 3],
    /// Increases with each new assignment of this vehicle, from 0.
    pub version: u64,
    /// Whether the vehicle has arrived at this cell.
    pub arrived: bool,
}

/// A survivor's new cell and leg after a loss.
#[derive(Debug, Clone, PartialEq)]
pub struct Reassignment {
    /// The lost vehicle.
    pub lost: u32,
    /// The survivor that takes over.
    pub vehicle: u32,
    /// The cell it gives up (now uncovered).
    pub from_cell: u32,
    /// The cell it takes over.
    pub to_cell: u32,
    /// Its new assignment.
    pub assignment: CellAssignment,
    /// Its new leg, from where it is.
    pub plan: VehiclePlan,
}

/// Assignments of live vehicles to designated cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    assignments: BTreeMap<u32, CellAssignment>,
    lost: Vec<u32>,
}

impl Mission {
    /// Every vehicle to the cell its team lists beside it.
    pub fn new(scenario: &Scenario) -> Mission {
        let mut assignments = BTreeMap::new();
        for (t, team) in scenario.teams.iter().enumerate() {
            for (k, (&id, &cell)) in team.members.iter().zip(&team.cells).enumerate() {
                if let Some(target_m) = scenario.designated_point(team, cell) {
                    assignments.insert(
                        id,
                        CellAssignment {
                            team: t,
                            cell,
                            priority: k,
                            target_m,
                            version: 0,
                            arrived: false,
                        },
                    );
                }
            }
        }
        Mission {
            assignments,
            lost: Vec::new(),
        }
    }

    /// The live vehicle's assignment.
    pub fn assignment(&self, id: u32) -> Option<&CellAssignment> {
        self.assignments.get(&id)
    }

    /// Live vehicles and their assignments, by id.
    pub fn assignments(&self) -> impl Iterator<Item = (u32, &CellAssignment)> {
        self.assignments.iter().map(|(&id, a)| (id, a))
    }

    /// Lost vehicles, in the order they were lost.
    pub fn lost(&self) -> &[u32] {
        &self.lost
    }

    /// Records that a live vehicle reached its current cell.
    pub fn record_arrival(&mut self, id: u32) {
        if let Some(a) = self.assignments.get_mut(&id) {
            a.arrived = true;
        }
    }

    /// Cells whose live holder has arrived, ascending.
    pub fn cells_covered(&self) -> Vec<u32> {
        let mut cells: Vec<u32> = self
            .assignments
            .values()
            .filter(|a| a.arrived)
            .map(|a| a.cell)
            .collect();
        cells.sort_unstable();
        cells
    }

    /// A replacement for lost vehicle `id` joins at `from_m` at `time_s`: it takes the
    /// highest-priority cell of its team that no live vehicle holds, with a leg planned from
    /// where it is. `Ok(None)` when `id` is not lost or its team has no uncovered cell.
    pub fn rejoin(
        &mut self,
        scenario: &Scenario,
        planner: &mut Planner,
        id: u32,
        from_m: [f64; 3],
        velocity_mps: [f64; 3],
        time_s: f64,
    ) -> Result<Option<(CellAssignment, VehiclePlan)>, PlanError> {
        let Some(at) = self.lost.iter().position(|&l| l == id) else {
            return Ok(None);
        };
        let Some((t, _)) = scenario.team_of(id) else {
            return Ok(None);
        };
        let team = &scenario.teams[t];
        let held: Vec<u32> = self
            .assignments
            .values()
            .filter(|a| a.team == t)
            .map(|a| a.cell)
            .collect();
        let Some((priority, &cell)) = team.cells.iter().enumerate().find(|(_, c)| !held.contains(c)) else {
            return Ok(None);
        };
        let Some(target_m) = scenario.designated_point(team, cell) else {
            return Ok(None);
        };
        let plan = planner.plan_leg(&LegRequest {
            vehicle: id,
            cell,
            from_m,
            velocity_mps,
            start_time_s: time_s,
        })?;
        // Versions only grow, so the replacement never mistakes an old assignment for its own.
        let version = self.assignments.values().map(|a| a.version).max().unwrap_or(0) + 1;
        let assignment = CellAssignment {
            team: t,
            cell,
            priority,
            target_m,
            version,
            arrived: false,
        };
        self.lost.remove(at);
        self.assignments.insert(id, assignment);
        Ok(Some((assignment, plan)))
    }

    /// Handles the loss of vehicle `id`: applies the cell-priority rule (module doc) and plans
    /// the survivor's new leg from its state at `time_s`. `Ok(None)` when nothing changes.
    pub fn on_vehicle_lost(
        &mut self,
        planner: &mut Planner,
        id: u32,
        survivors: &[SurvivorState],
        time_s: f64,
    ) -> Result<Option<Reassignment>, PlanError> {
        let Some(lost) = self.assignments.remove(&id) else {
            return Ok(None);
        };
        self.lost.push(id);
        // The survivor of the team holding the lowest-priority cell (ties cannot occur: one
        // cell per member); only survivors whose state is known can be replanned.
        let taker = survivors
            .iter()
            .filter(|s| s.id != id)
            .filter_map(|s| self.assignments.get(&s.id).map(|a| (s, a)))
            .filter(|(_, a)| a.team == lost.team && a.priority > lost.priority)
            .max_by_key(|(s, a)| (a.priority, std::cmp::Reverse(s.id)));
        let Some((state, held)) = taker else {
            return Ok(None);
        };
        let (state, held) = (*state, *held);
        let plan = planner.plan_leg(&LegRequest {
            vehicle: state.id,
            cell: lost.cell,
            from_m: state.position_m,
            velocity_mps: state.velocity_mps,
            start_time_s: time_s,
        })?;
        let assignment = CellAssignment {
            team: lost.team,
            cell: lost.cell,
            priority: lost.priority,
            target_m: lost.target_m,
            version: held.version + 1,
            arrived: false,
        };
        self.assignments.insert(state.id, assignment);
        Ok(Some(Reassignment {
            lost: id,
            vehicle: state.id,
            from_cell: held.cell,
            to_cell: lost.cell,
            assignment,
            plan,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use config::Map;
    use std::path::PathBuf;

    fn fort_benning() -> (Scenario, Map) {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
        let s = config::load_scenario(&path).expect("scenario loads");
        let map = Map::from_spec(&s.map);
        (s, map)
    }

    fn state(id: u32, at: [f64; 3]) -> SurvivorState {
        SurvivorState {
            id,
            position_m: at,
            velocity_mps: [0.0; 3],
        }
    }

    #[test]
    fn lost_courtyard_vehicle_is_replaced_by_the_holder_of_the_lowest_priority_cell() {
        let (s, map) = fort_benning();
        let mut planner = Planner::new(&s, &map, Default::default());
        let mut mission = Mission::new(&s);
        assert_eq!(mission.assignment(0).map(|a| a.cell), Some(75));
        // Team A: members [0, 4, 1, 5, 8, 12], cells [75, 86, 73, 91, 98, 59]; 12 holds 59.
        let survivors: Vec<SurvivorState> = [4, 1, 5, 8, 12]
            .iter()
            .map(|&id| state(id, [60.0, 100.0 + id as f64, 4.0]))
            .collect();
        let r = mission
            .on_vehicle_lost(&mut planner, 0, &survivors, 25.0)
            .expect("plans")
            .expect("cell 75 outranks cell 59");
        assert_eq!((r.lost, r.vehicle, r.from_cell, r.to_cell), (0, 12, 59, 75));
        assert_eq!(r.assignment.version, 1);
        assert_eq!(r.plan.reference.start_time_s, 25.0);
        assert_eq!(*r.plan.reference.positions_m.last().unwrap(), [90.0, 150.0, 4.0]);
        assert_eq!(mission.assignment(12).map(|a| a.cell), Some(75));
        assert_eq!(mission.assignment(0), None);
        assert_eq!(mission.lost(), &[0]);
    }

    #[test]
    fn lost_vehicle_with_the_lowest_priority_cell_leaves_no_reassignment() {
        let (s, map) = fort_benning();
        let mut planner = Planner::new(&s, &map, Default::default());
        let mut mission = Mission::new(&s);
        let survivors: Vec<SurvivorState> = [0, 4, 1, 5, 8]
            .iter()
            .map(|&id| state(id, [60.0, 100.0, 4.0]))
            .collect();
        let r = mission
            .on_vehicle_lost(&mut planner, 12, &survivors, 25.0)
            .expect("no planning needed");
        assert_eq!(r, None);
        assert_eq!(
            mission.on_vehicle_lost(&mut planner, 12, &survivors, 26.0),
            Ok(None)
        );
    }

    #[test]
    fn cells_covered_counts_arrived_live_holders_only() {
        let (s, _) = fort_benning();
        let mut mission = Mission::new(&s);
        assert!(mission.cells_covered().is_empty());
        mission.record_arrival(9);
        mission.record_arrival(3);
        assert_eq!(mission.cells_covered(), vec![25, 68]);
    }
}
