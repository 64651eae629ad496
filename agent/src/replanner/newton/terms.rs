//! The Gauss-Newton curvature of the augmented cost, term by term in closed form.
//!
//! Each term's curvature is kept where it is positive semidefinite: the tracking term (the
//! pseudo-Huber is convex), the effort, S(x)'s active hinges, the contact penalty, the
//! positive part of Eq. 7's curvature, and ρ ∇g ∇gᵀ of every constraint the augmented
//! Lagrangian holds active. The curvature of h itself inside a constraint, and Eq. 7's
//! negative part, are left out: what is kept is a sum of weighted outer products of
//! gradients, so the Hessian it builds is positive semidefinite, and with the effort R
//! positive definite.

use nalgebra::Vector3;

use super::super::barriers::{ConstraintValues, Node};
use super::super::cost::Gate;
use super::super::problem::{HorizonProblem, Rollout};

/// ∂/∂p, ∂/∂v and ∂/∂a of a term at one node (a is the input flown on arriving there).
pub type NodeVector = (Vector3<f64>, Vector3<f64>, Vector3<f64>);

/// Where the curvature's terms go: each is `weight` times the outer product of a gradient
/// given by its node vectors at nodes k − 1 (if any) and k. The effort R is not a term.
pub trait Terms {
    /// Adds one term.
    fn add(&mut self, weight: f64, k: usize, at: NodeVector, before: Option<NodeVector>);

    /// Adds a term of the position of node k alone: `weight` (dir·∂p)².
    fn add_position(&mut self, weight: f64, k: usize, dir: Vector3<f64>) {
        self.add(weight, k, (dir, ZERO, ZERO), None);
    }

    /// Ends the terms of one point (for sinks that gather terms before placing them).
    fn finish(&mut self) {}

    /// Adds the axis-aligned terms weight_p[i] (∂p_i)² + weight_v[i] (∂v_i)² of node k.
    fn add_axes(&mut self, k: usize, weight_p: Vector3<f64>, weight_v: Vector3<f64>) {
        for axis in 0..3 {
            let unit = Vector3::ith(axis, 1.0);
            self.add(weight_p[axis], k, (unit, ZERO, ZERO), None);
            self.add(weight_v[axis], k, (ZERO, unit, ZERO), None);
        }
    }
}

const ZERO: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);

/// The positive curvature of Eq. 7's P at p against η, as a weight and a direction.
fn collision_curvature(
    p: &Vector3<f64>,
    eta: &Vector3<f64>,
    g: &Vector3<f64>,
    epsilon: f64,
    gate: Gate,
) -> Option<(f64, Vector3<f64>)> {
    let d = p - eta;
    let gd = d.component_mul(g);
    let q = gd.dot(&d);
    if let Gate::Inside { d2_threshold } = gate
        && q >= d2_threshold
    {
        return None;
    }
    // P = 1/(q + ε): d²P/dq² ∇q ∇qᵀ with ∇q = 2 G d.
    Some((2.0 / (q + epsilon).powi(3), gd * 2.0))
}

/// The tracking term's curvature at node k: the pseudo-Huber's, or the quadratic's.
fn add_tracking(a: &mut impl Terms, pr: &HorizonProblem, k: usize, rollout: &Rollout) {
    let w = &pr.weights;
    let x = &rollout.states[k];
    let tw = if k == pr.horizon { w.terminal_weight } else { 1.0 };
    let e = x.position_m - pr.reference_position_m[k];
    let qe = e.component_mul(&w.q_position);
    if w.tracking_linear_beyond_m < config::scenario::QUADRATIC_TRACKING_BEYOND_M {
        let d2 = w.tracking_linear_beyond_m * w.tracking_linear_beyond_m * w.q_position.x;
        let s = 1.0 / (1.0 + qe.dot(&e) / d2).sqrt();
        a.add_axes(k, w.q_position * (tw * s), w.q_velocity * tw);
        a.add_position(-tw * s * s * s / d2, k, qe);
    } else {
        a.add_axes(k, w.q_position * tw, w.q_velocity * tw);
    }
}

/// The node-local terms of node k: tracking, S(x), Eq. 7 and the contact penalty.
fn add_node_terms(a: &mut impl Terms, pr: &HorizonProblem, k: usize, rollout: &Rollout) {
    let w = &pr.weights;
    let x = &rollout.states[k];
    add_tracking(a, pr, k, rollout);
    let v = &x.velocity_mps;
    let speed = v.xy().norm();
    if speed > pr.speed_limit_mps[k] {
        let along = Vector3::new(v.x / speed, v.y / speed, 0.0);
        a.add(w.s_weight, k, (ZERO, along, ZERO), None);
    }
    if v.z.abs() > w.max_climb_mps {
        a.add(w.s_weight, k, (ZERO, Vector3::z(), ZERO), None);
    }
    let z = x.position_m.z;
    let outside_band = pr.band.is_some_and(|(lo, hi)| z < lo || z > hi);
    for active in [outside_band, z < w.radius_m] {
        if active {
            a.add_position(w.s_weight, k, Vector3::z());
        }
    }
    for j in 0..pr.neighbours.count {
        let eta = pr.neighbour_at(j, k);
        if let Some((weight, dir)) = collision_curvature(
            &x.position_m,
            &eta,
            &w.vehicle_g,
            w.vehicle_epsilon,
            w.vehicle_gate,
        ) {
            a.add_position(weight, k, dir);
        }
    }
    let m = pr.walls.counts[k];
    for (q, n) in pr.walls.points[k][..m].iter().zip(&pr.walls.normals[k][..m]) {
        if let Some((weight, dir)) =
            collision_curvature(&x.position_m, q, &w.wall_g, w.wall_epsilon, w.wall_gate)
        {
            a.add_position(weight, k, dir);
        }
        if *n != ZERO && w.contact_distance_m - n.dot(&(x.position_m - q)) > 0.0 {
            a.add_position(w.contact_weight, k, *n);
        }
    }
}

/// ρ ∇g ∇gᵀ of every constraint of step k that the augmented Lagrangian holds active
/// (g < μ/ρ: where its term is the quadratic, not zero); `known` holds the constraint values
/// at `u` when the cost evaluation kept them.
fn add_constraints(
    a: &mut impl Terms,
    pr: &HorizonProblem,
    (k, rollout, u): (usize, &Rollout, &[f64]),
    known: Option<&ConstraintValues>,
) {
    let b = &pr.barriers;
    let rho = b.penalty;
    let (before, at): (Node<'_>, Node<'_>) =
        (b.node(&rollout.states, u, k - 1), b.node(&rollout.states, u, k));
    for j in 0..b.counts[k] {
        let plane = &b.planes[k][j];
        let g = known.map_or_else(|| plane.constraint(before, at, b.lag_s), |v| v.planes[k][j]);
        if g < b.multipliers[k][j] / rho {
            let (gp, gv, ga) = plane.gradient(before, b.lag_s);
            let back = (gp * -plane.keep, gv * -plane.keep, ga * -plane.keep);
            a.add(rho, k, plane.constraint_gradient_at(at, b.lag_s), Some(back));
        }
    }
    for j in 0..b.neighbour_counts[k] {
        let nb = &b.neighbours[k][j];
        let g = known.map_or_else(|| nb.constraint(before.x, at.x, b.lag_s), |v| v.neighbours[k][j]);
        if g < b.neighbour_multipliers[k][j] / rho {
            let (ap, av) = nb.gradient(at.x, 1, b.lag_s);
            let (bp, bv) = nb.gradient(before.x, 0, b.lag_s);
            a.add(rho, k, (ap, av, ZERO), Some((bp * -nb.keep, bv * -nb.keep, ZERO)));
        }
    }
}

/// Every term of the Gauss-Newton curvature of `pr`'s augmented cost at `u`, into `terms`
/// (`rollout` must hold `u`'s states, and `known`, if given, its constraint values as
/// [`HorizonProblem::cost_recording`] kept them).
pub fn add_terms(
    pr: &HorizonProblem,
    u: &[f64],
    rollout: &Rollout,
    known: Option<&ConstraintValues>,
    terms: &mut impl Terms,
) {
    for k in 1..=pr.horizon {
        add_node_terms(terms, pr, k, rollout);
        if pr.barriers.enabled {
            add_constraints(terms, pr, (k, rollout, u), known);
        }
    }
    terms.finish();
}
