//! The solver trait, its limits and report, and the paper's projected gradient descent on the
//! input set (Eq. 6, [`InputSet`]) with Armijo backtracking on the projected step, which cannot
//! diverge: every accepted iterate lowers V.

use std::time::{Duration, Instant};

use super::input_set::InputSet;
use super::model::MAX_DECISION;
use super::problem::{HorizonProblem, Rollout};
use crate::error::AgentError;

/// Bounds of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveLimits {
    /// Iteration cap.
    pub max_iterations: u32,
    /// Wall-time budget.
    pub time_budget: Duration,
    /// The input set U of Eq. 6: what the controller can follow.
    pub input_set: InputSet,
    /// Stop when the projected-gradient step norm falls below this.
    pub tolerance: f64,
}

/// Why a solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveExit {
    /// The optimality measure fell below the tolerance.
    Converged,
    /// The iteration cap was reached.
    IterationCap,
    /// The wall-time budget ran out.
    TimeBudget,
    /// No step lowered the cost any more (numerically stationary).
    Stalled,
}

impl SolveExit {
    /// Position in [`config::wire::SOLVE_EXITS`].
    pub fn index(self) -> usize {
        match self {
            SolveExit::Converged => 0,
            SolveExit::IterationCap => 1,
            SolveExit::TimeBudget => 2,
            SolveExit::Stalled => 3,
        }
    }
}

/// What one solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// Iterations taken (inner iterations, summed over the outer loop).
    pub iterations: u32,
    /// Outer (multiplier) iterations of the barrier constraints; 1 without barriers.
    pub outer_iterations: u32,
    /// Largest barrier violation max(0, −g) of the returned plan (m).
    pub violation_m: f64,
    /// Wall time of the solve (s).
    pub solve_time_s: f64,
    /// CPU time of the solving thread in the solve (s); 0 where the solver does not measure it.
    pub solve_cpu_s: f64,
    /// Cost V at the returned inputs.
    pub cost: f64,
    /// Why it stopped.
    pub exit: SolveExit,
}

/// An optimiser of a [`HorizonProblem`] over the input set.
pub trait Solver {
    /// Improves `u` (length 3N, warm start in, solution out, inside the set) within `limits`.
    fn solve(
        &mut self,
        problem: &HorizonProblem,
        u: &mut [f64],
        limits: &SolveLimits,
    ) -> Result<SolveReport, AgentError>;
}

/// Projected gradient descent with Armijo backtracking.
#[derive(Debug, Clone)]
pub struct ProjectedGradient {
    step: f64,
    gradient: [f64; MAX_DECISION],
    candidate: [f64; MAX_DECISION],
    rollout: Rollout,
}

impl Default for ProjectedGradient {
    fn default() -> ProjectedGradient {
        ProjectedGradient {
            step: 0.1,
            gradient: [0.0; MAX_DECISION],
            candidate: [0.0; MAX_DECISION],
            rollout: Rollout::default(),
        }
    }
}

/// Halvings tried before a step is declared stalled.
const MAX_BACKTRACKS: u32 = 40;

impl Solver for ProjectedGradient {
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
        let mut cost = problem.gradient(u, &mut self.gradient[..n], &mut self.rollout);
        check_finite(cost)?;
        // Let the step grow back from the last solve, but start from something sane.
        let mut step = (self.step * 4.0).clamp(1e-6, 10.0);
        let mut iterations = 0;
        let mut exit = SolveExit::IterationCap;
        while iterations < limits.max_iterations {
            if start.elapsed() > limits.time_budget {
                exit = SolveExit::TimeBudget;
                break;
            }
            let mut accepted = false;
            let mut step_norm2 = 0.0;
            for _ in 0..MAX_BACKTRACKS {
                let mut decrease = 0.0;
                step_norm2 = 0.0;
                for ((cand, &ui), &gi) in self.candidate[..n]
                    .iter_mut()
                    .zip(u.iter())
                    .zip(&self.gradient[..n])
                {
                    *cand = ui - step * gi;
                }
                set.project_inputs(&mut self.candidate[..n]);
                for ((&c, &ui), &gi) in self.candidate[..n].iter().zip(u.iter()).zip(&self.gradient[..n]) {
                    let d = c - ui;
                    decrease += gi * d;
                    step_norm2 += d * d;
                }
                let c_new = problem.cost(&self.candidate[..n]);
                // Sufficient decrease of the projected step (upper quadratic model holds).
                if c_new.is_finite() && c_new <= cost + decrease + step_norm2 / (2.0 * step) {
                    accepted = true;
                    cost = c_new;
                    break;
                }
                step *= 0.5;
            }
            iterations += 1;
            if !accepted {
                exit = SolveExit::Stalled;
                break;
            }
            u.copy_from_slice(&self.candidate[..n]);
            // V at the accepted point is the line search's, bit for bit.
            problem.gradient_only(u, &mut self.gradient[..n], &mut self.rollout);
            if step_norm2.sqrt() / step < limits.tolerance {
                exit = SolveExit::Converged;
                break;
            }
            step *= 1.5;
        }
        self.step = step;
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

/// Largest residual max |min(g, μ/ρ)| of the barrier constraints a converged solve may leave
/// (m): every plane kept to within a millimetre, and no multiplier on a slack plane.
pub const BARRIER_TOLERANCE_M: f64 = 0.001;

/// Outer iterations per solve at most (the iteration cap bounds their inner iterations).
pub const MAX_OUTER_ITERATIONS: u32 = 8;

/// A residual that did not fall below this share of the last one raises the penalty.
const SUFFICIENT_DECREASE: f64 = 0.25;

/// Solves the problem with its barrier constraints by the augmented Lagrangian method: inner
/// solves of the augmented cost by `solver`, each followed by the multiplier update, until the
/// inner solve converged and the barrier residual is within [`BARRIER_TOLERANCE_M`]. The
/// iteration cap and the time budget bound all inner iterations together. Without barriers it
/// is one plain solve. The report carries the solve's CPU time.
pub fn solve_constrained<S: Solver>(
    solver: &mut S,
    problem: &mut HorizonProblem,
    u: &mut [f64],
    limits: &SolveLimits,
    scratch: &mut Rollout,
) -> Result<SolveReport, AgentError> {
    // Wall and CPU time over the same span, so the two figures of a solve compare.
    let cpu_start_s = plumbing::cpu_time::thread_cpu_s();
    let start = Instant::now();
    if !problem.barriers.any() {
        let report = solver.solve(problem, u, limits)?;
        return Ok(SolveReport {
            solve_time_s: start.elapsed().as_secs_f64(),
            solve_cpu_s: plumbing::cpu_time::thread_cpu_s() - cpu_start_s,
            ..report
        });
    }
    let n = problem.decision_len();
    let mut iterations = 0;
    let mut outer = 0;
    let mut last_residual = f64::INFINITY;
    let mut violation_m;
    let exit = loop {
        let inner_limits = SolveLimits {
            max_iterations: limits.max_iterations - iterations,
            time_budget: limits.time_budget.saturating_sub(start.elapsed()),
            ..*limits
        };
        let inner = solver.solve(problem, u, &inner_limits)?;
        iterations += inner.iterations;
        outer += 1;
        problem.rollout(&u[..n], scratch);
        let h = problem.horizon;
        let (residual, violation) = problem.barriers.update(&scratch.states[..=h], &u[..n]);
        violation_m = violation;
        match inner.exit {
            SolveExit::TimeBudget => break SolveExit::TimeBudget,
            SolveExit::Converged if residual <= BARRIER_TOLERANCE_M => break SolveExit::Converged,
            _ => {}
        }
        if iterations >= limits.max_iterations || outer >= MAX_OUTER_ITERATIONS {
            break SolveExit::IterationCap;
        }
        if inner.exit == SolveExit::Stalled && residual >= last_residual {
            break SolveExit::Stalled;
        }
        if residual > SUFFICIENT_DECREASE * last_residual {
            let b = &mut problem.barriers;
            b.penalty = (b.penalty * super::barriers::PENALTY_GROWTH).min(super::barriers::MAX_PENALTY);
        }
        last_residual = residual;
    };
    Ok(SolveReport {
        iterations,
        outer_iterations: outer,
        violation_m,
        solve_time_s: start.elapsed().as_secs_f64(),
        solve_cpu_s: plumbing::cpu_time::thread_cpu_s() - cpu_start_s,
        cost: problem.objective(&u[..n]),
        exit,
    })
}

/// An error for a cost that is not finite (the solve cannot go on from it).
pub(super) fn check_finite(cost: f64) -> Result<(), AgentError> {
    if cost.is_finite() {
        Ok(())
    } else {
        Err(AgentError::SolveFailed {
            reason: format!("non-finite cost {cost}"),
        })
    }
}
