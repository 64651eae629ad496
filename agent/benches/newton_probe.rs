//! How many iterations a Newton direction needs on the problems PANOC stops at the cap, and
//! what its step costs: a probe for the replanner's next inner solver, not a solver to fly.
//!
//! The solves of `solve_gap`'s two flights are solved again through the barriers' augmented
//! Lagrangian loop, with the scenario's cap, by PANOC, by a reduced-space Newton method with
//! two steps, and by the flight solver `GaussNewton`:
//! - the exact Hessian by finite differences of the costate gradient (3N gradients), dense;
//! - the flight solver's Gauss-Newton terms assembled into a dense Hessian
//!   (`probe/gauss_newton.rs`) and factored densely;
//! - the flight solver itself, whose step is the same Gauss-Newton step by a Riccati
//!   recursion in O(N). The probe checks that step against the dense one at every warm start.
//!
//! Per iteration the method keeps the input set's active bounds (the disk's rim, the vertical
//! bound) where the gradient pushes out. It solves the Newton system on the free directions,
//! adding a multiple of the identity until the reduced Hessian is positive definite, and
//! backtracks on the projected step. Its stopping test is the projected-gradient residual
//! ‖u − Π(u − γ∇ψ)‖/γ ≤ tolerance with γ = 10⁻³. That residual falls as γ grows, so the test
//! is stricter than PANOC's, whose γ is near 1/L. Rows for the first penalty ρ of 100 (PANOC's
//! in flight) and 1 000 (the flight solver's). The probe's own steps allocate; the flight
//! solver's do not. The times it prints are one run's wall time.
//!
//! `cargo bench -p agent --bench newton_probe` (a plain program; about a minute).

#[path = "../tests/common/mod.rs"]
mod common;
mod flown;
#[path = "probe/gauss_newton.rs"]
mod gauss_newton;

use std::time::Instant;

use agent::replanner::barriers::INITIAL_PENALTY;
use agent::replanner::newton::{free_projector, riccati};
use agent::replanner::{
    GaussNewton, HorizonProblem, InputSet, Rollout, SolveExit, SolveLimits, SolveReport, Solver,
};
use agent::{AgentError, Panoc};
use nalgebra::{DMatrix, DVector, Vector3};

/// Step of the projected-gradient residual of the stopping test.
const RESIDUAL_STEP: f64 = 1e-3;

/// Finite-difference step of the Hessian (m/s²).
const HESSIAN_STEP: f64 = 1e-6;

/// Halvings of the Newton step before a projected-gradient step is taken instead.
const BACKTRACKS: usize = 30;

/// Where the probe's curvature comes from.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Curvature {
    /// Finite differences of the costate gradient: the exact Hessian, at 3N gradients.
    FiniteDifference,
    /// The terms' positive curvature in closed form ([`gauss_newton::hessian`]).
    GaussNewton,
}

/// The reduced-space Newton probe.
struct NewtonProbe {
    curvature: Curvature,
    rollout: Rollout,
    /// Wall time spent computing Newton directions, and how many (for the mean).
    direction_s: f64,
    directions: u32,
}

impl NewtonProbe {
    fn new(curvature: Curvature) -> NewtonProbe {
        NewtonProbe {
            curvature,
            rollout: Rollout::default(),
            direction_s: 0.0,
            directions: 0,
        }
    }
}

/// ‖u − Π(u − γ g)‖/γ.
fn residual(u: &[f64], g: &[f64], set: &InputSet) -> f64 {
    let mut c: Vec<f64> = u.iter().zip(g).map(|(a, b)| a - RESIDUAL_STEP * b).collect();
    set.project_inputs(&mut c);
    let d2: f64 = c.iter().zip(u).map(|(a, b)| (a - b) * (a - b)).sum();
    d2.sqrt() / RESIDUAL_STEP
}

/// The free directions of input k at `u`, orthonormal: x and y (or only the rim's tangent
/// where the disk is active and the gradient pushes out), and z unless at its bound and
/// pushed out.
fn free_at(u: &[f64], g: &[f64], set: &InputSet, k: usize) -> Vec<Vector3<f64>> {
    let on_bound = |x: f64, bound: f64| x.abs() >= bound * (1.0 - 1e-9);
    let (ax, ay, az) = (u[3 * k], u[3 * k + 1], u[3 * k + 2]);
    let r = ax.hypot(ay);
    let mut free = Vec::with_capacity(3);
    if on_bound(r, set.horizontal_mps2) && g[3 * k] * ax + g[3 * k + 1] * ay < 0.0 {
        free.push(Vector3::new(-ay / r, ax / r, 0.0));
    } else {
        free.extend([Vector3::x(), Vector3::y()]);
    }
    if !(on_bound(az, set.vertical_mps2) && g[3 * k + 2] * az < 0.0) {
        free.push(Vector3::z());
    }
    free
}

/// The free directions at `u` as the columns of a 3N-row matrix.
fn free_directions(u: &[f64], g: &[f64], set: &InputSet) -> DMatrix<f64> {
    let n = u.len();
    let mut cols: Vec<DVector<f64>> = Vec::with_capacity(n);
    for k in 0..n / 3 {
        for dir in free_at(u, g, set, k) {
            let mut c = DVector::zeros(n);
            c.fixed_rows_mut::<3>(3 * k).copy_from(&dir);
            cols.push(c);
        }
    }
    DMatrix::from_columns(&cols)
}

impl NewtonProbe {
    /// The symmetrised finite-difference Hessian of the augmented cost at `u` (gradient `g`).
    fn hessian(&mut self, problem: &HorizonProblem, u: &mut [f64], g: &[f64]) -> DMatrix<f64> {
        let n = u.len();
        let mut h = DMatrix::zeros(n, n);
        let mut shifted = vec![0.0; n];
        for i in 0..n {
            let keep = u[i];
            u[i] = keep + HESSIAN_STEP;
            problem.gradient_only(u, &mut shifted, &mut self.rollout);
            u[i] = keep;
            for (r, (a, b)) in shifted.iter().zip(g).enumerate() {
                h[(r, i)] = (a - b) / HESSIAN_STEP;
            }
        }
        (&h + h.transpose()) * 0.5
    }

    /// The Newton step on the free directions, regularised until positive definite.
    fn direction(
        &mut self,
        problem: &HorizonProblem,
        u: &mut [f64],
        g: &[f64],
        set: &InputSet,
    ) -> DVector<f64> {
        let h = match self.curvature {
            Curvature::FiniteDifference => self.hessian(problem, u, g),
            Curvature::GaussNewton => gauss_newton::hessian(problem, u, &mut self.rollout),
        };
        let z = free_directions(u, g, set);
        let reduced = z.transpose() * &h * &z;
        let gradient = z.transpose() * DVector::from_column_slice(g);
        let m = reduced.nrows();
        let scale = (0..m).map(|i| reduced[(i, i)].abs()).fold(1e-9, f64::max);
        let mut shift = 0.0;
        loop {
            let shifted = &reduced + DMatrix::<f64>::identity(m, m) * shift;
            if let Some(ch) = shifted.cholesky() {
                return -(&z * ch.solve(&gradient));
            }
            shift = if shift == 0.0 { 1e-8 * scale } else { shift * 10.0 };
        }
    }
}

/// The flight solver's Riccati step at `u` (gradient `g`).
fn riccati_direction(problem: &HorizonProblem, u: &[f64], g: &[f64], set: &InputSet) -> DVector<f64> {
    let mut rollout = Rollout::default();
    problem.rollout(u, &mut rollout);
    let mut stages = riccati::Stages::default();
    stages.reset(problem);
    agent::replanner::newton::terms::add_terms(problem, u, &rollout, None, &mut stages);
    let at = |v: &[f64], k: usize| Vector3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
    let free: Vec<_> = (0..problem.horizon)
        .map(|k| free_projector(&at(u, k), &at(g, k), set))
        .collect();
    let mut d = vec![0.0; u.len()];
    riccati::Riccati::default().step(&stages, g, &free, &mut d);
    DVector::from_vec(d)
}

/// Moves `u` along `d` (projected, backtracking), or along −g if no Newton step lowers the
/// cost enough; false when neither lowers it.
fn line_search(
    problem: &HorizonProblem,
    u: &mut [f64],
    g: &[f64],
    d: &DVector<f64>,
    cost: f64,
    set: &InputSet,
) -> bool {
    let try_step = |u: &mut [f64], step: &dyn Fn(usize) -> f64, armijo: bool| {
        let mut c: Vec<f64> = (0..u.len()).map(|i| u[i] + step(i)).collect();
        set.project_inputs(&mut c);
        let decrease: f64 = c
            .iter()
            .zip(u.iter())
            .zip(g)
            .map(|((a, b), gi)| gi * (a - b))
            .sum();
        let new = problem.cost(&c);
        let ok = if armijo {
            decrease <= 0.0 && new <= cost + 1e-4 * decrease
        } else {
            new < cost
        };
        if ok {
            u.copy_from_slice(&c);
        }
        ok
    };
    let mut t = 1.0;
    for _ in 0..BACKTRACKS {
        if try_step(u, &|i| t * d[i], true) {
            return true;
        }
        t *= 0.5;
    }
    let mut step = 1e-2;
    for _ in 0..40 {
        if try_step(u, &|i| -step * g[i], false) {
            return true;
        }
        step *= 0.5;
    }
    false
}

impl Solver for NewtonProbe {
    fn solve(
        &mut self,
        problem: &HorizonProblem,
        u: &mut [f64],
        limits: &SolveLimits,
    ) -> Result<SolveReport, AgentError> {
        let n = problem.decision_len();
        let u = &mut u[..n];
        let set = &limits.input_set;
        set.project_inputs(u);
        let mut g = vec![0.0; n];
        let mut iterations = 0;
        let (exit, cost) = loop {
            let cost = problem.gradient(u, &mut g, &mut self.rollout);
            if residual(u, &g, set) <= limits.tolerance {
                break (SolveExit::Converged, cost);
            }
            if iterations >= limits.max_iterations {
                break (SolveExit::IterationCap, cost);
            }
            iterations += 1;
            let start = Instant::now();
            let d = self.direction(problem, u, &g, set);
            self.direction_s += start.elapsed().as_secs_f64();
            self.directions += 1;
            if !line_search(problem, u, &g, &d, cost, set) {
                break (SolveExit::Stalled, cost);
            }
        };
        Ok(SolveReport {
            iterations,
            outer_iterations: 1,
            violation_m: 0.0,
            solve_time_s: 0.0,
            solve_cpu_s: 0.0,
            cost,
            exit,
        })
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// What one Newton variant did on the problems of one kind.
#[derive(Clone, Default)]
struct NewtonTally {
    converged: usize,
    iterations: Vec<f64>,
    outer: Vec<f64>,
}

/// What the solvers did on the problems of one kind.
#[derive(Clone, Default)]
struct Row {
    problems: usize,
    panoc_converged: usize,
    newton: [NewtonTally; 3],
}

/// The probe's own variants, in the order of a [`Row`]'s first two tallies.
const CURVATURES: [Curvature; 2] = [Curvature::FiniteDifference, Curvature::GaussNewton];

/// The names of the tallies in the output: [`CURVATURES`], then the flight solver.
const NAMES: [&str; 3] = [
    "finite differences, dense",
    "Gauss-Newton, dense",
    "GaussNewton (flight solver, Riccati)",
];

/// The largest difference between the Riccati and the dense Gauss-Newton step at the warm
/// starts of `problems`, relative to the step's largest component.
fn riccati_against_dense(problems: &[flown::Flown], limits: &SolveLimits) -> f64 {
    let set = &limits.input_set;
    let mut worst: f64 = 0.0;
    for f in problems {
        let mut u = f.warm.clone();
        set.project_inputs(&mut u);
        let mut g = vec![0.0; u.len()];
        let mut rollout = Rollout::default();
        f.problem.gradient(&u, &mut g, &mut rollout);
        let dense = NewtonProbe::new(Curvature::GaussNewton).direction(&f.problem, &mut u, &g, set);
        let staged = riccati_direction(&f.problem, &u, &g, set);
        worst = worst.max((&dense - staged).amax() / dense.amax().max(1e-12));
    }
    worst
}

/// The probe's step times and the flight solver's CPU per solve and per iteration.
fn print_times(probes: &[NewtonProbe], mut flight_cpu_s: Vec<f64>, flight_iterations: u32) {
    for (p, name) in probes.iter().zip(&NAMES[..2]) {
        println!(
            "Newton direction ({name}): {:.1} µs on average over {} (one run's wall time)",
            1e6 * p.direction_s / f64::from(p.directions.max(1)),
            p.directions
        );
    }
    let total_cpu_s: f64 = flight_cpu_s.iter().sum();
    let solves = flight_cpu_s.len();
    flight_cpu_s.sort_by(f64::total_cmp);
    println!(
        "GaussNewton solves: CPU p50 {:.2} ms, p99 {:.2} ms, {:.1} µs per iteration over {flight_iterations} (both ρ)",
        1e3 * flight_cpu_s[solves / 2],
        1e3 * flight_cpu_s[(solves * 99) / 100],
        1e6 * total_cpu_s / f64::from(flight_iterations.max(1))
    );
}

fn main() {
    let s = common::scenario();
    let problems = flown::solves_of_two_flights(&s);
    let limits = flown::capped_limits(&s);
    let (count, cap) = (problems.len(), limits.max_iterations);
    println!("{count} problems solved in flight; cap {cap} iterations");
    println!(
        "Riccati step against the dense Gauss-Newton one at every warm start: largest difference {:.1e} of the step",
        riccati_against_dense(&problems, &limits)
    );
    println!(
        "| first ρ | kind | problems | PANOC converged | Newton converged, iterations p50, outer p50: {} | {} | {} |",
        NAMES[0], NAMES[1], NAMES[2]
    );
    println!("|---|---|---|---|---|---|---|");
    let mut as_flown = 0;
    let mut probes = CURVATURES.map(NewtonProbe::new);
    let mut flight = GaussNewton::default();
    // CPU of the flight solver's solves and its iterations, for the time per iteration.
    let (mut flight_cpu_s, mut flight_iterations) = (Vec::new(), 0u32);
    for rho in [INITIAL_PENALTY, 1000.0] {
        let mut rows = vec![Row::default(); flown::KINDS.len()];
        for f in &problems {
            let mut panoc = Panoc::new(f.problem.horizon, limits.tolerance);
            let panoc = flown::solve_copy(&mut panoc, &f.problem, &f.warm, &limits, rho);
            if rho == INITIAL_PENALTY {
                as_flown +=
                    usize::from(panoc.exit == f.report.exit && panoc.iterations == f.report.iterations);
            }
            let row = &mut rows[flown::kind(&f.problem, &f.warm)];
            row.problems += 1;
            row.panoc_converged += usize::from(panoc.exit == SolveExit::Converged);
            for (tally, probe) in row.newton.iter_mut().zip(probes.iter_mut()) {
                let newton = flown::solve_copy(probe, &f.problem, &f.warm, &limits, rho);
                if newton.exit == SolveExit::Converged {
                    tally.converged += 1;
                    tally.iterations.push(f64::from(newton.iterations));
                    tally.outer.push(f64::from(newton.outer_iterations));
                }
            }
            let newton = flown::solve_copy(&mut flight, &f.problem, &f.warm, &limits, rho);
            flight_cpu_s.push(newton.solve_cpu_s);
            flight_iterations += newton.iterations;
            let tally = &mut row.newton[2];
            if newton.exit == SolveExit::Converged {
                tally.converged += 1;
                tally.iterations.push(f64::from(newton.iterations));
                tally.outer.push(f64::from(newton.outer_iterations));
            }
        }
        for (kind, row) in flown::KINDS.iter().zip(rows) {
            if row.problems > 0 {
                let share = |c: usize| 100.0 * c as f64 / row.problems as f64;
                let newton = |t: &NewtonTally| {
                    format!(
                        "{:.0} %, {:.0}, {:.0}",
                        share(t.converged),
                        median(t.iterations.clone()),
                        median(t.outer.clone())
                    )
                };
                println!(
                    "| {rho} | {kind} | {} | {:.0} % | {} | {} | {} |",
                    row.problems,
                    share(row.panoc_converged),
                    newton(&row.newton[0]),
                    newton(&row.newton[1]),
                    newton(&row.newton[2])
                );
            }
        }
    }
    print_times(&probes, flight_cpu_s, flight_iterations);
    println!(
        "{as_flown} of {} PANOC re-solves at ρ = {INITIAL_PENALTY} stopped as in flight, at the same iteration",
        problems.len()
    );
}
