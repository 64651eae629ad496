//! The reduced Gauss-Newton step by a Riccati recursion over the horizon: O(N) instead of a
//! dense 3N × 3N factorisation, in fixed arrays.
//!
//! Every term of the curvature involves at most the nodes k − 1 and k, and node k's
//! variables (p_k, v_k and the input u_{k−1} flown on arriving there) follow from
//! z_{k−1} = (x_{k−1}, u_{k−2}) and u_{k−1}. With the stage state z_k = (x_k, u_{k−1}) (9),
//!
//! ```text
//! z_{k+1} = F z_k + G u_k,   F = [[A, 0], [0, 0]],   G = [[B], [I]],
//! ```
//!
//! every term is a stage cost of (z_k, u_k), and the step solves an LQ problem with Δz_0 = 0
//! whose only linear terms are the gradient's, on the inputs. The input set's active bounds
//! restrict each u_k to a subspace (projector P_k): on the fixed directions the step is zero.
//! F and G are applied by their 3 × 3 blocks.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::super::model::MAX_HORIZON;
use super::super::problem::HorizonProblem;
use super::terms::{NodeVector, Terms};

type Mat3x9 = SMatrix<f64, 3, 9>;
type Mat12 = SMatrix<f64, 12, 12>;
type Vec9 = SVector<f64, 9>;
type Vec12 = SVector<f64, 12>;

const ZERO: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);

/// The stage Hessians over (z_k, u_k), k = 0..N−1.
#[derive(Debug, Clone)]
pub struct Stages {
    h: [Mat12; MAX_HORIZON],
    /// The terms of node k + 1's position alone, gathered as one 3 × 3 curvature: most terms
    /// are of a position (Eq. 7, contact, ground), and each is then 9 products, not 144.
    position: [Matrix3<f64>; MAX_HORIZON],
    horizon: usize,
    dt_s: f64,
}

impl Default for Stages {
    fn default() -> Stages {
        Stages {
            h: [Mat12::zeros(); MAX_HORIZON],
            position: [Matrix3::zeros(); MAX_HORIZON],
            horizon: 0,
            dt_s: 0.0,
        }
    }
}

impl Stages {
    /// Zero stage Hessians for `pr`'s horizon, with the effort R on every input.
    pub fn reset(&mut self, pr: &HorizonProblem) {
        self.horizon = pr.horizon;
        self.dt_s = pr.dt_s;
        self.position[..pr.horizon].fill(Matrix3::zeros());
        for stage in &mut self.h[..pr.horizon] {
            // A whole-matrix store, which becomes a memset; `fill` wrote element by element.
            *stage = Mat12::zeros();
            for axis in 0..3 {
                stage[(9 + axis, 9 + axis)] = pr.weights.r_accel[axis];
            }
        }
    }
}

impl Terms for Stages {
    fn add(&mut self, weight: f64, k: usize, (cp, cv, ca): NodeVector, before: Option<NodeVector>) {
        // Stage k − 1: x_k = A x_{k−1} + B u_{k−1} and a_k = u_{k−1}.
        let dt = self.dt_s;
        let (bp, bv, ba) = before.unwrap_or((ZERO, ZERO, ZERO));
        let mut e = Vec12::zeros();
        e.fixed_rows_mut::<3>(0).copy_from(&(cp + bp));
        e.fixed_rows_mut::<3>(3).copy_from(&(cp * dt + cv + bv));
        e.fixed_rows_mut::<3>(6).copy_from(&ba);
        e.fixed_rows_mut::<3>(9)
            .copy_from(&(cp * (0.5 * dt * dt) + cv * dt + ca));
        if ba == ZERO {
            // No term of the acceleration flown on arriving at node k − 1 (all but the
            // surfaces' barriers): its rows and columns would only add zeros.
            let h = &mut self.h[k - 1];
            for c in (0..6).chain(9..12) {
                let wc = weight * e[c];
                for r in (0..6).chain(9..12) {
                    // As `ger` computes it, (w e_c) e_r + h, to the bit.
                    h[(r, c)] += wc * e[r];
                }
            }
        } else {
            self.h[k - 1].ger(weight, &e, &e, 1.0);
        }
    }

    fn add_position(&mut self, weight: f64, k: usize, dir: Vector3<f64>) {
        self.position[k - 1].ger(weight, &dir, &dir, 1.0);
    }

    fn finish(&mut self) {
        // p_{k+1} = p + Δt v + ½Δt² u: the position's curvature M of stage k spreads as
        // E M Eᵀ with E = (I, Δt I, 0, ½Δt² I) over (p, v, a, u).
        let dt = self.dt_s;
        let scales = [(0, 1.0), (3, dt), (9, 0.5 * dt * dt)];
        for (h, m) in self.h[..self.horizon].iter_mut().zip(&self.position) {
            for &(r, sr) in &scales {
                for &(c, sc) in &scales {
                    let mut block = h.fixed_view_mut::<3, 3>(r, c);
                    block += m * (sr * sc);
                }
            }
        }
    }

    fn add_axes(&mut self, k: usize, weight_p: Vector3<f64>, weight_v: Vector3<f64>) {
        // p_k = p + Δt v + ½Δt² u and v_k = v + Δt u touch three and two entries per axis.
        let dt = self.dt_s;
        let h = &mut self.h[k - 1];
        let mut add = |weight: f64, entries: &[(usize, f64)]| {
            for &(r, er) in entries {
                for &(c, ec) in entries {
                    h[(r, c)] += weight * er * ec;
                }
            }
        };
        for axis in 0..3 {
            let (ip, iv, iu) = (axis, 3 + axis, 9 + axis);
            add(weight_p[axis], &[(ip, 1.0), (iv, dt), (iu, 0.5 * dt * dt)]);
            add(weight_v[axis], &[(iv, 1.0), (iu, dt)]);
        }
    }
}

/// The recursion's feedback and feed-forward of every stage.
#[derive(Debug, Clone)]
pub struct Riccati {
    gains: [(Mat3x9, Vector3<f64>); MAX_HORIZON],
}

impl Default for Riccati {
    fn default() -> Riccati {
        Riccati {
            gains: [(Mat3x9::zeros(), Vector3::zeros()); MAX_HORIZON],
        }
    }
}

/// A 9 × 9 matrix over the stage state z = (p, v, a), column by column: `m[c][r]`.
type Columns9 = [[f64; 9]; 9];

impl Riccati {
    /// The step `d` (length 3N) of the LQ problem of `stages` with the gradient `grad` on the
    /// inputs, input k restricted by the projector `free[k]`.
    ///
    /// Written out element by element over F's and G's blocks, skipping F's zero columns, in
    /// the order of operations nalgebra's products had (each sum in the same order, from its
    /// first product): the same steps bit for bit, at a fraction of the copies.
    pub fn step(&mut self, stages: &Stages, grad: &[f64], free: &[Matrix3<f64>], d: &mut [f64]) {
        let n = stages.horizon;
        let dt = stages.dt_s;
        let (gp, gv) = (0.5 * dt * dt, dt);
        let mut p: Columns9 = [[0.0; 9]; 9];
        let mut p_lin = [0.0; 9];
        for k in (0..n).rev() {
            let h = &stages.h[k];
            let (qzz, quz, quu) = stage_blocks(h, &p, dt);
            let mut qz = [0.0; 9];
            let mut qu = Vector3::zeros();
            for i in 0..3 {
                qz[i] = p_lin[i];
                qz[3 + i] = p_lin[i] * dt + p_lin[3 + i];
                qu[i] = grad[3 * k + i] + p_lin[i] * gp + p_lin[3 + i] * gv + p_lin[6 + i];
            }
            // On the fixed directions the step is zero: identity there, and nothing coupled.
            let pk = &free[k];
            let reduced = pk * quu * pk + (Matrix3::identity() - pk);
            // R > 0 and every term positive semidefinite keep `reduced` positive definite, so
            // it has an inverse (closed form for 3 × 3, cheaper than a factorisation and its
            // ten solves); should rounding break that, the stage takes no Newton step.
            let (gain, feed) = match reduced.try_inverse() {
                Some(inverse) => {
                    let solve = inverse * pk;
                    let mut gain = Mat3x9::zeros();
                    for c in 0..9 {
                        for r in 0..3 {
                            gain[(r, c)] = -(solve[(r, 0)] * quz[c][0]
                                + solve[(r, 1)] * quz[c][1]
                                + solve[(r, 2)] * quz[c][2]);
                        }
                    }
                    (gain, -(solve * qu))
                }
                None => (Mat3x9::zeros(), Vector3::zeros()),
            };
            // P = Q_zz + Q_uzᵀ K and its linear term Q_z + Q_uzᵀ k.
            for (c, column) in p.iter_mut().enumerate() {
                let g = [gain[(0, c)], gain[(1, c)], gain[(2, c)]];
                for (r, entry) in column.iter_mut().enumerate() {
                    *entry = qzz[c][r] + (quz[r][0] * g[0] + quz[r][1] * g[1] + quz[r][2] * g[2]);
                }
            }
            for (r, entry) in p_lin.iter_mut().enumerate() {
                *entry = qz[r] + (quz[r][0] * feed[0] + quz[r][1] * feed[1] + quz[r][2] * feed[2]);
            }
            self.gains[k] = (gain, feed);
        }
        let mut dz = Vec9::zeros();
        for (k, (gain, feed)) in self.gains[..n].iter().enumerate() {
            let du = gain * dz + feed;
            d[3 * k..3 * k + 3].copy_from_slice(du.as_slice());
            let (x, v) = (
                dz.fixed_rows::<3>(0).into_owned(),
                dz.fixed_rows::<3>(3).into_owned(),
            );
            dz.fixed_rows_mut::<3>(0).copy_from(&(x + v * dt + du * gp));
            dz.fixed_rows_mut::<3>(3).copy_from(&(v + du * dt));
            dz.fixed_rows_mut::<3>(6).copy_from(&du);
        }
    }
}

/// Q_zz = H_zz + Fᵀ P F, Q_uz = H_uz + Gᵀ P F (as `quz[c][m]`: column c, input m) and
/// Q_uu = H_uu + Gᵀ P G of one stage, with F z = (p + Δt v, v, 0) and G u = (½Δt² u, Δt u, u).
/// F's last three columns are zero, so P F's are, and Fᵀ P F and Gᵀ P F add nothing there.
fn stage_blocks(h: &Mat12, p: &Columns9, dt: f64) -> (Columns9, [[f64; 3]; 9], Matrix3<f64>) {
    let (gp, gv) = (0.5 * dt * dt, dt);
    // P F: the columns of p, Δt p + v.
    let mut pf = [[0.0; 9]; 6];
    for c in 0..3 {
        pf[c] = p[c];
        for r in 0..9 {
            pf[3 + c][r] = p[c][r] * dt + p[3 + c][r];
        }
    }
    let mut qzz = [[0.0; 9]; 9];
    for (c, column) in qzz.iter_mut().enumerate() {
        for (r, entry) in column.iter_mut().enumerate() {
            *entry = h[(r, c)];
        }
    }
    let mut quz = [[0.0; 3]; 9];
    for c in 0..9 {
        for m in 0..3 {
            quz[c][m] = h[(9 + m, c)];
        }
    }
    for c in 0..6 {
        for r in 0..3 {
            // Fᵀ (P F): its rows are those of p, Δt p + v.
            qzz[c][r] += pf[c][r];
            qzz[c][3 + r] += pf[c][r] * dt + pf[c][3 + r];
            quz[c][r] += pf[c][r] * gp + pf[c][3 + r] * gv + pf[c][6 + r];
        }
    }
    // Gᵀ P G = (Gᵀ P) G.
    let mut quu = h.fixed_view::<3, 3>(9, 9).into_owned();
    for c in 0..3 {
        for r in 0..3 {
            let gt_p = |j: usize| p[j][r] * gp + p[j][3 + r] * gv + p[j][6 + r];
            quu[(r, c)] = quu[(r, c)] + gt_p(c) * gp + gt_p(3 + c) * gv + gt_p(6 + c);
        }
    }
    (qzz, quz, quu)
}
