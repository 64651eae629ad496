//! A neighbour's barrier: the safety filter's vertical cylinder, reciprocal.

use nalgebra::Vector3;

use super::super::model::TranslationalState;

/// One neighbour's barrier for the pair of steps (k − 1, k): the filter's vertical cylinder,
///
/// ```text
/// h = ‖d_xy‖ − D + τ v_n − max(0, −v_n)² / (2 a_rel),   v_n = n·r,  n = d_xy / ‖d_xy‖,
/// ```
///
/// with D twice the radius plus the margin plus what a stale report may hide and a_rel the
/// braking of both vehicles together. Reciprocal, as the filter's: each vehicle of a pair
/// takes half of the avoidance, so the plan counts its own deviation from coasting twice,
/// as if the neighbour mirrored it. With c the own coasting position (x_0 extrapolated at its
/// velocity v_0) and η, w the neighbour's prediction, d = 2p − c − η and r = 2v − v_0 − w.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NeighbourBarrier {
    /// Neighbour's predicted position at steps k − 1 and k (m).
    pub eta_m: [Vector3<f64>; 2],
    /// Neighbour's predicted velocity at steps k − 1 and k (m/s).
    pub velocity_mps: [Vector3<f64>; 2],
    /// Own coasting position at steps k − 1 and k (m).
    pub coast_m: [Vector3<f64>; 2],
    /// Own velocity at the solve's start (m/s).
    pub coast_velocity_mps: Vector3<f64>,
    /// Distance kept between centres (m).
    pub distance_m: f64,
    /// Closing speed a stale report may hide (m/s), added to the closing speed.
    pub closing_bias_mps: f64,
    /// Relative braking of both vehicles (m/s²).
    pub braking_mps2: f64,
    /// 1 − α Δt, or 1 for a barrier the measured state violates.
    pub keep: f64,
}

/// Below this horizontal distance the direction to a neighbour is undefined.
const MIN_SPAN_M: f64 = 1e-6;

impl NeighbourBarrier {
    /// The reciprocal relative position and velocity against the neighbour's state `i`.
    #[inline]
    fn relative(&self, x: &TranslationalState, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        (
            2.0 * x.position_m - self.coast_m[i] - self.eta_m[i],
            2.0 * x.velocity_mps - self.coast_velocity_mps - self.velocity_mps[i],
        )
    }

    /// h(x) against the neighbour's state `i` (0: step k − 1, 1: step k).
    #[inline]
    pub fn value(&self, x: &TranslationalState, i: usize, lag_s: f64) -> f64 {
        let (d, rel) = self.relative(x, i);
        let span = d.xy().norm();
        if span < MIN_SPAN_M {
            return -self.distance_m;
        }
        let n = Vector3::new(d.x / span, d.y / span, 0.0);
        let vn = n.dot(&rel) - self.closing_bias_mps;
        let closing = (-vn).max(0.0);
        span - self.distance_m + lag_s * vn - closing * closing / (2.0 * self.braking_mps2)
    }

    /// ∂h/∂p and ∂h/∂v against the neighbour's state `i`.
    #[inline]
    pub fn gradient(&self, x: &TranslationalState, i: usize, lag_s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (d, rel) = self.relative(x, i);
        let span = d.xy().norm();
        if span < MIN_SPAN_M {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let n = Vector3::new(d.x / span, d.y / span, 0.0);
        let vn = n.dot(&rel) - self.closing_bias_mps;
        let closing = (-vn).max(0.0);
        let dh_dvn = lag_s + closing / self.braking_mps2;
        // ∂v_n/∂d: the normal turns as d moves across it.
        let rel_h = Vector3::new(rel.x, rel.y, 0.0);
        let dvn_dd = (rel_h - n * n.dot(&rel_h)) / span;
        // d and r move twice as fast as p and v.
        ((n + dvn_dd * dh_dvn) * 2.0, n * (2.0 * dh_dvn))
    }

    /// g_k of this barrier for the states of steps k − 1 and k.
    #[inline]
    pub fn constraint(&self, before: &TranslationalState, at: &TranslationalState, lag_s: f64) -> f64 {
        self.constraint_of(self.value(before, 0, lag_s), self.value(at, 1, lag_s))
    }

    /// g_k from h at the states of steps k − 1 and k.
    #[inline]
    pub fn constraint_of(&self, h_before: f64, h_at: f64) -> f64 {
        h_at - self.keep * h_before
    }
}
