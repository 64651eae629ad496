//! What one Gauss-Newton iteration costs: the flight solver's CPU per iteration and per solve on
//! the solves met in flight, and a fingerprint of every answer, so that a change meant to make
//! the iterations cheaper can show that it kept them the same bit for bit.
//!
//! Two sets of solves met in flight, recorded in process just before they were solved
//! ([`flown`]), are solved again by `GaussNewton` through the barriers' augmented Lagrangian
//! loop, from the flight solver's first penalty, with the scenario's cap and no time budget (as
//! in lockstep):
//! - `solve_gap`'s two flights: the head-on pair in the 5 m alley and the crowd at
//!   `sw_warehouse`, hard problems near buildings;
//! - the first 12 s of the scenario's 4 × 4 formation as its teams part, in open air: the
//!   problems with 15 neighbours, the replanner bench's crowd met in flight (that bench's own
//!   15-neighbour case is built from rest and has no feasible answer).
//!
//! Each round solves a set once; the figures are the median of the rounds.
//!
//! `cargo bench -p agent --bench gauss_newton_cost` (a plain program; about 30 s). The number
//! of rounds is `ROUNDS` (default 7).

#[path = "../tests/common/mod.rs"]
mod common;
mod flown;

use agent::replanner::newton::FIRST_PENALTY;
use agent::replanner::solver::solve_constrained;
use agent::replanner::{GaussNewton, Rollout, SolveExit};

/// FNV-1a over 64-bit words.
fn fnv(hash: u64, word: u64) -> u64 {
    word.to_le_bytes()
        .iter()
        .fold(hash, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
}

/// The median of `v`.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One round's figures.
struct Round {
    cpu_per_iteration_s: f64,
    p50_s: f64,
    p99_s: f64,
    iterations: u32,
    converged: usize,
    fingerprint: u64,
}

/// Solves every problem once.
fn round(problems: &[&flown::Flown], limits: &agent::replanner::SolveLimits) -> Round {
    let mut solver = GaussNewton::default();
    let mut scratch = Rollout::default();
    let (mut cpu_s, mut iterations, mut converged) = (Vec::with_capacity(problems.len()), 0, 0);
    let mut fingerprint = 0xcbf2_9ce4_8422_2325;
    for f in problems {
        let mut p = f.problem.clone();
        p.barriers.penalty = FIRST_PENALTY;
        let mut u = f.warm.clone();
        let report = solve_constrained(&mut solver, &mut p, &mut u, limits, &mut scratch).expect("solve");
        cpu_s.push(report.solve_cpu_s);
        iterations += report.iterations;
        converged += usize::from(report.exit == SolveExit::Converged);
        fingerprint = fnv(fingerprint, u64::from(report.iterations));
        fingerprint = u.iter().fold(fingerprint, |h, x| fnv(h, x.to_bits()));
    }
    let total_s: f64 = cpu_s.iter().sum();
    cpu_s.sort_by(f64::total_cmp);
    Round {
        cpu_per_iteration_s: total_s / f64::from(iterations.max(1)),
        p50_s: cpu_s[cpu_s.len() / 2],
        p99_s: cpu_s[cpu_s.len() * 99 / 100],
        iterations,
        converged,
        fingerprint,
    }
}

/// Solves `problems` in `rounds` rounds and prints the figures as one line of `label`.
fn report(label: &str, problems: &[&flown::Flown], limits: &agent::replanner::SolveLimits, rounds: usize) {
    let runs: Vec<Round> = (0..rounds.max(1)).map(|_| round(problems, limits)).collect();
    let first = &runs[0];
    assert!(
        runs.iter().all(|r| r.fingerprint == first.fingerprint),
        "the rounds gave different answers"
    );
    let field = |f: fn(&Round) -> f64| median(runs.iter().map(f).collect());
    println!(
        "{label}: {} problems, {} converged ({:.1} %), {} iterations; CPU, median of {} rounds: \
         {:.1} µs per iteration, solve p50 {:.3} ms, p99 {:.3} ms; answers {:016x}",
        problems.len(),
        first.converged,
        100.0 * first.converged as f64 / problems.len().max(1) as f64,
        first.iterations,
        runs.len(),
        1e6 * field(|r| r.cpu_per_iteration_s),
        1e3 * field(|r| r.p50_s),
        1e3 * field(|r| r.p99_s),
        first.fingerprint
    );
}

fn main() {
    let rounds: usize = std::env::var("ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(7);
    let s = common::scenario();
    let limits = flown::capped_limits(&s);
    println!("GaussNewton, cap {} iterations", limits.max_iterations);
    let hard = flown::solves_of_two_flights(&s);
    report(
        "alley pair and warehouse crowd",
        &hard.iter().collect::<Vec<_>>(),
        &limits,
        rounds,
    );
    let formation = flown::solves_of_the_formation(&s);
    let crowded: Vec<&flown::Flown> = formation
        .iter()
        .filter(|f| f.problem.neighbours.count == 15)
        .collect();
    report("formation, 15 neighbours", &crowded, &limits, rounds);
    report(
        "formation, all",
        &formation.iter().collect::<Vec<_>>(),
        &limits,
        rounds,
    );
}
