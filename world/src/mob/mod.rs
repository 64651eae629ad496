//! The paper's "mob-like behaviour" (§III, Fig. 5), measured: at each corridor mouth on the
//! planned references, who entered in which order against the plan, how much time each vehicle
//! lost near the mouth against its reference, and how often one was pushed away from a mouth
//! it was about to enter; and, anywhere, how often a vehicle stopped and went again.
//!
//! A *corridor* is where a planned reference passes between walls closer together than
//! [`CorridorSettings::width_m`] (measured across the reference's heading at its altitude,
//! for at least [`CorridorSettings::min_length_m`]); its *mouth* is the point where the
//! reference enters it. Mouths of several vehicles within [`MobSettings::same_mouth_m`] of each
//! other are one mouth. Definitions of each figure are on [`MobMeter`]; docs/COORDINATION.md
//! says why they were chosen.

use config::wire::{TelemetrySample, VehicleMode};

use config::corridors::passed_mouth;
use config::corridors::planned_before;
pub use config::corridors::{CorridorSettings, PlannedEntry, planned_entries};

use crate::events::{EventKind, EventLog};
use config::{Map, ReferencePath};
use nalgebra::Vector3;
use serde::Serialize;

/// How corridors are found and mob events counted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MobSettings {
    /// What counts as a corridor.
    pub corridor: CorridorSettings,
    /// Mouths closer than this (horizontally, and within this in height) are one mouth (m).
    pub same_mouth_m: f64,
    /// A vehicle within this of a mouth is approaching it (m).
    pub approach_radius_m: f64,
    /// A vehicle has entered a mouth when within this of it, or half the corridor's width if
    /// wider (m).
    pub entry_radius_m: f64,
    /// Moving back this far from its closest approach to a mouth, while its reference leads
    /// in, is one push-away (m).
    pub push_m: f64,
    /// A vehicle slower than this after having been faster than [`MobSettings::go_mps`] has
    /// stopped (m/s).
    pub stop_mps: f64,
    /// See [`MobSettings::stop_mps`] (m/s).
    pub go_mps: f64,
}

impl Default for MobSettings {
    fn default() -> MobSettings {
        MobSettings {
            corridor: CorridorSettings::default(),
            same_mouth_m: 5.0,
            approach_radius_m: 15.0,
            entry_radius_m: 1.5,
            push_m: 1.0,
            stop_mps: 0.5,
            go_mps: 3.0,
        }
    }
}

/// One corridor mouth of the run.
pub use config::plan::Mouth;

/// One vehicle's way through one mouth.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Crossing {
    vehicle: u32,
    mouth: usize,
    planned_s: f64,
    /// When its reference came within the approach radius of the mouth (s).
    planned_approach_s: f64,
    /// When it came within the approach radius (s).
    approach_s: Option<f64>,
    /// When it entered (s).
    entered_s: Option<f64>,
    /// Its heading into the corridor (unit, horizontal).
    heading: [f64; 2],
    /// Its closest approach since the last push-away ended (m).
    closest_m: f64,
    /// While being pushed away: the farthest it got (m).
    pushed_to_m: Option<f64>,
}

/// A mob event of one tick, for the world's event log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MobEvent {
    /// `vehicle` moved `back_m` away from mouth `mouth` while its reference led in.
    Pushed {
        /// The vehicle.
        vehicle: u32,
        /// Index of the mouth in [`MobMeter::mouths`].
        mouth: usize,
        /// How far back from its closest approach (m).
        back_m: f64,
    },
    /// `vehicle` entered mouth `mouth` before `overtaken`, whose reference was to enter first.
    Inversion {
        /// The vehicle that entered.
        vehicle: u32,
        /// The one planned before it that had not entered.
        overtaken: u32,
        /// The mouth.
        mouth: usize,
    },
    /// `vehicle` stopped (before arriving) after moving.
    StopAndGo {
        /// The vehicle.
        vehicle: u32,
    },
}

/// Mob figures of one vehicle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct VehicleMob {
    /// Mouths it entered.
    pub entries: u32,
    /// Times it entered a mouth before a vehicle planned to enter first.
    pub overtook: u32,
    /// Times it was pushed away from a mouth.
    pub pushed_away: u32,
    /// Time lost near mouths against its reference (s).
    pub time_lost_s: f64,
    /// Stops before arriving.
    pub stop_and_go: u32,
}

/// The run's mob figures (`summary.json`'s `mob`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct MobSummary {
    /// Corridor mouths on the planned references.
    pub corridor_mouths: u32,
    /// Entries through them.
    pub entries: u32,
    /// Pairs that entered a mouth in the opposite order to their references.
    pub inversions: u32,
    /// Push-aways from mouths.
    pub pushed_away: u32,
    /// Time lost near mouths against the references, all vehicles (s).
    pub time_lost_s: f64,
    /// Stops before arriving, all vehicles.
    pub stop_and_go: u32,
}

/// Counts the mob at corridor mouths as the run goes.
///
/// - *Entry*: a vehicle enters a mouth when it is first past it along its reference's heading
///   into the corridor and within half the corridor's width (at least the entry radius) of it
///   across that heading (after having approached it).
/// - *Inversion*: when a vehicle enters, one for every vehicle whose reference enters the same
///   mouth earlier (by more than a tie, [`config::corridors::PLAN_TIE_S`]), that has approached
///   it and not entered yet (nor is lost): a vehicle about to enter, overtaken.
/// - *Time lost*: per entry, (entry − own approach) − (planned entry − reference's approach),
///   where an approach is the first instant within the approach radius; at least zero. A mouth
///   approached but never entered counts until the end of the run.
/// - *Pushed away*: while approaching and not yet entered, the vehicle is `push_m` farther from
///   the mouth than its closest approach and its reference is nearer the mouth than it is (or
///   already in). The push lasts until the vehicle turns back (`push_m` nearer than the
///   farthest it got); only then can another one start, from a new closest approach.
/// - *Stop-and-go*: a vehicle not yet arrived drops below `stop_mps` after being above `go_mps`.
#[derive(Debug, Clone)]
pub struct MobMeter {
    settings: MobSettings,
    mouths: Vec<Mouth>,
    crossings: Vec<Crossing>,
    references: Vec<Option<ReferencePath>>,
    per_vehicle: Vec<VehicleMob>,
    /// Whether each vehicle was last seen moving (above `go_mps`).
    moving: Vec<bool>,
    lost: Vec<bool>,
    inversions: u32,
    last_time_s: f64,
}

impl MobMeter {
    /// A meter for `vehicles` vehicles with no references yet.
    pub fn new(vehicles: usize, settings: MobSettings) -> MobMeter {
        MobMeter {
            settings,
            mouths: Vec::new(),
            crossings: Vec::new(),
            references: vec![None; vehicles],
            per_vehicle: vec![VehicleMob::default(); vehicles],
            moving: vec![false; vehicles],
            lost: vec![false; vehicles],
            inversions: 0,
            last_time_s: 0.0,
        }
    }

    /// Vehicle `id` follows `reference` from `from_s` on: its mouths not yet entered are
    /// found again on it.
    pub fn set_reference(&mut self, id: u32, reference: &ReferencePath, from_s: f64, map: &Map) {
        let Some(slot) = self.references.get_mut(id as usize) else {
            return;
        };
        *slot = Some(reference.clone());
        self.crossings
            .retain(|c| c.vehicle != id || c.entered_s.is_some());
        let radius_m = self.settings.approach_radius_m;
        for entry in planned_entries(reference, from_s, map, &self.settings.corridor) {
            let mouth = self.mouth_of(&entry);
            if self.crossings.iter().any(|c| c.vehicle == id && c.mouth == mouth) {
                continue;
            }
            let at = Vector3::from(self.mouths[mouth].at_m);
            // The reference's approach: the last instant before the entry it was outside.
            let mut planned_approach_s = entry.time_s;
            while planned_approach_s > reference.start_time_s.max(from_s)
                && (Vector3::from(reference.at(planned_approach_s - reference.step_s).0) - at).norm()
                    <= radius_m
            {
                planned_approach_s -= reference.step_s;
            }
            self.crossings.push(Crossing {
                vehicle: id,
                mouth,
                planned_s: entry.time_s,
                planned_approach_s,
                approach_s: None,
                entered_s: None,
                heading: entry.heading,
                closest_m: f64::INFINITY,
                pushed_to_m: None,
            });
        }
    }

    fn mouth_of(&mut self, entry: &PlannedEntry) -> usize {
        let same = self.settings.same_mouth_m;
        let p = Vector3::from(entry.at_m);
        let found = self.mouths.iter().position(|m| {
            let q = Vector3::from(m.at_m);
            (p - q).xy().norm() <= same && (p.z - q.z).abs() <= same
        });
        found.unwrap_or_else(|| {
            self.mouths.push(Mouth {
                at_m: entry.at_m,
                width_m: entry.width_m,
            });
            self.mouths.len() - 1
        })
    }

    /// Vehicle `id` is lost: it is waited for at no mouth.
    pub fn mark_lost(&mut self, id: u32) {
        if let Some(l) = self.lost.get_mut(id as usize) {
            *l = true;
        }
    }

    /// Vehicle `id` flies again (a replacement).
    pub fn revive(&mut self, id: u32) {
        if let Some(l) = self.lost.get_mut(id as usize) {
            *l = false;
        }
    }

    /// Takes one tick's ground truth; calls `event` for each mob event of the tick.
    pub fn observe_tick(&mut self, samples: &[TelemetrySample], mut event: impl FnMut(MobEvent)) {
        for s in samples {
            let i = s.id as usize;
            if i >= self.per_vehicle.len() {
                continue;
            }
            self.last_time_s = self.last_time_s.max(s.time_s);
            let speed = Vector3::from(s.velocity_mps).norm();
            let arrived = s.mode == VehicleMode::Arrived as u32;
            if speed > self.settings.go_mps {
                self.moving[i] = true;
            } else if speed < self.settings.stop_mps && self.moving[i] {
                self.moving[i] = false;
                if !arrived {
                    self.per_vehicle[i].stop_and_go += 1;
                    event(MobEvent::StopAndGo { vehicle: s.id });
                }
            }
            self.observe_crossings(s, &mut event);
        }
    }

    fn observe_crossings(&mut self, s: &TelemetrySample, event: &mut impl FnMut(MobEvent)) {
        let p = Vector3::from(s.position_m);
        for k in 0..self.crossings.len() {
            let c = self.crossings[k];
            if c.vehicle != s.id || c.entered_s.is_some() {
                continue;
            }
            let mouth = self.mouths[c.mouth];
            let at = Vector3::from(mouth.at_m);
            let d = (p - at).norm();
            if d > self.settings.approach_radius_m && c.approach_s.is_none() {
                continue;
            }
            let c = &mut self.crossings[k];
            c.approach_s.get_or_insert(s.time_s);
            // Entered: past the mouth along its heading into the corridor, and within the
            // corridor's width of the mouth across it.
            let half_width_m = self.settings.entry_radius_m.max(mouth.width_m / 2.0);
            if passed_mouth(mouth.at_m, c.heading, half_width_m, p)
                && (p.z - at.z).abs() <= self.settings.same_mouth_m
            {
                c.entered_s = Some(s.time_s);
                self.enter(k, event);
                continue;
            }
            let push_m = self.settings.push_m;
            if let Some(farthest_m) = c.pushed_to_m {
                // A push-away lasts until the vehicle turns back towards the mouth.
                if d <= farthest_m - push_m {
                    c.pushed_to_m = None;
                    c.closest_m = d;
                } else {
                    c.pushed_to_m = Some(farthest_m.max(d));
                }
                continue;
            }
            c.closest_m = c.closest_m.min(d);
            let reference_m = self.references[s.id as usize]
                .as_ref()
                .map_or(f64::INFINITY, |r| (Vector3::from(r.at(s.time_s).0) - at).norm());
            let led_in = reference_m < d || s.time_s >= c.planned_s;
            if led_in && d >= c.closest_m + push_m {
                c.pushed_to_m = Some(d);
                self.per_vehicle[s.id as usize].pushed_away += 1;
                event(MobEvent::Pushed {
                    vehicle: s.id,
                    mouth: c.mouth,
                    back_m: d - c.closest_m,
                });
            }
        }
    }

    fn enter(&mut self, k: usize, event: &mut impl FnMut(MobEvent)) {
        let c = self.crossings[k];
        let v = &mut self.per_vehicle[c.vehicle as usize];
        v.entries += 1;
        v.time_lost_s += time_lost_s(&c, c.entered_s.unwrap_or(c.planned_s));
        for other in &self.crossings {
            // The paper's mob: a vehicle about to enter (it has approached) is overtaken by one
            // planned after it. A leader still far back is not being mobbed, and a tie on the
            // plan gives no order to invert.
            let waiting = other.mouth == c.mouth
                && other.vehicle != c.vehicle
                && other.entered_s.is_none()
                && other.approach_s.is_some()
                && planned_before(other.planned_s, c.planned_s)
                && !self.lost[other.vehicle as usize];
            if waiting {
                self.inversions += 1;
                self.per_vehicle[c.vehicle as usize].overtook += 1;
                event(MobEvent::Inversion {
                    vehicle: c.vehicle,
                    overtaken: other.vehicle,
                    mouth: c.mouth,
                });
            }
        }
    }

    /// The corridor mouths found so far.
    pub fn mouths(&self) -> &[Mouth] {
        &self.mouths
    }

    /// Vehicle `id`'s figures, with the time lost at mouths approached and not entered.
    pub fn vehicle(&self, id: u32) -> VehicleMob {
        let mut v = self.per_vehicle.get(id as usize).copied().unwrap_or_default();
        v.time_lost_s += self
            .crossings
            .iter()
            .filter(|c| c.vehicle == id && c.entered_s.is_none() && c.approach_s.is_some())
            .map(|c| time_lost_s(c, self.last_time_s))
            .sum::<f64>();
        v
    }

    /// The run's figures so far.
    pub fn summary(&self) -> MobSummary {
        let mut s = MobSummary {
            corridor_mouths: self.mouths.len() as u32,
            inversions: self.inversions,
            ..MobSummary::default()
        };
        for id in 0..self.per_vehicle.len() as u32 {
            let v = self.vehicle(id);
            s.entries += v.entries;
            s.pushed_away += v.pushed_away;
            s.time_lost_s += v.time_lost_s;
            s.stop_and_go += v.stop_and_go;
        }
        s
    }
}

/// Time lost by crossing `c` if it ends (enters, or the run ends) at `end_s` (s), at least 0.
fn time_lost_s(c: &Crossing, end_s: f64) -> f64 {
    let Some(approach_s) = c.approach_s else {
        return 0.0;
    };
    ((end_s - approach_s) - (c.planned_s - c.planned_approach_s)).max(0.0)
}

/// The plan file of `plan`: the plan and its corridor mouths as the meter finds them at the
/// start of a run (what the world writes to `plan.json`).
pub fn plan_file(plan: config::plan::MissionPlan, map: &Map) -> config::plan::PlanFile {
    let mut meter = MobMeter::new(plan.vehicles.len(), MobSettings::default());
    for v in &plan.vehicles {
        meter.set_reference(v.id, &v.reference, 0.0, map);
    }
    let mouths = meter.mouths().to_vec();
    config::plan::PlanFile { plan, mouths }
}

/// Logs one mob event at `time_s`; the mouth is named by its position.
pub fn log_mob_event(log: &mut EventLog, mouths: &[Mouth], time_s: f64, e: MobEvent) {
    let at = |mouth: usize| {
        mouths.get(mouth).map_or(String::new(), |m| {
            format!(
                "mouth {mouth} at ({:.1}, {:.1}, {:.1})",
                m.at_m[0], m.at_m[1], m.at_m[2]
            )
        })
    };
    match e {
        MobEvent::Pushed {
            vehicle,
            mouth,
            back_m,
        } => log.note_distance(time_s, EventKind::Pushed, vehicle, None, back_m, &at(mouth)),
        MobEvent::Inversion {
            vehicle,
            overtaken,
            mouth,
        } => log.note(time_s, EventKind::Inversion, vehicle, Some(overtaken), &at(mouth)),
        MobEvent::StopAndGo { vehicle } => log.note(time_s, EventKind::StopAndGo, vehicle, None, ""),
    }
}
