//! The reference path the global planner gives a vehicle: position and velocity over time.

use serde::{Deserialize, Serialize};

/// A time-parametrised reference path, sampled at a fixed step from `start_time_s`.
///
/// Before the first sample it reads as the first sample; after the last it holds the last
/// position with zero velocity (the vehicle waits at its designated point).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferencePath {
    /// Simulated time of the first sample (s).
    pub start_time_s: f64,
    /// Time between samples (s).
    pub step_s: f64,
    /// Positions (m), one per sample.
    pub positions_m: Vec<[f64; 3]>,
    /// Velocities (m/s), one per sample.
    pub velocities_mps: Vec<[f64; 3]>,
}

impl ReferencePath {
    /// Simulated time of the last sample (s).
    pub fn end_time_s(&self) -> f64 {
        self.start_time_s + self.step_s * (self.positions_m.len().saturating_sub(1)) as f64
    }

    /// Position (m) and velocity (m/s) at simulated time `t_s`, linearly interpolated.
    ///
    /// O(1) and allocation-free, so the replanner can read it at every horizon step.
    pub fn at(&self, t_s: f64) -> ([f64; 3], [f64; 3]) {
        let n = self.positions_m.len();
        if n == 0 {
            return ([0.0; 3], [0.0; 3]);
        }
        let u = (t_s - self.start_time_s) / self.step_s;
        if u.is_nan() || u <= 0.0 {
            return (self.positions_m[0], self.velocities_mps[0]);
        }
        if u >= (n - 1) as f64 {
            return (self.positions_m[n - 1], [0.0; 3]);
        }
        let k = u.floor() as usize;
        let f = u - k as f64;
        let lerp = |a: [f64; 3], b: [f64; 3]| {
            [
                a[0] + (b[0] - a[0]) * f,
                a[1] + (b[1] - a[1]) * f,
                a[2] + (b[2] - a[2]) * f,
            ]
        };
        (
            lerp(self.positions_m[k], self.positions_m[k + 1]),
            lerp(self.velocities_mps[k], self.velocities_mps[k + 1]),
        )
    }
}

/// A vehicle's orders from the world, sent as JSON on its orders service whenever either part
/// changes: where to go (the assignment) and the path there (the reference). One service for
/// both, for the same reason as [`crate::wire::Uplink`]: each service a vehicle has of its own
/// costs the world five open files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Orders {
    /// The vehicle's assignment; its `version` increases with every new one.
    pub assignment: crate::wire::Assignment,
    /// Increases with every new reference path of this vehicle, from 1.
    pub plan_version: u64,
    /// The reference path.
    pub reference: ReferencePath,
}

/// [`Orders`] borrowed, for sending: the same JSON, without copying the path.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct OrdersRef<'a> {
    /// The vehicle's assignment.
    pub assignment: &'a crate::wire::Assignment,
    /// The reference path's version.
    pub plan_version: u64,
    /// The reference path.
    pub reference: &'a ReferencePath,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_interpolates_and_holds_the_end() {
        let path = ReferencePath {
            start_time_s: 1.0,
            step_s: 0.5,
            positions_m: vec![[0.0, 0.0, 5.0], [5.0, 0.0, 5.0], [10.0, 0.0, 5.0]],
            velocities_mps: vec![[10.0, 0.0, 0.0]; 3],
        };
        assert_eq!(path.end_time_s(), 2.0);
        assert_eq!(path.at(0.0).0, [0.0, 0.0, 5.0]);
        assert_eq!(path.at(1.25).0, [2.5, 0.0, 5.0]);
        assert_eq!(path.at(3.0), ([10.0, 0.0, 5.0], [0.0; 3]));
    }

    #[test]
    fn orders_cross_as_json_unchanged() {
        let orders = Orders {
            assignment: crate::wire::Assignment {
                version: 3,
                target_m: [90.0, 150.0, 4.5],
                id: 4,
                cell: 75,
                team: 1,
                reserved: 0,
            },
            plan_version: 2,
            reference: ReferencePath {
                start_time_s: 12.5,
                step_s: 0.5,
                positions_m: vec![[0.0, 0.0, 5.0], [1.25, -0.5, 5.0]],
                velocities_mps: vec![[2.5, -1.0, 0.0], [2.5, -1.0, 0.0]],
            },
        };
        let bytes = serde_json::to_vec(&orders).expect("encode");
        let back: Orders = serde_json::from_slice(&bytes).expect("decode");
        assert_eq!(back, orders);
        // What the world sends, borrowed, is the same bytes.
        let borrowed = OrdersRef {
            assignment: &orders.assignment,
            plan_version: orders.plan_version,
            reference: &orders.reference,
        };
        assert_eq!(serde_json::to_vec(&borrowed).expect("encode"), bytes);
    }
}
