//! Vehicle plants behind one trait: the default fifteen-state helicopter and a point mass.
//!
//! Frames: world ENU (x east, y north, z up); body FLU (x forward, y left, z up). Attitude is the
//! Z-Y-X Euler triple [φ, θ, ψ] of the body in the world; with FLU axes θ > 0 is nose *down*
//! and φ > 0 is right side down, so positive θ accelerates forward and positive φ to the right.

mod helicopter;
mod point_mass;

pub use helicopter::{HelicopterParams, HelicopterPlant, HelicopterState};
pub use point_mass::PointMassPlant;

/// Gravity (m/s²) used by every plant and the controller.
pub fn helicopter_gravity_mps2() -> f64 {
    helicopter::GRAVITY_MPS2
}

use nalgebra::Vector3;

/// Number of RK4 substeps per second used by the plants (200 Hz).
pub const SUBSTEP_HZ: f64 = 200.0;

/// The helicopter's rotor inputs, normalised: cyclics and pedal in [-1, 1], collective in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotorInputs {
    /// Lateral cyclic δ_lat: positive tilts the disk to the right.
    pub lateral_cyclic: f64,
    /// Longitudinal cyclic δ_lon: positive tilts the disk forward.
    pub longitudinal_cyclic: f64,
    /// Collective δ_col: fraction of the maximum rotor thrust.
    pub collective: f64,
    /// Pedal δ_ped: positive yaws to the left (counter-clockwise seen from above).
    pub pedal: f64,
}

impl RotorInputs {
    /// The inputs clamped to their physical ranges.
    pub fn saturated(self) -> RotorInputs {
        RotorInputs {
            lateral_cyclic: self.lateral_cyclic.clamp(-1.0, 1.0),
            longitudinal_cyclic: self.longitudinal_cyclic.clamp(-1.0, 1.0),
            collective: self.collective.clamp(0.0, 1.0),
            pedal: self.pedal.clamp(-1.0, 1.0),
        }
    }
}

/// What the tracking controller hands a plant: rotor inputs for the helicopter and the desired
/// world acceleration for plants that take it directly (the point mass).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorCommand {
    /// Rotor inputs (used by the helicopter).
    pub rotor: RotorInputs,
    /// Desired acceleration in the world frame, gravity excluded (m/s²).
    pub accel_mps2: Vector3<f64>,
}

/// A vehicle's dynamics: advance in time under a command, report position, velocity, attitude.
pub trait Plant {
    /// Advances the state by `dt_s` under `command` (RK4 substeps at [`SUBSTEP_HZ`] or finer).
    fn step(&mut self, dt_s: f64, command: &ActuatorCommand);
    /// Position in the world frame (m).
    fn position_m(&self) -> Vector3<f64>;
    /// Velocity in the world frame (m/s).
    fn velocity_mps(&self) -> Vector3<f64>;
    /// Z-Y-X Euler angles [φ, θ, ψ] (rad).
    fn attitude_rad(&self) -> Vector3<f64>;
    /// Body angular rates [p, q, r] about the FLU axes (rad/s).
    fn body_rates_radps(&self) -> Vector3<f64>;
}

/// Number of substeps that keeps each RK4 step at or below 1/[`SUBSTEP_HZ`].
pub(crate) fn substeps(dt_s: f64) -> usize {
    ((dt_s * SUBSTEP_HZ).ceil() as usize).max(1)
}

/// Rotation body (FLU) → world (ENU) from Z-Y-X Euler angles.
pub fn rotation_body_to_world(att: &Vector3<f64>) -> nalgebra::Matrix3<f64> {
    let (sf, cf) = att.x.sin_cos();
    let (st, ct) = att.y.sin_cos();
    let (sp, cp) = att.z.sin_cos();
    nalgebra::Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}
