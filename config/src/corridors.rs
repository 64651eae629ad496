//! Corridors on a planned reference: where it passes between walls closer together than a
//! corridor's width, and the mouths where it enters them. The world's mob meter and every
//! agent's corridor ordering find them the same way, so the rule lives here.

use nalgebra::{Vector2, Vector3};

use crate::{Map, ReferencePath};

/// What counts as a corridor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorridorSettings {
    /// Walls on both sides closer together than this make a corridor (m): the paper's 5 m
    /// alley is one, the 20 m streets of the generated towns are not.
    pub width_m: f64,
    /// The narrow part must last this long along the reference to count (m).
    pub min_length_m: f64,
}

impl Default for CorridorSettings {
    fn default() -> CorridorSettings {
        CorridorSettings {
            width_m: 10.0,
            min_length_m: 4.0,
        }
    }
}

/// Two planned entries into one mouth closer in time than this are a tie: the plan itself does
/// not order them (s). References that share their way through a mouth (two vehicles of one
/// team on the same route) enter it within one 0.1 s sample of each other; the rest is room
/// for rounding.
pub const PLAN_TIE_S: f64 = 0.15;

/// Whether a reference entering a mouth at `a_s` is planned to enter before one entering at
/// `b_s`: earlier by more than a tie ([`PLAN_TIE_S`]).
pub fn planned_before(a_s: f64, b_s: f64) -> bool {
    a_s < b_s - PLAN_TIE_S
}

/// A vehicle's place in the coordination's order of priority.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rank {
    /// When its plan from the world reaches its goal (s); negative: unknown.
    pub goal_plan_s: f64,
    /// Its id.
    pub id: u32,
}

impl Rank {
    /// Whether this vehicle comes before `other`: its plan reaches its goal later (by more than
    /// a tie, [`PLAN_TIE_S`]: the longer way still to go, so that the last arrival comes
    /// soonest), or the same and its id is lower. A rank without a goal comes last.
    pub fn before(&self, other: &Rank) -> bool {
        if planned_before(other.goal_plan_s, self.goal_plan_s) {
            return true;
        }
        if planned_before(self.goal_plan_s, other.goal_plan_s) {
            return false;
        }
        self.id < other.id
    }
}

/// How far across the heading the walls are looked for, in steps of this (m).
const RAY_STEP_M: f64 = 0.25;

/// Where one reference enters a corridor, and when it plans to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedEntry {
    /// The mouth (m).
    pub at_m: [f64; 3],
    /// The corridor's width there (m).
    pub width_m: f64,
    /// The reference's time at the mouth (s).
    pub time_s: f64,
    /// The reference's horizontal heading there (unit).
    pub heading: [f64; 2],
}

/// Whether horizontal position `p` has passed a mouth at `at_m`: past it along the heading into
/// the corridor (`heading`, unit) and within `half_width_m` of it across that heading.
pub fn passed_mouth(at_m: [f64; 3], heading: [f64; 2], half_width_m: f64, p: Vector3<f64>) -> bool {
    let offset = (p - Vector3::from(at_m)).xy();
    let heading = Vector2::from(heading);
    let along_m = offset.dot(&heading);
    along_m >= 0.0 && (offset - heading * along_m).norm() <= half_width_m
}

/// Distance from `p` to the first wall along horizontal direction `dir`, at `p`'s altitude,
/// within `max_m`.
fn wall_distance_m(map: &Map, p: Vector3<f64>, dir: Vector2<f64>, max_m: f64) -> Option<f64> {
    let steps = (max_m / RAY_STEP_M).ceil() as usize;
    (1..=steps)
        .map(|k| k as f64 * RAY_STEP_M)
        .find(|&s| map.building_at(p + Vector3::new(dir.x, dir.y, 0.0) * s).is_some())
}

/// The corridor entries of `reference` after `from_s`, in time order.
pub fn planned_entries(
    reference: &ReferencePath,
    from_s: f64,
    map: &Map,
    settings: &CorridorSettings,
) -> Vec<PlannedEntry> {
    let mut entries = Vec::new();
    // The narrow stretch being followed: where it began, how long it is so far, and whether it
    // began at `from_s` (already inside: no entry).
    let mut run: Option<(PlannedEntry, f64, bool)> = None;
    let mut last: Option<Vector3<f64>> = None;
    let mut first = true;
    for (k, (p, v)) in reference
        .positions_m
        .iter()
        .zip(&reference.velocities_mps)
        .enumerate()
    {
        let time_s = reference.start_time_s + k as f64 * reference.step_s;
        let p = Vector3::from(*p);
        let step_m = last.map_or(0.0, |q| (p - q).xy().norm());
        last = Some(p);
        let heading = Vector2::new(v[0], v[1]);
        let narrow = (time_s >= from_s && heading.norm() > 0.5)
            .then(|| {
                let d = heading.normalize();
                let left = Vector2::new(-d.y, d.x);
                let w = settings.width_m;
                Some(wall_distance_m(map, p, left, w)? + wall_distance_m(map, p, -left, w)?)
            })
            .flatten()
            .filter(|&w| w < settings.width_m);
        let considered = time_s >= from_s;
        match (narrow, &mut run) {
            (Some(width_m), None) => {
                let d = heading.normalize();
                let entry = PlannedEntry {
                    at_m: [p.x, p.y, p.z],
                    width_m,
                    time_s,
                    heading: [d.x, d.y],
                };
                run = Some((entry, 0.0, first));
            }
            (Some(_), Some((entry, length_m, inside))) => {
                *length_m += step_m;
                let long = *length_m >= settings.min_length_m;
                if long && !*inside && entries.last() != Some(&*entry) {
                    entries.push(*entry);
                }
            }
            (None, _) => run = None,
        }
        first &= !considered;
    }
    entries
}
