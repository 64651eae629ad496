//! The cascaded tracking controller: position/velocity/acceleration command → desired
//! acceleration → desired attitude and thrust → body rates → rotor inputs.
//!
//! Each loop inverts the part of the helicopter model below it (docs/VEHICLE.md): the rate loop
//! asks for a flapping angle that produces the wanted angular acceleration (ṗ = L_b b1,
//! q̇ = M_a a1) and solves the flapping steady state for the cyclic; the pedal cancels the
//! yaw-rate damper. Saturations: tilt ≤ `max_tilt_rad`, rotor inputs to their ranges.

use nalgebra::Vector3;

use crate::plant::{
    ActuatorCommand, HelicopterParams, Plant, RotorInputs, helicopter_gravity_mps2, rotation_body_to_world,
};

/// The setpoint the controller tracks at the current time (world frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackingSetpoint {
    /// Position (m).
    pub position_m: Vector3<f64>,
    /// Velocity (m/s).
    pub velocity_mps: Vector3<f64>,
    /// Acceleration feed-forward, gravity excluded (m/s²).
    pub accel_mps2: Vector3<f64>,
    /// Heading to hold (rad, counter-clockwise from east).
    pub yaw_rad: f64,
}

/// Gains and limits of the cascade.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerGains {
    /// Position error → acceleration (1/s²).
    pub position_ps2: f64,
    /// Velocity error → acceleration (1/s).
    pub velocity_ps: f64,
    /// Vertical position error → acceleration (1/s²).
    pub vertical_position_ps2: f64,
    /// Vertical velocity error → acceleration (1/s).
    pub vertical_velocity_ps: f64,
    /// Attitude error → Euler rate (1/s).
    pub attitude_ps: f64,
    /// Body-rate error → angular acceleration (1/s).
    pub rate_ps: f64,
    /// Heading error → yaw rate (1/s).
    pub yaw_ps: f64,
    /// Largest roll or pitch the controller commands (rad).
    pub max_tilt_rad: f64,
    /// Largest commanded acceleration magnitude (m/s²).
    pub max_accel_mps2: f64,
}

impl Default for ControllerGains {
    fn default() -> ControllerGains {
        ControllerGains {
            position_ps2: 1.0,
            velocity_ps: 2.0,
            vertical_position_ps2: 2.0,
            vertical_velocity_ps: 3.0,
            attitude_ps: 5.0,
            rate_ps: 12.0,
            yaw_ps: 2.0,
            max_tilt_rad: 25f64.to_radians(),
            max_accel_mps2: 6.0,
        }
    }
}

/// The cascade, with the helicopter parameters it inverts.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingController {
    /// Gains and limits.
    pub gains: ControllerGains,
    /// Model parameters used by the inner loops.
    pub params: HelicopterParams,
}

impl TrackingController {
    /// A controller for a helicopter with `params`.
    pub fn new(gains: ControllerGains, params: HelicopterParams) -> TrackingController {
        TrackingController { gains, params }
    }

    /// One control update: the actuator command for the plant's current state.
    pub fn command(&self, plant: &dyn Plant, setpoint: &TrackingSetpoint) -> ActuatorCommand {
        let a = self.desired_acceleration(plant, setpoint);
        self.command_acceleration(plant, a, setpoint.yaw_rad)
    }

    /// The outer loop: the acceleration (gravity excluded) that tracks `setpoint`, before any
    /// limit is applied.
    pub fn desired_acceleration(&self, plant: &dyn Plant, setpoint: &TrackingSetpoint) -> Vector3<f64> {
        let g = &self.gains;
        let (p, v) = (plant.position_m(), plant.velocity_mps());
        let ep = setpoint.position_m - p;
        let ev = setpoint.velocity_mps - v;
        setpoint.accel_mps2
            + Vector3::new(
                g.position_ps2 * ep.x + g.velocity_ps * ev.x,
                g.position_ps2 * ep.y + g.velocity_ps * ev.y,
                g.vertical_position_ps2 * ep.z + g.vertical_velocity_ps * ev.z,
            )
    }

    /// The inner loops: the actuator command that flies acceleration `accel_mps2` (gravity
    /// excluded, limited to the acceleration and tilt limits) at heading `yaw_rad`.
    pub fn command_acceleration(
        &self,
        plant: &dyn Plant,
        accel_mps2: Vector3<f64>,
        yaw_rad: f64,
    ) -> ActuatorCommand {
        let g = &self.gains;
        let prm = &self.params;
        let gravity = helicopter_gravity_mps2();
        let v = plant.velocity_mps();
        let att = plant.attitude_rad();
        let w = plant.body_rates_radps();
        let mut a = accel_mps2;
        let norm = a.norm();
        if norm > g.max_accel_mps2 {
            a *= g.max_accel_mps2 / norm;
        }
        // Thrust vector per mass: wanted acceleration minus gravity minus the body drag.
        let r = rotation_body_to_world(&att);
        let vb = r.transpose() * v;
        let drag_body = Vector3::new(
            prm.damping_ps[0] * vb.x,
            prm.damping_ps[1] * vb.y,
            prm.damping_ps[2] * vb.z,
        );
        let mut f = a + Vector3::new(0.0, 0.0, gravity) - r * drag_body;
        f.z = f.z.max(0.3 * gravity);
        let horizontal = f.xy().norm();
        let max_horizontal = f.z * g.max_tilt_rad.tan();
        if horizontal > max_horizontal {
            let scale = max_horizontal / horizontal;
            f.x *= scale;
            f.y *= scale;
        }
        let accel_cmd = f - Vector3::new(0.0, 0.0, gravity) + r * drag_body;
        // Desired attitude from the thrust direction at the commanded heading.
        let (sy, cy) = yaw_rad.sin_cos();
        let fx = cy * f.x + sy * f.y;
        let fy = -sy * f.x + cy * f.y;
        let theta_d = fx.atan2(f.z).clamp(-g.max_tilt_rad, g.max_tilt_rad);
        let phi_d = (-fy)
            .atan2((fx * fx + f.z * f.z).sqrt())
            .clamp(-g.max_tilt_rad, g.max_tilt_rad);
        let z_body = r * Vector3::z();
        let collective = f.dot(&z_body).max(0.0) / prm.max_thrust_accel_mps2;
        // Attitude → Euler rates → body rates (inverse Euler kinematics).
        let yaw_err = wrap_angle(yaw_rad - att.z);
        let phi_dot = g.attitude_ps * (phi_d - att.x);
        let theta_dot = g.attitude_ps * (theta_d - att.y);
        let psi_dot = g.yaw_ps * yaw_err;
        let (sf, cf) = att.x.sin_cos();
        let (st, ct) = att.y.sin_cos();
        let w_d = Vector3::new(
            phi_dot - st * psi_dot,
            cf * theta_dot + sf * ct * psi_dot,
            -sf * theta_dot + cf * ct * psi_dot,
        );
        // Rates → angular accelerations → flapping → cyclic (flapping steady state).
        let w_dot = (w_d - w) * g.rate_ps;
        let tau = prm.flap_time_constant_s;
        let b1_d = w_dot.x / prm.roll_moment_per_flap_ps2;
        let a1_d = w_dot.y / prm.pitch_moment_per_flap_ps2;
        let damper = self.damper_estimate(plant);
        let rotor = RotorInputs {
            lateral_cyclic: (b1_d + tau * w.x) / prm.flap_per_lat_cyclic_rad,
            longitudinal_cyclic: (a1_d + tau * w.y) / prm.flap_per_lon_cyclic_rad,
            collective,
            pedal: (w_dot.z - prm.yaw_damping_ps * w.z) / prm.yaw_per_pedal_radps2 + damper,
        }
        .saturated();
        ActuatorCommand {
            rotor,
            accel_mps2: accel_cmd,
        }
    }

    /// The yaw damper's steady-state output r_fb = −K_r/K_rfb · r (the gyro is on board; the
    /// controller knows its law, not its state).
    fn damper_estimate(&self, plant: &dyn Plant) -> f64 {
        let p = &self.params;
        if p.damper_feedback_ps == 0.0 {
            return 0.0;
        }
        -p.damper_rate_gain_ps / p.damper_feedback_ps * plant.body_rates_radps().z
    }
}

/// An angle wrapped to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut w = a % two_pi;
    if w > std::f64::consts::PI {
        w -= two_pi;
    } else if w <= -std::f64::consts::PI {
        w += two_pi;
    }
    w
}
