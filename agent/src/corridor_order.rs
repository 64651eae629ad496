//! Corridor ordering among neighbours (issue 16; docs/COORDINATION.md): at the mouth of a
//! corridor on its reference, a vehicle lets a neighbour go first when that neighbour's shared
//! intent reaches the mouth earlier than its own plan does (ties to the lower id), holding its
//! reference instead of pushing into the opening.
//!
//! No arbiter: each vehicle decides from the intents it hears. A neighbour without an intent, or
//! with one older than the intent's span, is no contender, so a lost, late or killed
//! neighbour is not waited for; and a vehicle never waits at one mouth longer than
//! [`MAX_YIELD_S`].

use config::corridors::{CorridorSettings, PlannedEntry, planned_entries};
use config::{Map, ReferencePath};
use nalgebra::{Vector2, Vector3};

use crate::neighbours::NeighbourTable;

/// A vehicle within this of its next mouth takes part in the ordering (m).
pub const APPROACH_RADIUS_M: f64 = 15.0;

/// Reaching a mouth: within half the corridor's width of it, or this if wider (m).
pub const ENTRY_RADIUS_M: f64 = 1.5;

/// Two arrivals closer in time than this are a tie, broken by the lower id (s).
pub const TIE_S: f64 = 0.1;

/// The longest a vehicle holds its reference at one mouth (s): views of the neighbours that
/// disagree (loss, latency) can never hold it for good.
pub const MAX_YIELD_S: f64 = 6.0;

/// Step of the search for when a predicted path reaches a mouth (s).
const SEARCH_STEP_S: f64 = 0.1;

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
}

impl Default for CorridorOrder {
    fn default() -> CorridorOrder {
        CorridorOrder {
            settings: CorridorSettings::default(),
            mouths: Vec::new(),
            next: 0,
            yielded_s: 0.0,
        }
    }
}

impl CorridorOrder {
    /// Finds the mouths of a new plan from `from_s` on.
    pub fn new_plan(&mut self, reference: &ReferencePath, from_s: f64, map: &Map) {
        self.mouths = planned_entries(reference, from_s, map, &self.settings);
        self.next = 0;
        self.yielded_s = 0.0;
    }

    /// The mouths of the current plan.
    pub fn mouths(&self) -> &[PlannedEntry] {
        &self.mouths
    }

    /// Whether vehicle `own_id` at `own_m` should hold its reference for the tick of `tick_s`
    /// from `time_s`: it is approaching its next mouth and a neighbour in `table` reaches the
    /// mouth first by its intent. `own_at` is where the vehicle's own plan puts it at a time,
    /// up to `own_span_s` ahead.
    #[allow(clippy::too_many_arguments)]
    pub fn should_yield(
        &mut self,
        time_s: f64,
        tick_s: f64,
        own_id: u32,
        own_m: Vector3<f64>,
        own_at: impl Fn(f64) -> Vector3<f64>,
        own_span_s: f64,
        table: &NeighbourTable,
    ) -> bool {
        while let Some(m) = self.mouths.get(self.next) {
            if !passed(m, own_m) {
                break;
            }
            self.next += 1;
            self.yielded_s = 0.0;
        }
        let Some(mouth) = self.mouths.get(self.next) else {
            return false;
        };
        let at = Vector3::from(mouth.at_m);
        if (own_m - at).norm() > APPROACH_RADIUS_M || self.yielded_s >= MAX_YIELD_S {
            return false;
        }
        let own_eta = reach_time_s(mouth, time_s, time_s + own_span_s, own_at);
        let first = table.iter().filter(|n| n.has_intent()).any(|n| {
            // An intent is good until its last point; a stale one is no contender.
            let until_s = n.time_s + n.intent_span_s();
            let Some(eta) = reach_time_s(mouth, time_s, until_s, |t| n.predicted_position_m(t)) else {
                return false;
            };
            match own_eta {
                None => true,
                Some(own) => eta < own - TIE_S || ((eta - own).abs() <= TIE_S && n.id < own_id),
            }
        });
        if first {
            self.yielded_s += tick_s;
        }
        first
    }
}

/// Whether `p` is past `mouth` along its heading into the corridor and within its width.
fn passed(mouth: &PlannedEntry, p: Vector3<f64>) -> bool {
    let offset = (p - Vector3::from(mouth.at_m)).xy();
    let heading = Vector2::from(mouth.heading);
    let along_m = offset.dot(&heading);
    along_m >= 0.0 && (offset - heading * along_m).norm() <= half_width_m(mouth)
}

fn half_width_m(mouth: &PlannedEntry) -> f64 {
    ENTRY_RADIUS_M.max(mouth.width_m / 2.0)
}

/// The first time in `now_s`..`until_s` at which the path `at` comes within the mouth's half
/// width of it (searched every [`SEARCH_STEP_S`]).
fn reach_time_s(
    mouth: &PlannedEntry,
    now_s: f64,
    until_s: f64,
    at: impl Fn(f64) -> Vector3<f64>,
) -> Option<f64> {
    if until_s < now_s {
        return None;
    }
    let target = Vector3::from(mouth.at_m);
    let steps = ((until_s - now_s) / SEARCH_STEP_S).floor() as usize;
    (0..=steps)
        .map(|k| now_s + k as f64 * SEARCH_STEP_S)
        .find(|&t| (at(t) - target).norm() <= half_width_m(mouth))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::Prediction;
    use config::scenario::{BuildingSpec, MapSpec};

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

    /// A table holding neighbour `id` at `x_m` on the alley's line at time `t_s`, flying east
    /// at 2 m/s with that as its intent (points 0.5 s apart), or without an intent.
    fn neighbour(id: u32, t_s: f64, x_m: f64, with_intent: bool) -> NeighbourTable {
        let mut table = NeighbourTable::new(5.0, Prediction::Intent);
        let intent = [1.0f32, 2.0, 3.0, 4.0].map(|k| [x_m as f32 + k, 50.0, 4.0]);
        let step_ms = if with_intent { 500 } else { 0 };
        let (p, v) = (Vector3::new(x_m, 50.0, 4.0), Vector3::new(2.0, 0.0, 0.0));
        table.update_with_intent(id, t_s, p, v, &intent, step_ms);
        table
    }

    #[test]
    fn the_vehicle_the_intents_put_second_at_the_mouth_waits_for_the_first() {
        let map = alley();
        let mut order = CorridorOrder::default();
        order.new_plan(&eastwards(0.0), 0.0, &map);
        assert_eq!(order.mouths().len(), 1);
        // Own vehicle 5 m before the mouth (x ≈ 30), its plan at 2 m/s: reaches it in about 1.25 s.
        let own = |t: f64| Vector3::new(25.0 + 2.0 * (t - 10.0), 50.0, 4.0);
        let ahead = neighbour(3, 10.0, 28.0, true);
        assert!(
            order.should_yield(10.0, 0.02, 7, own(10.0), own, 3.0, &ahead),
            "a neighbour nearer the mouth goes first"
        );
        let behind = neighbour(3, 10.0, 22.0, true);
        assert!(
            !order.should_yield(10.0, 0.02, 7, own(10.0), own, 3.0, &behind),
            "one farther back waits for us"
        );
        // A tie goes to the lower id.
        let level = neighbour(3, 10.0, 25.0, true);
        assert!(order.should_yield(10.0, 0.02, 7, own(10.0), own, 3.0, &level));
        assert!(!order.should_yield(10.0, 0.02, 2, own(10.0), own, 3.0, &level));
    }

    #[test]
    fn no_intent_a_stale_one_or_a_long_wait_is_no_reason_to_hold() {
        let map = alley();
        let mut order = CorridorOrder::default();
        order.new_plan(&eastwards(0.0), 0.0, &map);
        let own = |t: f64| Vector3::new(25.0 + 2.0 * (t - 10.0), 50.0, 4.0);
        assert!(!order.should_yield(
            10.0,
            0.02,
            7,
            own(10.0),
            own,
            3.0,
            &neighbour(3, 10.0, 28.0, false)
        ));
        // Heard 2.5 s ago: its intent (2 s) has run out, as a killed vehicle's would.
        assert!(!order.should_yield(10.0, 0.02, 7, own(10.0), own, 3.0, &neighbour(3, 7.5, 28.0, true)));
        // Far from the mouth: no ordering yet.
        let far = |t: f64| Vector3::new(5.0 + 2.0 * (t - 10.0), 50.0, 4.0);
        assert!(!order.should_yield(
            10.0,
            0.02,
            7,
            far(10.0),
            far,
            3.0,
            &neighbour(3, 10.0, 28.0, true)
        ));
        // A neighbour that keeps claiming the mouth is waited for at most MAX_YIELD_S.
        let ahead = neighbour(3, 10.0, 28.0, true);
        let held = (0..1000)
            .take_while(|_| order.should_yield(10.0, 0.02, 7, own(10.0), own, 3.0, &ahead))
            .count();
        assert!((299..=301).contains(&held), "held {held} ticks of 20 ms");
    }
}
