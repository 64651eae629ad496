//! A point-mass plant: position and velocity driven by the commanded acceleration through a
//! first-order lag. Faster than the helicopter; an option for large sweeps, never the default.

use nalgebra::Vector3;

use super::{ActuatorCommand, Plant, substeps};

/// Point mass with a first-order acceleration lag.
#[derive(Debug, Clone, PartialEq)]
pub struct PointMassPlant {
    /// Time constant of the acceleration response (s).
    pub lag_s: f64,
    position_m: Vector3<f64>,
    velocity_mps: Vector3<f64>,
    accel_mps2: Vector3<f64>,
}

impl PointMassPlant {
    /// A point mass at `position_m` moving at `velocity_mps`, with a 0.1 s acceleration lag.
    pub fn new(position_m: Vector3<f64>, velocity_mps: Vector3<f64>) -> PointMassPlant {
        PointMassPlant {
            lag_s: 0.1,
            position_m,
            velocity_mps,
            accel_mps2: Vector3::zeros(),
        }
    }
}

impl Plant for PointMassPlant {
    fn step(&mut self, dt_s: f64, command: &ActuatorCommand) {
        let n = substeps(dt_s);
        let h = dt_s / n as f64;
        let target = command.accel_mps2;
        let lag = self.lag_s.max(1e-3);
        for _ in 0..n {
            // Exact solution of the linear lag over one substep (RK4 would be the same to O(h⁵)).
            let decay = (-h / lag).exp();
            let a0 = self.accel_mps2;
            let a1 = target + (a0 - target) * decay;
            // ∫ a dt over the substep, and the double integral for the position.
            let dv = target * h + (a0 - target) * lag * (1.0 - decay);
            let dp = self.velocity_mps * h
                + target * (h * h / 2.0)
                + (a0 - target) * lag * (h - lag * (1.0 - decay));
            self.position_m += dp;
            self.velocity_mps += dv;
            self.accel_mps2 = a1;
        }
    }

    fn position_m(&self) -> Vector3<f64> {
        self.position_m
    }

    fn velocity_mps(&self) -> Vector3<f64> {
        self.velocity_mps
    }

    fn attitude_rad(&self) -> Vector3<f64> {
        // The tilt a rotorcraft would need for this acceleration (FLU, zero heading).
        let g = super::helicopter::GRAVITY_MPS2;
        Vector3::new(
            (-self.accel_mps2.y).atan2(g + self.accel_mps2.z),
            self.accel_mps2.x.atan2(g + self.accel_mps2.z),
            0.0,
        )
    }

    fn body_rates_radps(&self) -> Vector3<f64> {
        Vector3::zeros()
    }
}
