//! How the replanner's solves end on problems met in flight, by kind of problem.
//!
//! Every solve of two closed-loop flights (a head-on pair in the 5 m alley, and the crowd of
//! four chased at `sw_warehouse`) is recorded just before it is solved, with its warm start,
//! multipliers and penalty as the replanner had them. Each is solved again through the
//! barriers' augmented Lagrangian loop, as the replanner solves it: with the scenario's cap,
//! and with 2 000 iterations as the reference. The problems are sorted as in
//! docs/REPLANNER.md §7 ("Which solves stop at the cap"): near buildings or not, and with a
//! neighbour inside Eq. 7's gate or not, both along the warm start. Per kind and solver it
//! prints the share converged within the cap, the iterations a converged reference took, the
//! cost gap of the capped plan, the barrier violation it leaves, and its CPU time.
//!
//! `cargo bench -p agent --bench solve_gap` (a plain program; its CPU times are one run's).

#[path = "../tests/common/mod.rs"]
mod common;
mod flown;

use agent::replanner::{HorizonProblem, SolveExit, SolveLimits, SolveReport};
use agent::{Panoc, ProjectedGradient};
use common::scenario;
use flown::{Flown, KINDS, kind};

/// Iterations of the reference solves.
const REFERENCE_ITERATIONS: u32 = 2000;

/// Solves a copy of `pr` from `warm` with the solver named `solver`: from the penalty it was
/// recorded with, or for `gauss_newton` from the first penalty that solver flies with.
fn solve(solver: &str, pr: &HorizonProblem, warm: &[f64], limits: &SolveLimits) -> SolveReport {
    let rho = pr.barriers.penalty;
    match solver {
        "panoc" => {
            let mut s = Panoc::new(pr.horizon, limits.tolerance);
            flown::solve_copy(&mut s, pr, warm, limits, rho)
        }
        "gauss_newton" => {
            let rho = agent::replanner::newton::FIRST_PENALTY;
            flown::solve_copy(&mut agent::GaussNewton::default(), pr, warm, limits, rho)
        }
        _ => flown::solve_copy(&mut ProjectedGradient::default(), pr, warm, limits, rho),
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// What the solves of one kind did.
#[derive(Default)]
struct Tally {
    problems: usize,
    converged: usize,
    reference_iterations: Vec<f64>,
    gap: Vec<f64>,
    violation_m: Vec<f64>,
    cpu_us: Vec<f64>,
}

impl Tally {
    fn row(&mut self, solver: &str, kind: &str) -> String {
        for v in [
            &mut self.reference_iterations,
            &mut self.gap,
            &mut self.violation_m,
            &mut self.cpu_us,
        ] {
            v.sort_by(f64::total_cmp);
        }
        let p = |v: &[f64], q: f64| percentile(v, q);
        format!(
            "| {solver} | {kind} | {} | {:.0} % | {:.0} / {:.0} | {:.2} / {:.2} % | {:.3} m | {:.0} / {:.0} µs |",
            self.problems,
            100.0 * self.converged as f64 / self.problems.max(1) as f64,
            p(&self.reference_iterations, 0.5),
            p(&self.reference_iterations, 0.9),
            100.0 * p(&self.gap, 0.5),
            100.0 * p(&self.gap, 0.99),
            p(&self.violation_m, 0.99),
            p(&self.cpu_us, 0.5),
            p(&self.cpu_us, 0.99),
        )
    }
}

fn main() {
    let s = scenario();
    let problems = flown::solves_of_two_flights(&s);
    let capped = flown::capped_limits(&s);
    let reference = SolveLimits {
        max_iterations: REFERENCE_ITERATIONS,
        ..capped
    };
    println!(
        "{} problems solved in flight (alley head-on, crowd at sw_warehouse); cap {} iterations, reference {}",
        problems.len(),
        capped.max_iterations,
        REFERENCE_ITERATIONS
    );
    println!(
        "| solver | kind | problems | converged within the cap | reference iterations p50 / p90 | cost gap p50 / p99 | violation left p99 | CPU p50 / p99 |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    // The flights' solver is the scenario's: its re-solves must do what the flight did.
    let flown_solver = match s.replanner.solver {
        config::scenario::SolverKind::Panoc => "panoc",
        config::scenario::SolverKind::ProjectedGradient => "projected_gradient",
        config::scenario::SolverKind::GaussNewton => "gauss_newton",
    };
    let mut as_flown = 0;
    for solver in ["panoc", "gauss_newton", "projected_gradient"] {
        let mut tallies: [Tally; 4] = Default::default();
        let mut all = Tally::default();
        for Flown {
            problem: pr,
            warm,
            report,
        } in &problems
        {
            let at_cap = solve(solver, pr, warm, &capped);
            if solver == flown_solver {
                as_flown += usize::from(at_cap.exit == report.exit && at_cap.iterations == report.iterations);
            }
            let best = solve(solver, pr, warm, &reference);
            for t in [&mut tallies[kind(pr, warm)], &mut all] {
                t.problems += 1;
                t.converged += usize::from(at_cap.exit == SolveExit::Converged);
                if best.exit == SolveExit::Converged {
                    t.reference_iterations.push(f64::from(best.iterations));
                }
                t.gap.push((at_cap.cost - best.cost) / best.cost.abs().max(1e-9));
                t.violation_m.push(at_cap.violation_m);
                t.cpu_us.push(at_cap.solve_cpu_s * 1e6);
            }
        }
        for (t, kind) in tallies.iter_mut().zip(KINDS) {
            if t.problems > 0 {
                println!("{}", t.row(solver, kind));
            }
        }
        println!("{}", all.row(solver, "all"));
    }
    println!(
        "{as_flown} of {} re-solves with the flights' solver ({flown_solver}) stopped as in flight, at the same iteration",
        problems.len()
    );
}
