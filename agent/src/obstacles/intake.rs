//! The agent's obstacle policy: which detections and shared reports enter its local map, what it
//! shares, and when it asks the world for a plan around a fixed obstacle. No IPC here: the
//! runtime hands each received report to [`ObstacleIntake`] and sends what it returns.

use config::ReferencePath;
use config::Scenario;
use config::layout::PATH_BLOCK_MARGIN_M;
use config::wire::ObstacleReport;
use nalgebra::Vector3;

use crate::obstacles::{Learned, ObstacleSet};

/// How far ahead on its reference a vehicle looks for a sensed obstacle that blocks it (s).
pub const BLOCK_LOOKAHEAD_S: f64 = 6.0;

/// Neighbours' reports held until they are applied, after the tick's own detections: as many
/// as the sensor topic can deliver in one tick, so none that arrives is dropped here.
pub const HELD_CAPACITY: usize = config::services::REPORT_BUFFER;

/// One vehicle's obstacle intake: its sensor's and radio's ranges and the neighbours' reports
/// held for the next tick. Allocates only when created.
#[derive(Debug, Clone)]
pub struct ObstacleIntake {
    id: u32,
    sensor_range_m: f64,
    sensor_noise_m: f64,
    share: bool,
    radio_range_m: f64,
    /// How close the reference may pass to a fixed obstacle before the plan counts as blocked.
    clearance_m: f64,
    /// Neighbours' reports relayed this tick, applied after its own detections.
    held: Vec<ObstacleReport>,
}

impl ObstacleIntake {
    /// The intake of vehicle `id` under scenario `s`'s sensing and radio settings.
    pub fn new(s: &Scenario, id: u32) -> ObstacleIntake {
        ObstacleIntake {
            id,
            sensor_range_m: s.sensing.range_m,
            sensor_noise_m: s.sensing.noise_m,
            share: s.sensing.share,
            radio_range_m: s.radio.sensing_range_m,
            clearance_m: s.vehicles.radius_m + PATH_BLOCK_MARGIN_M,
            held: Vec::with_capacity(HELD_CAPACITY),
        }
    }

    /// Whether detections are shared with the swarm (the scenario's `sensing.share`).
    pub fn shares(&self) -> bool {
        self.share
    }

    /// Takes one of this vehicle's own detections at `own_m`; returns the report to share when
    /// it names an obstacle this vehicle did not know and sharing is on.
    pub fn sensed(
        &self,
        set: &mut ObstacleSet,
        r: ObstacleReport,
        own_m: Vector3<f64>,
    ) -> Option<ObstacleReport> {
        if r.observer != self.id {
            return None;
        }
        let learned = set.sense(&r, own_m, self.sensor_range_m, self.sensor_noise_m);
        if learned != Learned::New {
            return None;
        }
        tracing::info!(
            id = self.id,
            track = r.track,
            range_m = r.range_m,
            "obstacle sensed"
        );
        self.share.then_some(r)
    }

    /// Whether neighbours' reports are held for a later tick.
    pub fn holds_any(&self) -> bool {
        !self.held.is_empty()
    }

    /// Applies the reports held from ticks before `tick`.
    pub fn release_held(&mut self, set: &mut ObstacleSet, tick: u64, own_m: Vector3<f64>) {
        let mut k = 0;
        while k < self.held.len() {
            if self.held[k].tick < tick {
                let r = self.held.swap_remove(k);
                set.hear(&r, self.id, own_m, self.radio_range_m);
            } else {
                k += 1;
            }
        }
    }

    /// Takes one neighbour's report, relayed by the world on the sensor topic: held until
    /// [`ObstacleIntake::release_held`], so that it is applied after the tick's own detections
    /// (a detection of an obstacle a neighbour reported is still this vehicle's own, and new)
    /// and only from the tick after it was sent. This vehicle's own reports are ignored.
    pub fn heard(&mut self, r: ObstacleReport) {
        if r.observer != self.id && self.held.len() < self.held.capacity() {
            self.held.push(r);
        }
    }

    /// The request for a new plan when a known fixed obstacle blocks `plan` within the
    /// lookahead from `t0_s`; each obstacle is asked about once per plan.
    pub fn blocked_request(
        &self,
        set: &mut ObstacleSet,
        plan: &ReferencePath,
        t0_s: f64,
        tick: u64,
        own_m: Vector3<f64>,
    ) -> Option<ObstacleReport> {
        let track = set.blocking(plan, t0_s, BLOCK_LOOKAHEAD_S, self.clearance_m)?;
        set.mark_asked(track);
        let mut ask = set.get(track)?.report;
        ask.tick = tick;
        ask.observer = self.id;
        ask.observer_m = [own_m.x, own_m.y, own_m.z];
        ask.blocks_path = 1;
        tracing::info!(
            id = self.id,
            track,
            "reference blocked: asking the world for a new plan"
        );
        Some(ask)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn intake() -> ObstacleIntake {
        ObstacleIntake {
            id: 0,
            sensor_range_m: 30.0,
            sensor_noise_m: 0.0,
            share: true,
            radio_range_m: 30.0,
            clearance_m: 1.5,
            held: Vec::with_capacity(HELD_CAPACITY),
        }
    }

    fn report(track: u32, observer: u32, tick: u64, center: [f64; 2]) -> ObstacleReport {
        ObstacleReport {
            tick,
            time_s: tick as f64 * 0.02,
            center_m: center,
            velocity_mps: [0.0, 0.0],
            half_size_m: [2.0, 2.0],
            base_m: 0.0,
            top_m: 10.0,
            range_m: 8.0,
            observer_m: [0.0, 0.0, 5.0],
            track,
            shape: 0,
            kind: 0,
            observer,
            blocks_path: 0,
            reserved: 0,
        }
    }

    #[test]
    fn a_neighbours_report_is_applied_on_release_from_the_tick_after_it_was_sent() {
        let (mut intake, mut set) = (intake(), ObstacleSet::default());
        let here = Vector3::new(0.0, 0.0, 5.0);
        intake.heard(report(1, 3, 10, [10.0, 0.0]));
        intake.heard(report(2, 3, 9, [-10.0, 0.0]));
        assert!(set.is_empty() && intake.holds_any(), "held until released");
        intake.release_held(&mut set, 10, here);
        assert_eq!(set.len(), 1, "sent last tick: applied");
        assert!(set.get(2).is_some());
        intake.release_held(&mut set, 11, here);
        assert_eq!(set.len(), 2);
        assert!(!intake.holds_any());
    }

    #[test]
    fn own_reports_are_neither_heard_nor_sensed_from_others() {
        let (mut intake, mut set) = (intake(), ObstacleSet::default());
        let here = Vector3::new(0.0, 0.0, 5.0);
        intake.heard(report(1, 0, 9, [10.0, 0.0]));
        intake.release_held(&mut set, 11, here);
        assert!(set.is_empty(), "a vehicle does not hear its own share");
        assert_eq!(intake.sensed(&mut set, report(1, 3, 9, [10.0, 0.0]), here), None);
        assert!(set.is_empty(), "another vehicle's detection is not this sensor's");
    }

    #[test]
    fn a_new_detection_is_shared_once() {
        let (intake, mut set) = (intake(), ObstacleSet::default());
        let here = Vector3::new(0.0, 0.0, 5.0);
        let r = report(1, 0, 9, [10.0, 0.0]);
        assert_eq!(intake.sensed(&mut set, r, here), Some(r));
        assert_eq!(
            intake.sensed(&mut set, r, here),
            None,
            "known: nothing new to share"
        );
        let mut quiet = intake.clone();
        quiet.share = false;
        assert_eq!(quiet.sensed(&mut set, report(2, 0, 9, [-10.0, 0.0]), here), None);
        assert_eq!(set.len(), 2, "kept without sharing");
    }

    #[test]
    fn a_blocking_obstacle_is_asked_about_once_per_plan() {
        let (intake, mut set) = (intake(), ObstacleSet::default());
        let here = Vector3::new(0.0, 0.0, 5.0);
        // The reference flies east along y = 0 at 2 m/s, through the box at x = 10.
        let plan = ReferencePath {
            start_time_s: 0.0,
            step_s: 1.0,
            positions_m: (0..20).map(|k| [2.0 * k as f64, 0.0, 5.0]).collect(),
            velocities_mps: vec![[2.0, 0.0, 0.0]; 20],
        };
        intake.sensed(&mut set, report(1, 0, 9, [10.0, 0.0]), here);
        let ask = intake
            .blocked_request(&mut set, &plan, 0.0, 12, here)
            .expect("blocked");
        assert_eq!(
            (ask.track, ask.tick, ask.observer, ask.blocks_path),
            (1, 12, 0, 1)
        );
        assert_eq!(
            intake.blocked_request(&mut set, &plan, 0.0, 13, here),
            None,
            "asked once"
        );
        set.new_plan();
        assert!(intake.blocked_request(&mut set, &plan, 0.0, 14, here).is_some());
    }
}
