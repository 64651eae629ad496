//! The reduced Gauss-Newton step by a Riccati recursion over the horizon, in O(N) instead
//! of the dense 3N × 3N factorisation.
//!
//! Every term of the Gauss-Newton Hessian involves at most the nodes k − 1 and k, and node
//! k's variables (p_k, v_k and the acceleration u_{k−1} flown on arriving there) follow from
//! z_{k−1} = (x_{k−1}, u_{k−2}) and u_{k−1}. With the stage state z_k = (x_k, u_{k−1}) (9),
//!
//! ```text
//! z_{k+1} = F z_k + G u_k,   F = [[A, 0], [0, 0]],   G = [[B], [I]],
//! ```
//!
//! every term is a stage cost of (z_k, u_k), and the step solves an LQ problem with Δz_0 = 0
//! whose only linear terms are the gradient's, on the inputs. The input set's active bounds
//! restrict each u_k to a subspace (projector P_k): on the fixed directions the step is zero.

use agent::replanner::HorizonProblem;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::gauss_newton::{NodeVector, Terms};

type Mat9 = SMatrix<f64, 9, 9>;
type Mat3x9 = SMatrix<f64, 3, 9>;
type Mat12 = SMatrix<f64, 12, 12>;
type Vec9 = SVector<f64, 9>;
type Vec12 = SVector<f64, 12>;

/// The stage Hessians over (z_k, u_k), k = 0..N−1.
pub struct Stages {
    h: Vec<Mat12>,
    dt_s: f64,
}

impl Stages {
    /// Zero stage Hessians with the effort R on every input.
    pub fn new(pr: &HorizonProblem) -> Stages {
        let mut h = vec![Mat12::zeros(); pr.horizon];
        for stage in &mut h {
            for axis in 0..3 {
                stage[(9 + axis, 9 + axis)] = pr.weights.r_accel[axis];
            }
        }
        Stages { h, dt_s: pr.dt_s }
    }
}

impl Terms for Stages {
    fn add(&mut self, weight: f64, k: usize, (cp, cv, ca): NodeVector, before: Option<NodeVector>) {
        // Stage k − 1: x_k = A x_{k−1} + B u_{k−1} and a_k = u_{k−1}.
        let dt = self.dt_s;
        let mut e = Vec12::zeros();
        let x_part = [cp, cp * dt + cv];
        let u_part = cp * (0.5 * dt * dt) + cv * dt + ca;
        if let Some((bp, bv, ba)) = before {
            for axis in 0..3 {
                e[axis] = x_part[0][axis] + bp[axis];
                e[3 + axis] = x_part[1][axis] + bv[axis];
                e[6 + axis] = ba[axis];
            }
        } else {
            for axis in 0..3 {
                e[axis] = x_part[0][axis];
                e[3 + axis] = x_part[1][axis];
            }
        }
        for axis in 0..3 {
            e[9 + axis] = u_part[axis];
        }
        self.h[k - 1].ger(weight, &e, &e, 1.0);
    }
}

/// F and G of the stage state.
fn transition(dt: f64) -> (Mat9, SMatrix<f64, 9, 3>) {
    let mut f = Mat9::zeros();
    let mut g = SMatrix::<f64, 9, 3>::zeros();
    for axis in 0..3 {
        f[(axis, axis)] = 1.0;
        f[(axis, 3 + axis)] = dt;
        f[(3 + axis, 3 + axis)] = 1.0;
        g[(axis, axis)] = 0.5 * dt * dt;
        g[(3 + axis, axis)] = dt;
        g[(6 + axis, axis)] = 1.0;
    }
    (f, g)
}

/// The step d of the LQ problem of `stages` with the gradient `grad` on the inputs, each
/// input k restricted by the projector `free[k]`.
pub fn step(stages: &Stages, grad: &[f64], free: &[Matrix3<f64>]) -> Vec<f64> {
    let n = stages.h.len();
    let (f, g) = transition(stages.dt_s);
    let mut p = Mat9::zeros();
    let mut p_lin = Vec9::zeros();
    let mut gains = vec![(Mat3x9::zeros(), Vector3::zeros()); n];
    for k in (0..n).rev() {
        let h = &stages.h[k];
        let hzz: Mat9 = h.fixed_view::<9, 9>(0, 0).into();
        let huz: Mat3x9 = h.fixed_view::<3, 9>(9, 0).into();
        let huu: Matrix3<f64> = h.fixed_view::<3, 3>(9, 9).into();
        let qzz = hzz + f.transpose() * p * f;
        let quz = huz + g.transpose() * p * f;
        let quu = huu + g.transpose() * p * g;
        let qz = f.transpose() * p_lin;
        let qu = Vector3::new(grad[3 * k], grad[3 * k + 1], grad[3 * k + 2]) + g.transpose() * p_lin;
        // On the fixed directions the step is zero: identity there, and nothing coupled.
        let pk = &free[k];
        let reduced = pk * quu * pk + (Matrix3::identity() - pk);
        let chol = reduced
            .cholesky()
            .expect("R keeps the reduced Hessian positive definite");
        let gain = -chol.solve(&(pk * quz));
        let feed = -chol.solve(&(pk * qu));
        p = qzz + quz.transpose() * gain;
        p = (p + p.transpose()) * 0.5;
        p_lin = qz + quz.transpose() * feed;
        gains[k] = (gain, feed);
    }
    let mut dz = Vec9::zeros();
    let mut d = vec![0.0; 3 * n];
    for (k, (gain, feed)) in gains.iter().enumerate() {
        let du = gain * dz + feed;
        d[3 * k..3 * k + 3].copy_from_slice(du.as_slice());
        dz = f * dz + g * du;
    }
    d
}
