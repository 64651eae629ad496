//! The default plant: a fifteen-state small-helicopter model in the structure of Mettler et al.
//! (CMU-RI-TR-00-03, Yamaha R-50), scaled to our 1 m-radius vehicle. Parameters and their
//! sources are in docs/VEHICLE.md.
//!
//! State (15): position p (world, 3), body velocity v_b (3), Euler angles (3), body rates ω (3),
//! main-rotor flapping a1 (longitudinal, + disk forward), b1 (lateral, + disk right) (2), and the
//! yaw-rate damper state r_fb (1).
//!
//! ```text
//! ṗ    = R(Θ) v_b
//! v̇_b  = −ω × v_b + Rᵀ g + T/m · n(a1, b1) + D v_b          D = diag(X_u, Y_v, Z_w)
//! Θ̇    = W(Θ) ω                                               (Euler rate kinematics)
//! ṗ_r  = L_b b1,   q̇ = M_a a1                                 (hub + flapping spring moments)
//! ṙ    = N_r r + N_ped (δ_ped − r_fb)
//! τ_f ȧ1 = −a1 − τ_f q + A_lon δ_lon,   τ_f ḃ1 = −b1 − τ_f p + B_lat δ_lat
//! ṙ_fb = K_r r + K_rfb r_fb                                   (yaw-rate damper / gyro)
//! T/m  = a_T,max · δ_col
//! ```

use nalgebra::{SVector, Vector3};

use super::{ActuatorCommand, Plant, RotorInputs, rotation_body_to_world, substeps};

/// Gravity (m/s²).
pub const GRAVITY_MPS2: f64 = 9.81;

/// Parameters of the helicopter model; every value is documented in docs/VEHICLE.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HelicopterParams {
    /// Effective flapping time constant τ_f, rotor with stabiliser bar (s).
    pub flap_time_constant_s: f64,
    /// Roll moment per lateral flapping L_b (1/s²).
    pub roll_moment_per_flap_ps2: f64,
    /// Pitch moment per longitudinal flapping M_a (1/s²).
    pub pitch_moment_per_flap_ps2: f64,
    /// Longitudinal flapping per unit longitudinal cyclic A_lon (rad).
    pub flap_per_lon_cyclic_rad: f64,
    /// Lateral flapping per unit lateral cyclic B_lat (rad).
    pub flap_per_lat_cyclic_rad: f64,
    /// Rotor thrust per mass at full collective a_T,max (m/s²).
    pub max_thrust_accel_mps2: f64,
    /// Body-axis translational damping [X_u, Y_v, Z_w] (1/s), all negative.
    pub damping_ps: [f64; 3],
    /// Yaw damping N_r (1/s).
    pub yaw_damping_ps: f64,
    /// Yaw acceleration per unit pedal N_ped (rad/s²).
    pub yaw_per_pedal_radps2: f64,
    /// Damper gain K_r on the yaw rate (1/s).
    pub damper_rate_gain_ps: f64,
    /// Damper state feedback K_rfb (1/s), negative.
    pub damper_feedback_ps: f64,
}

impl Default for HelicopterParams {
    fn default() -> HelicopterParams {
        HelicopterParams {
            flap_time_constant_s: 0.05,
            roll_moment_per_flap_ps2: 166.0,
            pitch_moment_per_flap_ps2: 82.6,
            flap_per_lon_cyclic_rad: 0.3,
            flap_per_lat_cyclic_rad: 0.3,
            max_thrust_accel_mps2: 2.0 * GRAVITY_MPS2,
            damping_ps: [-0.0505, -0.154, -0.614],
            yaw_damping_ps: -0.614,
            yaw_per_pedal_radps2: 20.0,
            damper_rate_gain_ps: 5.0,
            damper_feedback_ps: -10.0,
        }
    }
}

/// The fifteen states, named.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HelicopterState {
    /// Position, world ENU (m).
    pub position_m: Vector3<f64>,
    /// Velocity in the body FLU frame (m/s).
    pub body_velocity_mps: Vector3<f64>,
    /// Z-Y-X Euler angles [φ, θ, ψ] (rad).
    pub attitude_rad: Vector3<f64>,
    /// Body rates [p, q, r] (rad/s).
    pub body_rates_radps: Vector3<f64>,
    /// Longitudinal flapping a1 (rad), positive disk forward.
    pub flap_lon_rad: f64,
    /// Lateral flapping b1 (rad), positive disk right.
    pub flap_lat_rad: f64,
    /// Yaw-rate damper state r_fb (dimension of pedal).
    pub damper: f64,
}

type State15 = SVector<f64, 15>;

impl HelicopterState {
    fn to_vector(self) -> State15 {
        let mut x = State15::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.position_m);
        x.fixed_rows_mut::<3>(3).copy_from(&self.body_velocity_mps);
        x.fixed_rows_mut::<3>(6).copy_from(&self.attitude_rad);
        x.fixed_rows_mut::<3>(9).copy_from(&self.body_rates_radps);
        x[12] = self.flap_lon_rad;
        x[13] = self.flap_lat_rad;
        x[14] = self.damper;
        x
    }

    fn from_vector(x: &State15) -> HelicopterState {
        HelicopterState {
            position_m: x.fixed_rows::<3>(0).into_owned(),
            body_velocity_mps: x.fixed_rows::<3>(3).into_owned(),
            attitude_rad: x.fixed_rows::<3>(6).into_owned(),
            body_rates_radps: x.fixed_rows::<3>(9).into_owned(),
            flap_lon_rad: x[12],
            flap_lat_rad: x[13],
            damper: x[14],
        }
    }
}

/// The fifteen-state helicopter, integrated by RK4 at [`super::SUBSTEP_HZ`].
#[derive(Debug, Clone, PartialEq)]
pub struct HelicopterPlant {
    /// Model parameters.
    pub params: HelicopterParams,
    state: HelicopterState,
}

impl HelicopterPlant {
    /// A helicopter in trimmed level flight at `position_m` with world velocity `velocity_mps`
    /// and heading `yaw_rad`.
    pub fn new(
        params: HelicopterParams,
        position_m: Vector3<f64>,
        velocity_mps: Vector3<f64>,
        yaw_rad: f64,
    ) -> Self {
        let att = Vector3::new(0.0, 0.0, yaw_rad);
        let r = rotation_body_to_world(&att);
        let state = HelicopterState {
            position_m,
            body_velocity_mps: r.transpose() * velocity_mps,
            attitude_rad: att,
            ..HelicopterState::default()
        };
        HelicopterPlant { params, state }
    }

    /// The full state.
    pub fn state(&self) -> &HelicopterState {
        &self.state
    }

    /// Replaces the full state (tests start from perturbed attitudes this way).
    pub fn set_state(&mut self, state: HelicopterState) {
        self.state = state;
    }

    /// Time derivative of the fifteen states under (saturated) rotor inputs.
    pub fn derivative(params: &HelicopterParams, x: &State15, u: &RotorInputs) -> State15 {
        let s = HelicopterState::from_vector(x);
        let prm = params;
        let r = rotation_body_to_world(&s.attitude_rad);
        let w = s.body_rates_radps;
        let vb = s.body_velocity_mps;
        let (a1, b1) = (s.flap_lon_rad, s.flap_lat_rad);
        let thrust = prm.max_thrust_accel_mps2 * u.collective;
        let n = Vector3::new(a1.sin() * b1.cos(), -b1.sin(), a1.cos() * b1.cos());
        let g_body = r.transpose() * Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        let drag = Vector3::new(
            prm.damping_ps[0] * vb.x,
            prm.damping_ps[1] * vb.y,
            prm.damping_ps[2] * vb.z,
        );
        let vb_dot = -w.cross(&vb) + g_body + n * thrust + drag;
        let (sf, cf) = s.attitude_rad.x.sin_cos();
        let (st, ct) = s.attitude_rad.y.sin_cos();
        // Near θ = ±90° the Euler rates are singular; the controller keeps |θ| ≤ 25°, and the
        // guard only keeps a wild state finite.
        let ct = if ct.abs() < 1e-3 {
            1e-3_f64.copysign(ct)
        } else {
            ct
        };
        let euler_dot = Vector3::new(
            w.x + (w.y * sf + w.z * cf) * st / ct,
            w.y * cf - w.z * sf,
            (w.y * sf + w.z * cf) / ct,
        );
        let rates_dot = Vector3::new(
            prm.roll_moment_per_flap_ps2 * b1,
            prm.pitch_moment_per_flap_ps2 * a1,
            prm.yaw_damping_ps * w.z + prm.yaw_per_pedal_radps2 * (u.pedal - s.damper),
        );
        let tau = prm.flap_time_constant_s;
        let a1_dot = (-a1 - tau * w.y + prm.flap_per_lon_cyclic_rad * u.longitudinal_cyclic) / tau;
        let b1_dot = (-b1 - tau * w.x + prm.flap_per_lat_cyclic_rad * u.lateral_cyclic) / tau;
        let damper_dot = prm.damper_rate_gain_ps * w.z + prm.damper_feedback_ps * s.damper;
        let d = HelicopterState {
            position_m: r * vb,
            body_velocity_mps: vb_dot,
            attitude_rad: euler_dot,
            body_rates_radps: rates_dot,
            flap_lon_rad: a1_dot,
            flap_lat_rad: b1_dot,
            damper: damper_dot,
        };
        d.to_vector()
    }
}

impl Plant for HelicopterPlant {
    fn step(&mut self, dt_s: f64, command: &ActuatorCommand) {
        let u = command.rotor.saturated();
        let n = substeps(dt_s);
        let h = dt_s / n as f64;
        let p = &self.params;
        let mut x = self.state.to_vector();
        for _ in 0..n {
            let k1 = Self::derivative(p, &x, &u);
            let k2 = Self::derivative(p, &(x + k1 * (h / 2.0)), &u);
            let k3 = Self::derivative(p, &(x + k2 * (h / 2.0)), &u);
            let k4 = Self::derivative(p, &(x + k3 * h), &u);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        self.state = HelicopterState::from_vector(&x);
    }

    fn position_m(&self) -> Vector3<f64> {
        self.state.position_m
    }

    fn velocity_mps(&self) -> Vector3<f64> {
        rotation_body_to_world(&self.state.attitude_rad) * self.state.body_velocity_mps
    }

    fn attitude_rad(&self) -> Vector3<f64> {
        self.state.attitude_rad
    }

    fn body_rates_radps(&self) -> Vector3<f64> {
        self.state.body_rates_radps
    }
}
