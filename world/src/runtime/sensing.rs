//! The unmapped obstacles as the world knows them (ground truth, each vehicle's sensor, the
//! cooperative map), and what the vehicles sent about them or about being stuck, taken in a
//! fixed order each tick.

use config::Scenario;
use config::wire::{ObstacleReport, ReplanRequest};

use crate::obstacles::{Detection, ObstacleTracker};

/// What the vehicles sent the world in one tick: obstacles (shared, or blocking a reference)
/// and replans asked from where a vehicle is stuck.
#[derive(Debug, Clone, Copy)]
pub(super) enum Intake {
    Obstacle(ObstacleReport),
    Stuck(ReplanRequest),
}

impl Intake {
    /// The order the world takes them in: by tick and vehicle, a vehicle's stuck request after
    /// its obstacle reports of the same tick.
    pub(super) fn order(&self) -> (u64, u32, bool, u32, u32) {
        match self {
            Intake::Obstacle(r) => (r.tick, r.observer, false, r.track, r.blocks_path),
            Intake::Stuck(q) => (q.tick, q.vehicle, true, 0, 0),
        }
    }
}

/// The obstacle tracker and the buffers a tick's sensing and intake reuse.
pub(super) struct Sensing {
    pub(super) tracker: ObstacleTracker,
    /// This tick's detections (a buffer reused every tick).
    pub(super) detections: Vec<Detection>,
    /// This tick's obstacle reports and replan requests (a buffer reused every tick).
    pub(super) intake: Vec<Intake>,
}

impl Sensing {
    /// The obstacles of `s`, with room for every vehicle detecting every one.
    pub(super) fn new(s: &Scenario) -> Sensing {
        let n = s.vehicles.count as usize;
        Sensing {
            tracker: ObstacleTracker::new(s),
            detections: Vec::with_capacity(n * s.obstacles.len()),
            intake: Vec::with_capacity(n),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stuck_request_comes_after_the_same_vehicle_s_obstacle_reports_of_its_tick() {
        let report = |tick, observer| {
            Intake::Obstacle(ObstacleReport {
                tick,
                observer,
                ..ObstacleReport::default()
            })
        };
        let stuck = Intake::Stuck(ReplanRequest {
            tick: 4,
            vehicle: 2,
            ..ReplanRequest::default()
        });
        let mut all = [stuck, report(4, 2), report(3, 9), report(4, 1)];
        all.sort_by_key(Intake::order);
        let order: Vec<(u64, u32, bool)> = all
            .iter()
            .map(|i| (i.order().0, i.order().1, i.order().2))
            .collect();
        assert_eq!(order, [(3, 9, false), (4, 1, false), (4, 2, false), (4, 2, true)]);
    }
}
