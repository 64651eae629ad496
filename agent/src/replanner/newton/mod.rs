//! A projected Gauss-Newton solver of the horizon problem: the replanner's second-order
//! inner solver (`solver = "gauss_newton"`, docs/REPLANNER.md §7).
//!
//! Per iteration it keeps the input set's active bounds (the disk's rim, the vertical bound,
//! or the box's faces) where the gradient pushes out, builds the Gauss-Newton curvature of
//! the augmented cost term by term ([`terms`]), and solves for the step on the free
//! directions by a Riccati recursion over the horizon ([`riccati`]). It backtracks on the
//! projected step (Armijo); should no Newton step lower the cost enough, it takes a
//! projected-gradient step that lowers it at all, and stalls when neither does.
//!
//! Its stopping test is the projected-gradient residual ‖u − Π(u − γ∇ψ)‖/γ ≤ tolerance with
//! a fixed γ = [`RESIDUAL_STEP_S2`]. The residual falls as γ grows, so with a small fixed γ
//! the test is at least as strict as PANOC's, whose γ is near 1/L. Everything is in fixed
//! arrays: a solve allocates nothing.

pub mod riccati;
pub mod terms;

use std::time::Instant;

use nalgebra::{Matrix3, Vector2, Vector3};

use super::barriers::ConstraintValues;
use super::input_set::InputSet;
use super::model::{MAX_DECISION, MAX_HORIZON};
use super::problem::{HorizonProblem, Rollout};
use super::solver::{SolveExit, SolveLimits, SolveReport, Solver};
use crate::error::AgentError;

/// Step γ of the projected-gradient residual of the stopping test (s²·m⁻¹ of the cost's
/// scale: inputs are m/s², the gradient per m/s²).
pub const RESIDUAL_STEP_S2: f64 = 1e-3;

/// First penalty ρ of the barriers' augmented Lagrangian under this solver: a Newton step
/// reaches the constraints from a stiffer start in fewer outer iterations (`newton_probe`:
/// 77–89 % of the hardest flown problems converge from 1 000, 47 % from 100).
pub const FIRST_PENALTY: f64 = 1000.0;

/// Halvings of the Newton step before a projected-gradient step is taken instead.
const BACKTRACKS: usize = 30;

/// Halvings of the projected-gradient fallback before the solve is declared stalled.
const FALLBACK_BACKTRACKS: usize = 40;

/// First step of the projected-gradient fallback.
const FALLBACK_STEP: f64 = 1e-2;

/// Armijo's sufficient-decrease share of the projected step's first-order decrease.
const ARMIJO: f64 = 1e-4;

/// A bound is active within this share of its value.
const ON_BOUND: f64 = 1e-9;

/// The projected Gauss-Newton solver, with its scratch in fixed arrays.
#[derive(Debug, Clone, Default)]
pub struct GaussNewton {
    scratch: Box<Scratch>,
}

#[derive(Debug, Clone)]
struct Scratch {
    gradient: [f64; MAX_DECISION],
    candidate: [f64; MAX_DECISION],
    direction: [f64; MAX_DECISION],
    free: [Matrix3<f64>; MAX_HORIZON],
    rollout: Rollout,
    stages: riccati::Stages,
    riccati: riccati::Riccati,
    values: ConstraintValues,
    floors: [f64; MAX_HORIZON + 1],
}

impl Default for Scratch {
    fn default() -> Scratch {
        Scratch {
            gradient: [0.0; MAX_DECISION],
            candidate: [0.0; MAX_DECISION],
            direction: [0.0; MAX_DECISION],
            free: [Matrix3::identity(); MAX_HORIZON],
            rollout: Rollout::default(),
            stages: riccati::Stages::default(),
            riccati: riccati::Riccati::default(),
            values: ConstraintValues::default(),
            floors: [0.0; MAX_HORIZON + 1],
        }
    }
}

/// ‖u − Π(u − γ g)‖/γ, with `c` as scratch.
fn residual(u: &[f64], g: &[f64], set: &InputSet, c: &mut [f64]) -> f64 {
    for ((ci, ui), gi) in c.iter_mut().zip(u).zip(g) {
        *ci = ui - RESIDUAL_STEP_S2 * gi;
    }
    set.project_inputs(c);
    let d2: f64 = c.iter().zip(u).map(|(a, b)| (a - b) * (a - b)).sum();
    d2.sqrt() / RESIDUAL_STEP_S2
}

/// The projector onto the directions input `a` may move in: all but the bounds that are
/// active and that the descent direction −`g` pushes out of.
pub fn free_projector(a: &Vector3<f64>, g: &Vector3<f64>, set: &InputSet) -> Matrix3<f64> {
    let on_bound = |x: f64, bound: f64| x.abs() >= bound * (1.0 - ON_BOUND);
    let pushed_out = |x: f64, gx: f64| gx * x < 0.0;
    let mut p = Matrix3::zeros();
    if set.per_axis_box {
        for axis in 0..2 {
            if !(on_bound(a[axis], set.horizontal_mps2) && pushed_out(a[axis], g[axis])) {
                p[(axis, axis)] = 1.0;
            }
        }
    } else {
        let r = a.xy().norm();
        if on_bound(r, set.horizontal_mps2) && g.xy().dot(&a.xy()) < 0.0 {
            // Only along the rim.
            let t = Vector2::new(-a.y / r, a.x / r);
            p.fixed_view_mut::<2, 2>(0, 0).copy_from(&(t * t.transpose()));
        } else {
            p[(0, 0)] = 1.0;
            p[(1, 1)] = 1.0;
        }
    }
    if !(on_bound(a.z, set.vertical_mps2) && pushed_out(a.z, g.z)) {
        p[(2, 2)] = 1.0;
    }
    p
}

impl Scratch {
    /// The Gauss-Newton direction at `u` into `direction`; `rollout` holds `u`'s states,
    /// `gradient` its gradient and `values` its constraint values.
    fn direction(&mut self, problem: &HorizonProblem, u: &[f64], set: &InputSet) {
        let n = problem.horizon;
        for k in 0..n {
            let at = |v: &[f64]| Vector3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
            self.free[k] = free_projector(&at(u), &at(&self.gradient), set);
        }
        self.stages.reset(problem);
        terms::add_terms(problem, u, &self.rollout, Some(&self.values), &mut self.stages);
        self.riccati.step(
            &self.stages,
            &self.gradient[..3 * n],
            &self.free[..n],
            &mut self.direction[..3 * n],
        );
    }

    /// Moves to Π(u + t d) with Armijo backtracking on t, or else to the first projected
    /// gradient step that lowers the cost; the new cost, or `None` when neither lowers it.
    fn line_search(
        &mut self,
        problem: &HorizonProblem,
        u: &mut [f64],
        cost: f64,
        set: &InputSet,
    ) -> Option<f64> {
        let n = u.len();
        let mut trial = Trial {
            problem,
            set,
            u,
            gradient: &self.gradient[..n],
            candidate: &mut self.candidate[..n],
            values: &mut self.values,
            floors: &self.floors,
        };
        let d = &self.direction[..n];
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..BACKTRACKS {
            // Armijo: new ≤ cost + ARMIJO · decrease, for a step that decreases to first order.
            let armijo =
                |decrease: f64| (decrease <= 0.0).then_some((cost + ARMIJO * decrease, Bound::AtMost));
            accepted = trial.at(|i| t * d[i], armijo);
            if accepted.is_some() {
                break;
            }
            t *= 0.5;
        }
        let mut step = FALLBACK_STEP;
        for _ in 0..FALLBACK_BACKTRACKS {
            if accepted.is_some() {
                break;
            }
            let g = trial.gradient;
            accepted = trial.at(|i| -step * g[i], |_| Some((cost, Bound::Below)));
            step *= 0.5;
        }
        if accepted.is_some() {
            u.copy_from_slice(&self.candidate[..n]);
        }
        accepted
    }
}

/// How a candidate's cost must compare with the line search's limit.
#[derive(Clone, Copy)]
enum Bound {
    /// At most the limit.
    AtMost,
    /// Strictly below it.
    Below,
}

/// One line search's candidates Π(u + step) and what they are judged by.
struct Trial<'a> {
    problem: &'a HorizonProblem,
    set: &'a InputSet,
    u: &'a [f64],
    gradient: &'a [f64],
    candidate: &'a mut [f64],
    values: &'a mut ConstraintValues,
    floors: &'a [f64],
}

impl Trial<'_> {
    /// Fills the candidate Π(u + step); its cost if it keeps the limit that `limit` sets from
    /// its first-order decrease (none: rejected without a cost). The constraint values are
    /// then the candidate's. A cost sure to break the limit is not computed to its end.
    fn at(
        &mut self,
        step: impl Fn(usize) -> f64,
        limit: impl Fn(f64) -> Option<(f64, Bound)>,
    ) -> Option<f64> {
        for (i, c) in self.candidate.iter_mut().enumerate() {
            *c = self.u[i] + step(i);
        }
        self.set.project_inputs(self.candidate);
        let decrease: f64 = self
            .candidate
            .iter()
            .zip(self.u)
            .zip(self.gradient)
            .map(|((c, ui), gi)| gi * (c - ui))
            .sum();
        let (limit, bound) = limit(decrease)?;
        let new = self
            .problem
            .cost_recording_within(self.candidate, self.values, (limit, self.floors));
        let kept = match bound {
            Bound::AtMost => new <= limit,
            Bound::Below => new < limit,
        };
        (new.is_finite() && kept).then_some(new)
    }
}

impl Solver for GaussNewton {
    fn solve(
        &mut self,
        problem: &HorizonProblem,
        u: &mut [f64],
        limits: &SolveLimits,
    ) -> Result<SolveReport, AgentError> {
        let start = Instant::now();
        let n = problem.decision_len();
        let u = &mut u[..n];
        let set = &limits.input_set;
        set.project_inputs(u);
        let s = &mut *self.scratch;
        problem.cost_floors(&mut s.floors);
        // The constraint values kept here, and by every accepted line-search candidate, are
        // those of `u` when the curvature's terms are built.
        let mut cost = problem.cost_recording(u, &mut s.values);
        problem.gradient_with(u, &mut s.gradient[..n], &mut s.rollout, Some(&s.values));
        super::solver::check_finite(cost)?;
        let mut iterations = 0;
        let exit = loop {
            if residual(u, &s.gradient[..n], set, &mut s.candidate[..n]) <= limits.tolerance {
                break SolveExit::Converged;
            }
            if iterations >= limits.max_iterations {
                break SolveExit::IterationCap;
            }
            if start.elapsed() > limits.time_budget {
                break SolveExit::TimeBudget;
            }
            iterations += 1;
            s.direction(problem, u, set);
            match s.line_search(problem, u, cost, set) {
                Some(new) => cost = new,
                None => break SolveExit::Stalled,
            }
            problem.gradient_with(u, &mut s.gradient[..n], &mut s.rollout, Some(&s.values));
        };
        Ok(SolveReport {
            iterations,
            outer_iterations: 1,
            violation_m: 0.0,
            solve_time_s: start.elapsed().as_secs_f64(),
            solve_cpu_s: 0.0,
            cost,
            exit,
        })
    }
}

#[cfg(test)]
mod tests;
