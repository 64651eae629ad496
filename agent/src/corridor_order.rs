//! Corridor ordering among neighbours (issue 16; docs/COORDINATION.md): every vehicle
//! broadcasts, with its intent, the next corridor mouth on its plan and when the world's plan
//! enters it. At a mouth, a vehicle lets a neighbour near the same mouth go first when that
//! neighbour is planned to enter earlier (on a tie of the plan: when it is nearer the mouth),
//! holding its reference instead of pushing into the opening: the global plan's order, kept by
//! the vehicles themselves.
//!
//! No arbiter: each vehicle decides from what it hears within the sensing range. A neighbour
//! not heard for [`STALE_S`] is no contender, so a lost, late or killed neighbour is not waited
//! for; and a vehicle never waits at one mouth longer than [`MAX_YIELD_S`].

use config::corridors::{
    CorridorSettings, PlannedEntry, Rank, passed_mouth, planned_before, planned_entries,
};
use config::{Map, ReferencePath};
use nalgebra::Vector3;

use crate::neighbours::NeighbourTable;

/// A vehicle within this of its next mouth takes part in the ordering (m).
pub const APPROACH_RADIUS_M: f64 = 15.0;

/// Reaching a mouth: within half the corridor's width of it, or this if wider (m).
pub const ENTRY_RADIUS_M: f64 = 1.5;

/// The longest a vehicle holds its reference at one mouth (s): views of the neighbours that
/// disagree (loss, latency) can never hold it for good.
pub const MAX_YIELD_S: f64 = 6.0;

/// Two mouths closer than this are the same (m).
pub const SAME_MOUTH_M: f64 = 5.0;

/// A neighbour heard longer ago than this is no contender (s): a killed vehicle goes silent.
pub const STALE_S: f64 = 3.0;

/// One vehicle's corridor ordering: its mouths on the current plan and where it is among them.
#[derive(Debug, Clone)]
pub struct CorridorOrder {
    settings: CorridorSettings,
    /// The mouths of the current plan, in order.
    mouths: Vec<PlannedEntry>,
    /// The first mouth not yet passed.
    next: usize,
    /// How long it has held its reference at that mouth (s).
    yielded_s: f64,
    /// When the current plan from the world reaches the goal (s).
    goal_s: f64,
}

impl Default for CorridorOrder {
    fn default() -> CorridorOrder {
        CorridorOrder {
            settings: CorridorSettings::default(),
            mouths: Vec::new(),
            next: 0,
            yielded_s: 0.0,
            goal_s: 0.0,
        }
    }
}

impl CorridorOrder {
    /// Finds the mouths of a new plan from `from_s` on.
    pub fn new_plan(&mut self, reference: &ReferencePath, from_s: f64, map: &Map) {
        let waiting_at = self.next_mouth().map(|m| Vector3::from(m.at_m));
        self.mouths = planned_entries(reference, from_s, map, &self.settings);
        self.goal_s = reference.end_time_s();
        self.next = 0;
        // A new plan (a replan from where the vehicle was stuck) through the mouth it was
        // waiting at keeps the time already waited: the bound is per mouth, not per plan.
        let same =
            |m: &PlannedEntry| waiting_at.is_some_and(|w| (Vector3::from(m.at_m) - w).norm() <= SAME_MOUTH_M);
        if !self.mouths.first().is_some_and(same) {
            self.yielded_s = 0.0;
        }
    }

    /// When the current plan from the world reaches the goal (s; unchanged by pacing).
    pub fn goal_plan_s(&self) -> f64 {
        self.goal_s
    }

    /// Vehicle `id`'s rank under the current plan.
    pub fn rank(&self, id: u32) -> Rank {
        Rank {
            goal_plan_s: self.goal_s,
            id,
        }
    }

    /// The mouths of the current plan.
    pub fn mouths(&self) -> &[PlannedEntry] {
        &self.mouths
    }

    /// Moves on past the mouths the vehicle at `own_m` has passed; call it every tick (so the
    /// broadcast names the next mouth) when [`CorridorOrder::should_yield`] is not called.
    pub fn advance(&mut self, own_m: Vector3<f64>) {
        while let Some(m) = self.mouths.get(self.next) {
            if !passed(m, own_m) {
                break;
            }
            self.next += 1;
            self.yielded_s = 0.0;
        }
    }

    /// The next mouth not yet passed, with the time its plan from the world enters it.
    pub fn next_mouth(&self) -> Option<&PlannedEntry> {
        self.mouths.get(self.next)
    }

    /// Whether vehicle `own_id` at `own_m` should hold its reference for the tick of `tick_s`
    /// from `time_s`: it is approaching its next mouth, and a neighbour heard in `table` within
    /// the approach radius of the same mouth is planned to enter it earlier (on a tie of the
    /// plan: is nearer the mouth, then has the lower id). Moves on past passed mouths first
    /// ([`CorridorOrder::advance`]).
    pub fn should_yield(
        &mut self,
        time_s: f64,
        tick_s: f64,
        own_id: u32,
        own_m: Vector3<f64>,
        table: &NeighbourTable,
    ) -> bool {
        self.advance(own_m);
        let Some(mouth) = self.mouths.get(self.next) else {
            return false;
        };
        let at = Vector3::from(mouth.at_m);
        if (own_m - at).norm() > APPROACH_RADIUS_M || self.yielded_s >= MAX_YIELD_S {
            return false;
        }
        let own_s = mouth.time_s;
        let own = self.rank(own_id);
        let first = table.iter().any(|n| {
            let Some((their_mouth, their_s)) = n.next_mouth() else {
                return false;
            };
            let same = (their_mouth - at).norm() <= SAME_MOUTH_M;
            let their_d = (n.predicted_position_m(time_s) - at).norm();
            let fresh = n.age_s(time_s) <= STALE_S;
            let theirs = Rank {
                goal_plan_s: n.goal_plan_s().unwrap_or(-1.0),
                id: n.id,
            };
            // On a tie of the plan at the mouth, the coordination's rank decides.
            let tie = !planned_before(their_s, own_s) && !planned_before(own_s, their_s);
            let first = planned_before(their_s, own_s) || (tie && theirs.before(&own));
            same && their_d <= APPROACH_RADIUS_M && fresh && first
        });
        if first {
            self.yielded_s += tick_s;
        }
        first
    }
}

/// Whether `p` is past `mouth` along its heading into the corridor and within its width.
fn passed(mouth: &PlannedEntry, p: Vector3<f64>) -> bool {
    passed_mouth(
        mouth.at_m,
        mouth.heading,
        ENTRY_RADIUS_M.max(mouth.width_m / 2.0),
        p,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::Prediction;
    use config::scenario::{BuildingSpec, MapSpec};
    use config::wire::VehicleState;

    /// Two 40 m × 15 m blocks along x from 30 to 70 m with a 5 m alley between them at y = 50.
    fn alley() -> Map {
        let block = |name: &str, y: f64| BuildingSpec {
            name: name.into(),
            height_m: 10.0,
            footprint_m: None,
            center_m: Some([50.0, y]),
            size_m: Some([40.0, 15.0]),
        };
        Map::from_spec(&MapSpec {
            min_m: [-20.0, 0.0, 0.0],
            max_m: [120.0, 100.0, 30.0],
            buildings: vec![block("south", 40.0), block("north", 60.0)],
        })
    }

    /// East along y = 50 at 4 m from x = `x0_m` at 2 m/s, from time 0.
    fn eastwards(x0_m: f64) -> ReferencePath {
        ReferencePath {
            start_time_s: 0.0,
            step_s: 0.1,
            positions_m: (0..600).map(|k| [x0_m + 0.2 * k as f64, 50.0, 4.0]).collect(),
            velocities_mps: vec![[2.0, 0.0, 0.0]; 600],
        }
    }

    /// A table holding neighbour `id`, heard at `t_s` at `x_m` on the alley's line, whose plan
    /// enters the mouth at x = 30 at `plan_s` (negative: no mouth ahead).
    fn neighbour(id: u32, t_s: f64, x_m: f64, plan_s: f32) -> NeighbourTable {
        ranked_neighbour(id, t_s, x_m, plan_s, -1.0)
    }

    /// [`neighbour`] whose plan reaches its goal at `goal_s`.
    fn ranked_neighbour(id: u32, t_s: f64, x_m: f64, plan_s: f32, goal_s: f32) -> NeighbourTable {
        let mut table = NeighbourTable::new(5.0, Prediction::ConstantVelocity);
        table.hear(&VehicleState {
            sequence: 0,
            tick: (t_s * 50.0).round() as u64,
            time_s: t_s,
            position_m: [x_m, 50.0, 4.0],
            velocity_mps: [2.0, 0.0, 0.0],
            id,
            mode: 0,
            intent_m: config::wire::NO_INTENT,
            intent_step_ms: 0,
            goal_plan_s: goal_s,
            mouth_m: [30.25, 50.0, 4.0],
            mouth_plan_s: plan_s,
        });
        table
    }

    #[test]
    fn the_vehicle_planned_second_at_the_mouth_waits_for_the_first() {
        let map = alley();
        let mut order = CorridorOrder::default();
        // Own plan: the mouth (x ≈ 30) at 15 s.
        order.new_plan(&eastwards(0.0), 0.0, &map);
        assert_eq!(order.mouths().len(), 1);
        let own = Vector3::new(25.0, 50.0, 4.0);
        assert!(
            order.should_yield(10.0, 0.02, 7, own, &neighbour(3, 10.0, 20.0, 13.0)),
            "planned earlier: goes first"
        );
        assert!(
            !order.should_yield(10.0, 0.02, 7, own, &neighbour(3, 10.0, 28.0, 17.0)),
            "planned later: waits for us"
        );
        // A tie of the plan (within PLAN_TIE_S) goes by rank: the plan that reaches its goal
        // later (ours: 59.9 s) first, then the lower id; a neighbour that names no goal last.
        let tie = order.mouths()[0].time_s as f32 + 0.05;
        assert!(order.should_yield(10.0, 0.02, 2, own, &ranked_neighbour(3, 10.0, 22.0, tie, 70.0)));
        assert!(!order.should_yield(10.0, 0.02, 7, own, &ranked_neighbour(3, 10.0, 27.0, tie, 40.0)));
        assert!(order.should_yield(10.0, 0.02, 7, own, &ranked_neighbour(3, 10.0, 22.0, tie, 59.9)));
        assert!(!order.should_yield(10.0, 0.02, 2, own, &ranked_neighbour(3, 10.0, 22.0, tie, 59.9)));
        assert!(!order.should_yield(10.0, 0.02, 7, own, &neighbour(3, 10.0, 27.0, tie)));
        // Once past the mouth, nothing to wait for.
        let inside = Vector3::new(33.0, 50.0, 4.0);
        assert!(!order.should_yield(16.0, 0.02, 7, inside, &neighbour(3, 16.0, 28.0, 13.0)));
        assert!(order.next_mouth().is_none());
    }

    #[test]
    fn no_mouth_a_far_or_silent_neighbour_or_a_long_wait_is_no_reason_to_hold() {
        let map = alley();
        let mut order = CorridorOrder::default();
        order.new_plan(&eastwards(0.0), 0.0, &map);
        let own = Vector3::new(25.0, 50.0, 4.0);
        assert!(
            !order.should_yield(10.0, 0.02, 7, own, &neighbour(3, 10.0, 20.0, -1.0)),
            "no mouth ahead"
        );
        assert!(
            !order.should_yield(10.0, 0.02, 7, own, &neighbour(3, 10.0, 5.0, 13.0)),
            "25 m out: not about to enter"
        );
        // Heard 3.5 s ago, as a killed vehicle would be: no contender.
        assert!(!order.should_yield(10.0, 0.02, 7, own, &neighbour(3, 6.5, 13.0, 13.0)));
        // Far from the mouth ourselves: no ordering yet.
        let far = Vector3::new(5.0, 50.0, 4.0);
        assert!(!order.should_yield(10.0, 0.02, 7, far, &neighbour(3, 10.0, 20.0, 13.0)));
        // A neighbour that keeps its claim is waited for at most MAX_YIELD_S.
        let first = neighbour(3, 10.0, 20.0, 13.0);
        let held = (0..1000)
            .take_while(|_| order.should_yield(10.0, 0.02, 7, own, &first))
            .count();
        assert!((299..=301).contains(&held), "held {held} ticks of 20 ms");
    }
}
