//! Corridor ordering among neighbours (issue 16; docs/COORDINATION.md): every vehicle
//! broadcasts, with its intent, the next corridor mouth on its plan and when it expects to
//! enter it (the world's plan, delayed by the pacing so far). Each mouth is a sequence of
//! slots: a vehicle keeps its own entry at least one *headway* after that of every neighbour
//! heard going to the same mouth that is to enter before it (earlier by more than a tie; on a
//! tie, the one that ranks first). The headway is what its own plan takes to fly the planning
//! separation past the mouth, plus an allowance for the one ahead trailing its reference, so
//! the one behind enters as the one ahead has cleared the opening. A vehicle late for its slot
//! paces its reference, spread over the time until it comes within the approach radius: it
//! queues on the way instead of pushing at the opening.
//!
//! No arbiter: each vehicle decides from what it hears within the sensing range. A neighbour
//! not heard for [`STALE_S`] is no contender, so a lost, late or killed neighbour is not waited
//! for; and a vehicle never waits for one mouth longer than [`MAX_YIELD_S`] in all.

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

/// A mouth on the plan, with what its slot needs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slot {
    /// The plan's entry into the mouth.
    entry: PlannedEntry,
    /// When the plan comes within [`APPROACH_RADIUS_M`] of the mouth (s).
    approach_s: f64,
    /// What the plan takes from the mouth to the spacing past it (s).
    headway_s: f64,
}

/// One vehicle's corridor ordering: its mouths on the current plan and where it is among them.
#[derive(Debug, Clone)]
pub struct CorridorOrder {
    settings: CorridorSettings,
    /// How far past a mouth the vehicle ahead must be before the next enters (m).
    spacing_m: f64,
    /// How much later than it claims the vehicle ahead may get there (s).
    allowance_s: f64,
    /// The mouths of the current plan, in order.
    mouths: Vec<Slot>,
    /// The first mouth not yet passed.
    next: usize,
    /// How long it has held its reference at that mouth (s).
    yielded_s: f64,
    /// When the current plan from the world reaches the goal (s).
    goal_s: f64,
}

impl CorridorOrder {
    /// An ordering that lets the vehicle ahead get `spacing_m` past a mouth before entering,
    /// allowing for it to get there up to `allowance_s` later than it claims.
    pub fn new(spacing_m: f64, allowance_s: f64) -> CorridorOrder {
        CorridorOrder {
            settings: CorridorSettings::default(),
            spacing_m,
            allowance_s,
            mouths: Vec::new(),
            next: 0,
            yielded_s: 0.0,
            goal_s: 0.0,
        }
    }

    /// Finds the mouths of a new plan from `from_s` on.
    pub fn new_plan(&mut self, reference: &ReferencePath, from_s: f64, map: &Map) {
        let waiting_at = self.next_mouth().map(|m| Vector3::from(m.at_m));
        let (spacing_m, allowance_s) = (self.spacing_m, self.allowance_s);
        self.mouths = planned_entries(reference, from_s, map, &self.settings)
            .into_iter()
            .map(|entry| slot(reference, entry, spacing_m, allowance_s))
            .collect();
        self.goal_s = reference.end_time_s();
        self.next = 0;
        // A new plan (a replan from where the vehicle was stuck) through the mouth it was
        // waiting at keeps the time already waited: the bound is per mouth, not per plan.
        let same =
            |m: &PlannedEntry| waiting_at.is_some_and(|w| (Vector3::from(m.at_m) - w).norm() <= SAME_MOUTH_M);
        if !self.mouths.first().is_some_and(|m| same(&m.entry)) {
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
    pub fn mouths(&self) -> impl ExactSizeIterator<Item = &PlannedEntry> {
        self.mouths.iter().map(|m| &m.entry)
    }

    /// Moves on past the mouths the vehicle at `own_m` has passed; call it every tick (so the
    /// broadcast names the next mouth) when [`CorridorOrder::hold_fraction`] is not called.
    pub fn advance(&mut self, own_m: Vector3<f64>) {
        while let Some(m) = self.mouths.get(self.next) {
            if !passed(&m.entry, own_m) {
                break;
            }
            self.next += 1;
            self.yielded_s = 0.0;
        }
    }

    /// The next mouth not yet passed, with the time its plan from the world enters it.
    pub fn next_mouth(&self) -> Option<&PlannedEntry> {
        self.mouths.get(self.next).map(|m| &m.entry)
    }

    /// The next mouth's headway: what the plan takes from the mouth to the spacing past it,
    /// plus the allowance (s).
    pub fn next_headway_s(&self) -> Option<f64> {
        self.mouths.get(self.next).map(|m| m.headway_s)
    }

    /// How much of the tick of `tick_s` from `time_s` vehicle `own_id` at `own_m`, its
    /// reference delayed `delay_s` so far, should hold its reference for its slot at the next
    /// mouth (0: none, 1: the whole tick). Its entry is late for the slot when a neighbour heard
    /// in `table`, going to the same mouth, is to enter before it (earlier by more than a tie;
    /// on a tie, it ranks first) and less than a headway earlier. The missing time is spread
    /// over what is left until the reference comes within the approach radius; inside it the
    /// reference holds the whole tick. Moves on past passed mouths first
    /// ([`CorridorOrder::advance`]).
    pub fn hold_fraction(
        &mut self,
        time_s: f64,
        tick_s: f64,
        own_id: u32,
        own_m: Vector3<f64>,
        delay_s: f64,
        table: &NeighbourTable,
    ) -> f64 {
        self.advance(own_m);
        let Some(&mouth) = self.mouths.get(self.next) else {
            return 0.0;
        };
        if self.yielded_s >= MAX_YIELD_S {
            return 0.0;
        }
        let at = Vector3::from(mouth.entry.at_m);
        let own_s = mouth.entry.time_s + delay_s;
        let own = self.rank(own_id);
        let late_s = table
            .iter()
            .filter_map(|n| {
                let (their_mouth, their_s) = n.next_mouth()?;
                let same = (their_mouth - at).norm() <= SAME_MOUTH_M;
                let fresh = n.age_s(time_s) <= STALE_S;
                let theirs = Rank {
                    goal_plan_s: n.goal_plan_s().unwrap_or(-1.0),
                    id: n.id,
                };
                // On a tie of the expected entries, the coordination's rank decides.
                let tie = !planned_before(their_s, own_s) && !planned_before(own_s, their_s);
                let first = planned_before(their_s, own_s) || (tie && theirs.before(&own));
                (same && fresh && first).then_some(their_s + mouth.headway_s - own_s)
            })
            .fold(0.0, f64::max);
        if late_s <= 0.0 {
            return 0.0;
        }
        let to_approach_s = mouth.approach_s + delay_s - time_s;
        let fraction = if to_approach_s > tick_s {
            (late_s / to_approach_s).min(1.0)
        } else {
            1.0
        };
        self.yielded_s += fraction * tick_s;
        fraction
    }
}

/// The slot of `entry` on `reference`: when the reference comes within the approach radius, and
/// the headway: what the reference takes from the mouth to `spacing_m` past it (horizontally),
/// plus `allowance_s`.
fn slot(reference: &ReferencePath, entry: PlannedEntry, spacing_m: f64, allowance_s: f64) -> Slot {
    let at = Vector3::from(entry.at_m);
    let from = |t: f64| (Vector3::from(reference.at(t).0) - at).xy().norm();
    let step = reference.step_s;
    let mut approach_s = entry.time_s;
    while approach_s > reference.start_time_s && from(approach_s - step) <= APPROACH_RADIUS_M {
        approach_s -= step;
    }
    let mut past_s = entry.time_s;
    while past_s < reference.end_time_s() && from(past_s) < spacing_m {
        past_s += step;
    }
    Slot {
        entry,
        approach_s,
        headway_s: past_s - entry.time_s + allowance_s,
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
    fn the_vehicle_entering_second_keeps_a_headway_behind_the_first() {
        let map = alley();
        let mut order = CorridorOrder::new(8.0, 0.0);
        // Own plan: the mouth (x ≈ 30) at about 15 s, within 15 m of it from about 7.6 s, and
        // 8 m past it 4 s after entering.
        order.new_plan(&eastwards(0.0), 0.0, &map);
        assert_eq!(order.mouths().len(), 1);
        let own_s = order.next_mouth().unwrap().time_s;
        let headway = order.next_headway_s().unwrap();
        assert!((headway - 4.0).abs() <= 0.15, "headway {headway}");
        let own = Vector3::new(25.0, 50.0, 4.0);
        let hold = |order: &mut CorridorOrder, t: f64, id: u32, delay: f64, n: &NeighbourTable| {
            order.hold_fraction(t, 0.02, id, own, delay, n)
        };
        // Inside the approach radius a late slot holds the whole tick.
        let earlier = |s: f64| neighbour(3, 10.0, 20.0, (own_s - s) as f32);
        assert_eq!(hold(&mut order, 10.0, 7, 0.0, &earlier(2.0)), 1.0, "2 s earlier");
        assert_eq!(hold(&mut order, 10.0, 7, 0.0, &earlier(headway - 0.5)), 1.0);
        assert_eq!(
            hold(&mut order, 10.0, 7, 0.0, &earlier(headway + 0.1)),
            0.0,
            "a headway ahead"
        );
        assert_eq!(
            hold(&mut order, 10.0, 7, 0.0, &earlier(-2.0)),
            0.0,
            "later: waits for us"
        );
        // Delayed 2 s already, the slot 2 s after theirs is only late by the headway's rest.
        assert_eq!(hold(&mut order, 10.0, 7, headway - 2.0, &earlier(2.0)), 0.0);
        // Before the approach the missing time is spread until the reference gets there.
        let approach_s = 7.6;
        let spread = hold(&mut order, 2.0, 7, 0.0, &earlier(2.0));
        let expected = (headway - 2.0) / (approach_s - 2.0);
        assert!((spread - expected).abs() < 0.03, "{spread} against {expected}");
        // A tie of the expected entries (within PLAN_TIE_S) goes by rank: the plan that reaches
        // its goal later (ours: 59.9 s) first, then the lower id; a neighbour that names no goal
        // last.
        let tie = own_s as f32 + 0.05;
        let ranked = |goal: f32| ranked_neighbour(3, 10.0, 22.0, tie, goal);
        assert_eq!(hold(&mut order, 10.0, 2, 0.0, &ranked(70.0)), 1.0);
        assert_eq!(hold(&mut order, 10.0, 7, 0.0, &ranked(40.0)), 0.0);
        assert_eq!(hold(&mut order, 10.0, 7, 0.0, &ranked(59.9)), 1.0);
        assert_eq!(hold(&mut order, 10.0, 2, 0.0, &ranked(59.9)), 0.0);
        assert_eq!(
            hold(&mut order, 10.0, 7, 0.0, &neighbour(3, 10.0, 27.0, tie)),
            0.0
        );
        // Once past the mouth, nothing to wait for.
        let inside = Vector3::new(33.0, 50.0, 4.0);
        let n = earlier(2.0);
        assert_eq!(order.hold_fraction(16.0, 0.02, 7, inside, 0.0, &n), 0.0);
        assert!(order.next_mouth().is_none());
    }

    #[test]
    fn no_mouth_a_silent_neighbour_or_a_long_wait_is_no_reason_to_hold() {
        let map = alley();
        let mut order = CorridorOrder::new(8.0, 1.0);
        order.new_plan(&eastwards(0.0), 0.0, &map);
        let own = Vector3::new(25.0, 50.0, 4.0);
        let own_s = order.next_mouth().unwrap().time_s as f32;
        let hold =
            |order: &mut CorridorOrder, n: &NeighbourTable| order.hold_fraction(10.0, 0.02, 7, own, 0.0, n);
        assert_eq!(
            hold(&mut order, &neighbour(3, 10.0, 20.0, -1.0)),
            0.0,
            "no mouth ahead"
        );
        // Heard 3.5 s ago, as a killed vehicle would be: no contender.
        assert_eq!(hold(&mut order, &neighbour(3, 6.5, 13.0, own_s - 2.0)), 0.0);
        // A neighbour that keeps its claim is waited for at most MAX_YIELD_S.
        let first = neighbour(3, 10.0, 20.0, own_s - 2.0);
        let held = (0..1000).take_while(|_| hold(&mut order, &first) > 0.0).count();
        assert!((299..=301).contains(&held), "held {held} ticks of 20 ms");
    }
}
