//! The replanner's prediction model (paper Eq. 1): a drag-free translational double integrator,
//! x = [p; v] (6), u = acceleration command (3), `x(k+1) = f(x(k)) + g(x(k)) u(k)` with
//!
//! ```text
//! f(x) = [p + Δt v; v],   g(x) = [½Δt² I; Δt I]
//! ```
//!
//! so f_x = [[I, Δt I], [0, I]] and f_u = g, both constant.

use nalgebra::Vector3;

/// Largest supported horizon N (fixed-capacity arrays).
pub const MAX_HORIZON: usize = 64;

/// Largest decision vector: 3 inputs per step.
pub const MAX_DECISION: usize = 3 * MAX_HORIZON;

/// One predicted translational state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TranslationalState {
    /// Position (m).
    pub position_m: Vector3<f64>,
    /// Velocity (m/s).
    pub velocity_mps: Vector3<f64>,
}

/// x(k+1) = f(x) + g(x) u for the double integrator.
pub fn step(x: &TranslationalState, u_mps2: &Vector3<f64>, dt_s: f64) -> TranslationalState {
    TranslationalState {
        position_m: x.position_m + x.velocity_mps * dt_s + u_mps2 * (0.5 * dt_s * dt_s),
        velocity_mps: x.velocity_mps + u_mps2 * dt_s,
    }
}

/// f_xᵀ λ for a costate λ = [λ_p; λ_v]: [λ_p; Δt λ_p + λ_v].
pub fn costate_transition(
    lambda_p: &Vector3<f64>,
    lambda_v: &Vector3<f64>,
    dt_s: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    (*lambda_p, lambda_p * dt_s + lambda_v)
}

/// f_uᵀ λ = ½Δt² λ_p + Δt λ_v.
pub fn input_sensitivity(lambda_p: &Vector3<f64>, lambda_v: &Vector3<f64>, dt_s: f64) -> Vector3<f64> {
    lambda_p * (0.5 * dt_s * dt_s) + lambda_v * dt_s
}

/// Input k of a flat decision vector.
#[inline]
pub fn input_at(u: &[f64], k: usize) -> Vector3<f64> {
    Vector3::new(u[3 * k], u[3 * k + 1], u[3 * k + 2])
}
