//! A Gauss-Newton Hessian of the augmented cost, assembled as a dense matrix from the flight
//! solver's terms (`agent::replanner::newton::terms`): what the Riccati step factors by
//! stages, here whole, for the probe to check it against.

use agent::replanner::HorizonProblem;
use agent::replanner::Rollout;
use agent::replanner::newton::terms::{NodeVector, Terms, add_terms};
use nalgebra::{DMatrix, DVector};

/// The Hessian under assembly: H += weight · w wᵀ, w the term's gradient in the inputs.
struct Assembly {
    h: DMatrix<f64>,
    w: DVector<f64>,
    dt_s: f64,
}

impl Terms for Assembly {
    fn add(&mut self, weight: f64, k: usize, at: NodeVector, before: Option<NodeVector>) {
        self.w.fill(0.0);
        self.spread(k, at);
        if let Some(b) = before {
            self.spread(k - 1, b);
        }
        self.h.ger(weight, &self.w, &self.w, 1.0);
    }
}

impl Assembly {
    /// Adds the input gradient of the node vector `c` at node k: p_k and v_k depend on every
    /// u_i with i < k, and the acceleration flown on arriving at x_k is u_{k−1}.
    fn spread(&mut self, k: usize, (cp, cv, ca): NodeVector) {
        let dt = self.dt_s;
        for i in 0..k {
            let d = cp * (dt * dt * ((k - i) as f64 - 0.5)) + cv * dt;
            for axis in 0..3 {
                self.w[3 * i + axis] += d[axis];
            }
        }
        if k > 0 {
            for axis in 0..3 {
                self.w[3 * (k - 1) + axis] += ca[axis];
            }
        }
    }
}

/// The Gauss-Newton Hessian of `pr`'s augmented cost at `u`.
pub fn hessian(pr: &HorizonProblem, u: &[f64], rollout: &mut Rollout) -> DMatrix<f64> {
    let n = pr.decision_len();
    pr.rollout(u, rollout);
    let mut a = Assembly {
        h: DMatrix::zeros(n, n),
        w: DVector::zeros(n),
        dt_s: pr.dt_s,
    };
    for i in 0..n {
        a.h[(i, i)] += pr.weights.r_accel[i % 3];
    }
    add_terms(pr, u, rollout, None, &mut a);
    a.h
}
