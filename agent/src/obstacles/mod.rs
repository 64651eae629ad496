//! The agent's local obstacle map: what its own sensor detected and what neighbours in range
//! shared, each checked before use, predicted forward in time (paper Eq. 8) for the replanner.
//!
//! The agent never reads the scenario's obstacles (the world strips them from the brief); an
//! obstacle enters this set only through a detection whose solid lies within the sensor's
//! range of the vehicle, or through a neighbour's report heard within the radio range.

pub mod intake;

use config::ReferencePath;
use config::obstacles::{Solid, kind_of, reported_solid};
use config::scenario::ObstacleKind;
use config::wire::ObstacleReport;
use nalgebra::{Vector2, Vector3};

/// Obstacles one agent can hold (the scenario's limit).
pub const MAX_KNOWN_OBSTACLES: usize = config::obstacles::MAX_OBSTACLES;

/// A moving obstacle not detected for this long is dropped: its prediction is no longer worth
/// avoiding (s).
pub const MOVING_EXPIRY_S: f64 = 3.0;

/// How a detection or a shared report was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Learned {
    /// An obstacle this agent did not know.
    New,
    /// A newer view of one it knew.
    Updated,
    /// Refused, and why.
    Refused(&'static str),
}

/// One obstacle the agent knows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnownObstacle {
    /// The latest report of it.
    pub report: ObstacleReport,
    /// Static, pop-up threat or moving.
    pub kind: ObstacleKind,
    /// Whether this agent already asked the world to plan around it on the current plan.
    pub asked: bool,
}

impl KnownObstacle {
    /// Its solid predicted at `time_s`: moving ones at constant velocity from the last report.
    pub fn solid_at(&self, time_s: f64) -> Solid {
        let solid = reported_solid(&self.report);
        if self.kind == ObstacleKind::Moving {
            let dt = (time_s - self.report.time_s).max(0.0);
            solid.moved(Vector2::from(self.report.velocity_mps) * dt)
        } else {
            solid
        }
    }
}

/// The local obstacle map of one agent: fixed capacity, no allocation after creation.
#[derive(Debug, Clone)]
pub struct ObstacleSet {
    known: [Option<KnownObstacle>; MAX_KNOWN_OBSTACLES],
}

impl Default for ObstacleSet {
    fn default() -> ObstacleSet {
        ObstacleSet {
            known: [None; MAX_KNOWN_OBSTACLES],
        }
    }
}

fn plausible(r: &ObstacleReport) -> Result<ObstacleKind, &'static str> {
    let finite = r.time_s.is_finite()
        && r.center_m
            .iter()
            .chain(&r.velocity_mps)
            .chain(&r.half_size_m)
            .all(|v| v.is_finite())
        && r.base_m.is_finite()
        && r.top_m.is_finite()
        && r.range_m.is_finite()
        && r.observer_m.iter().all(|v| v.is_finite());
    if !finite {
        return Err("not finite");
    }
    if r.track as usize >= MAX_KNOWN_OBSTACLES {
        return Err("bad track");
    }
    if r.half_size_m.iter().any(|h| *h <= 0.0) || r.top_m <= r.base_m {
        return Err("empty solid");
    }
    kind_of(r.kind).ok_or("bad kind")
}

impl ObstacleSet {
    /// Takes a detection of this agent's own sensor at `own_m`, whose range is `range_m` and
    /// position noise `noise_m`: refused unless the reported solid lies within the range.
    pub fn sense(&mut self, r: &ObstacleReport, own_m: Vector3<f64>, range_m: f64, noise_m: f64) -> Learned {
        let kind = match plausible(r) {
            Ok(k) => k,
            Err(why) => return Learned::Refused(why),
        };
        // The noise moves the reported solid; three standard deviations are allowed for it.
        let slack_m = 3.0 * noise_m + 1e-6;
        let (_, d) = reported_solid(r).nearest_point(own_m);
        if r.range_m > range_m + 1e-9 || d > range_m + slack_m {
            return Learned::Refused("beyond the sensor's range");
        }
        self.upsert(r, kind)
    }

    /// Takes a report a neighbour shared, heard at `own_m`: refused unless the observer was
    /// within the radio range `radio_range_m`.
    pub fn hear(
        &mut self,
        r: &ObstacleReport,
        own_id: u32,
        own_m: Vector3<f64>,
        radio_range_m: f64,
    ) -> Learned {
        if r.observer == own_id {
            return Learned::Refused("own report");
        }
        let kind = match plausible(r) {
            Ok(k) => k,
            Err(why) => return Learned::Refused(why),
        };
        if (Vector3::from(r.observer_m) - own_m).norm() > radio_range_m {
            return Learned::Refused("observer beyond radio range");
        }
        self.upsert(r, kind)
    }

    fn upsert(&mut self, r: &ObstacleReport, kind: ObstacleKind) -> Learned {
        let slot = &mut self.known[r.track as usize];
        match slot {
            Some(k) if r.time_s < k.report.time_s => Learned::Updated,
            Some(k) => {
                k.report = *r;
                Learned::Updated
            }
            None => {
                *slot = Some(KnownObstacle {
                    report: *r,
                    kind,
                    asked: false,
                });
                Learned::New
            }
        }
    }

    /// Drops moving obstacles not reported for [`MOVING_EXPIRY_S`].
    pub fn expire(&mut self, now_s: f64) {
        for slot in &mut self.known {
            if slot
                .is_some_and(|k| k.kind == ObstacleKind::Moving && now_s - k.report.time_s > MOVING_EXPIRY_S)
            {
                *slot = None;
            }
        }
    }

    /// Every known obstacle.
    pub fn iter(&self) -> impl Iterator<Item = &KnownObstacle> {
        self.known.iter().flatten()
    }

    /// The known obstacle of `track`.
    pub fn get(&self, track: u32) -> Option<&KnownObstacle> {
        self.known.get(track as usize).and_then(Option::as_ref)
    }

    /// How many obstacles are known.
    pub fn len(&self) -> usize {
        self.iter().count()
    }

    /// Whether none is known.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A fixed obstacle (static or threat) not yet asked about that `reference` passes within
    /// `clearance_m` of between `from_s` and `from_s + ahead_s`: the offline plan is blocked and
    /// only a new global plan gets around it (the MPC alone may stall in a cul-de-sac, §II-C).
    pub fn blocking(
        &self,
        reference: &ReferencePath,
        from_s: f64,
        ahead_s: f64,
        clearance_m: f64,
    ) -> Option<u32> {
        self.iter()
            .filter(|k| k.kind != ObstacleKind::Moving && !k.asked)
            .find(|k| k.solid_at(from_s).blocks(reference, from_s, ahead_s, clearance_m))
            .map(|k| k.report.track)
    }

    /// Marks `track` as asked about.
    pub fn mark_asked(&mut self, track: u32) {
        if let Some(Some(k)) = self.known.get_mut(track as usize) {
            k.asked = true;
        }
    }

    /// Forgets every "asked": a new plan arrived and may be blocked again.
    pub fn new_plan(&mut self) {
        for k in self.known.iter_mut().flatten() {
            k.asked = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(track: u32, center: [f64; 2], observer: [f64; 3], range_m: f64) -> ObstacleReport {
        ObstacleReport {
            tick: 10,
            time_s: 0.2,
            center_m: center,
            velocity_mps: [0.0, 0.0],
            half_size_m: [2.0, 2.0],
            base_m: 0.0,
            top_m: 10.0,
            range_m,
            observer_m: observer,
            track,
            shape: 0,
            kind: 0,
            observer: 3,
            blocks_path: 0,
            reserved: 0,
        }
    }

    #[test]
    fn an_obstacle_beyond_the_range_never_enters_the_set() {
        let mut set = ObstacleSet::default();
        let own = Vector3::new(0.0, 0.0, 5.0);
        // Nearest face 31 m away, whatever the report claims about its range.
        let far = report(0, [33.0, 0.0], [0.0, 0.0, 5.0], 29.0);
        assert_eq!(
            set.sense(&far, own, 30.0, 0.0),
            Learned::Refused("beyond the sensor's range")
        );
        let claims_far = report(1, [20.0, 0.0], [0.0, 0.0, 5.0], 31.0);
        assert_eq!(
            set.sense(&claims_far, own, 30.0, 0.0),
            Learned::Refused("beyond the sensor's range")
        );
        assert!(set.is_empty());
        let near = report(2, [25.0, 0.0], [0.0, 0.0, 5.0], 23.0);
        assert_eq!(set.sense(&near, own, 30.0, 0.0), Learned::New);
        assert_eq!(set.sense(&near, own, 30.0, 0.0), Learned::Updated);
        assert_eq!(set.len(), 1);
    }

    #[test]
    fn shared_reports_count_only_from_observers_in_radio_range() {
        let mut set = ObstacleSet::default();
        let own = Vector3::new(0.0, 0.0, 5.0);
        let far_observer = report(0, [50.0, 0.0], [40.0, 0.0, 5.0], 8.0);
        assert!(matches!(
            set.hear(&far_observer, 0, own, 30.0),
            Learned::Refused(_)
        ));
        let near_observer = report(0, [50.0, 0.0], [25.0, 0.0, 5.0], 23.0);
        assert_eq!(set.hear(&near_observer, 0, own, 30.0), Learned::New);
        let mut garbage = report(1, [f64::NAN, 0.0], [0.0; 3], 1.0);
        assert_eq!(set.hear(&garbage, 0, own, 30.0), Learned::Refused("not finite"));
        garbage.center_m = [1.0, 1.0];
        garbage.track = 999;
        assert_eq!(set.hear(&garbage, 0, own, 30.0), Learned::Refused("bad track"));
    }

    #[test]
    fn moving_obstacles_are_predicted_at_constant_velocity_and_expire() {
        let mut set = ObstacleSet::default();
        let mut r = report(4, [0.0, 0.0], [0.0, 0.0, 5.0], 1.0);
        r.kind = 2;
        r.velocity_mps = [3.0, 0.0];
        set.sense(&r, Vector3::new(0.0, 5.0, 5.0), 30.0, 0.0);
        let k = set.get(4).expect("known");
        assert!((k.solid_at(2.2).center_m - Vector2::new(6.0, 0.0)).norm() < 1e-12);
        set.expire(0.2 + MOVING_EXPIRY_S + 0.1);
        assert!(set.is_empty());
    }
}
