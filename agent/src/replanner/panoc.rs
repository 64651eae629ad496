//! PANOC from `optimization_engine` 0.12, fed the same cost and costate gradient as the
//! projected gradient, on the same input set ([`InputSet`] implements OpEn's `Constraint`).
//! The PANOC cache is built once per replanner.
//!
//! PANOC asks for the cost and then the gradient at every line-search candidate. The cost
//! evaluation keeps the barriers' constraint values, and the gradient at the same inputs
//! reuses them instead of computing them again (bit for bit the same gradient).
//!
//! One caveat measured, not hidden: optimization_engine 0.12's `PANOCEngine::init` builds a
//! `LipschitzEstimator` that allocates one workspace `Vec` of 3N floats per solve. Our code
//! allocates nothing per solve; that one allocation is inside the library.

use std::cell::RefCell;
use std::time::Instant;

use optimization_engine::core::ExitStatus;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};

use super::barriers::ConstraintValues;
use super::input_set::InputSet;
use super::model::MAX_DECISION;
use super::problem::{HorizonProblem, Rollout};
use super::solver::{SolveExit, SolveLimits, SolveReport, Solver};
use crate::error::AgentError;

/// L-BFGS memory of the PANOC cache.
const LBFGS_MEMORY: usize = 10;

/// The constraint values of the last cost evaluation, with the inputs they belong to.
struct LastCost {
    /// The inputs, bit for bit.
    u: [u64; MAX_DECISION],
    /// Whether `u` and `values` belong to the current solve.
    valid: bool,
    values: ConstraintValues,
}

impl LastCost {
    /// The values recorded at exactly `u`, if those are the last cost evaluation's.
    fn at(&self, u: &[f64]) -> Option<&ConstraintValues> {
        let same = self.valid && u.iter().zip(&self.u).all(|(x, &bits)| x.to_bits() == bits);
        same.then_some(&self.values)
    }
}

/// PANOC over the input set.
pub struct Panoc {
    cache: PANOCCache,
    decision_len: usize,
    rollout: RefCell<Rollout>,
    last_cost: RefCell<Box<LastCost>>,
}

impl std::fmt::Debug for Panoc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Panoc")
            .field("decision_len", &self.decision_len)
            .finish()
    }
}

impl Panoc {
    /// A PANOC solver for horizon N (decision length 3N).
    pub fn new(horizon: usize, tolerance: f64) -> Panoc {
        let n = 3 * horizon;
        Panoc {
            cache: PANOCCache::new(n, tolerance, LBFGS_MEMORY),
            decision_len: n,
            rollout: RefCell::new(Rollout::default()),
            last_cost: RefCell::new(Box::new(LastCost {
                u: [0; MAX_DECISION],
                valid: false,
                values: ConstraintValues::default(),
            })),
        }
    }
}

impl Solver for Panoc {
    fn solve(
        &mut self,
        problem: &HorizonProblem,
        u: &mut [f64],
        limits: &SolveLimits,
    ) -> Result<SolveReport, AgentError> {
        let start = Instant::now();
        let n = problem.decision_len();
        if n != self.decision_len {
            return Err(AgentError::SolveFailed {
                reason: format!("PANOC built for {} decisions, problem has {n}", self.decision_len),
            });
        }
        let u = &mut u[..n];
        let set: &InputSet = &limits.input_set;
        set.project_inputs(u);
        let rollout = &self.rollout;
        let last_cost = &self.last_cost;
        // The problem changes between solves (and its constraints between replans).
        last_cost.borrow_mut().valid = false;
        let cost = |x: &[f64], c: &mut f64| -> Result<(), SolverError> {
            let mut last = last_cost.borrow_mut();
            *c = problem.cost_recording(x, &mut last.values);
            for (bits, v) in last.u.iter_mut().zip(x) {
                *bits = v.to_bits();
            }
            last.valid = true;
            Ok(())
        };
        let gradient = |x: &[f64], g: &mut [f64]| -> Result<(), SolverError> {
            let last = last_cost.borrow();
            problem.gradient_with(x, g, &mut rollout.borrow_mut(), last.at(x));
            Ok(())
        };
        let definition = Problem::new(set, gradient, cost);
        let mut optimizer = PANOCOptimizer::new(definition, &mut self.cache)
            .with_tolerance(limits.tolerance)
            .with_max_iter(limits.max_iterations.max(1) as usize)
            .with_max_duration(limits.time_budget);
        let status = optimizer.solve(u).map_err(|e| AgentError::SolveFailed {
            reason: format!("PANOC: {e}"),
        })?;
        let exit = match status.exit_status() {
            ExitStatus::Converged => SolveExit::Converged,
            ExitStatus::NotConvergedIterations => SolveExit::IterationCap,
            ExitStatus::NotConvergedOutOfTime => SolveExit::TimeBudget,
        };
        Ok(SolveReport {
            iterations: status.iterations() as u32,
            outer_iterations: 1,
            violation_m: 0.0,
            solve_time_s: start.elapsed().as_secs_f64(),
            solve_cpu_s: 0.0,
            cost: status.cost_value(),
            exit,
        })
    }
}
