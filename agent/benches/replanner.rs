//! Solve time per solver (projected gradient, PANOC, Gauss-Newton) at N = 30 and 60 with 0, 5 and 15 neighbours and walls nearby (the
//! vehicle at the mouth of the Fort Benning 5 m alley), each through the barrier constraints'
//! augmented Lagrangian loop as the replanner solves (docs/REPLANNER.md §7). Run:
//! `cargo bench -p agent --bench replanner`.
//!
//! The problems are built from rest and bound what a capped solve costs: with 15 neighbours
//! filling the alley head-on, they have no feasible answer. Problems met in flight, the
//! formation's 15-neighbour crowd among them, are `gauss_newton_cost`'s.

use std::hint::black_box;
use std::path::PathBuf;

use agent::replanner::solver::solve_constrained;
use agent::replanner::{HorizonProblem, Rollout};
use agent::{GaussNewton, NeighbourTable, Panoc, ProjectedGradient, Replanner, Solver};
use config::scenario::SolverKind;
use config::{Map, ReferencePath, Scenario};
use criterion::measurement::WallTime;
use criterion::{BatchSize, BenchmarkGroup, BenchmarkId, Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;

fn scenario(horizon: u32) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let mut s = match config::load_scenario(&path) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    // The replanner values proposed for the scenario (see docs/PERFORMANCE.md).
    let r = &mut s.replanner;
    r.vehicle_g = [0.0005, 0.0005, 0.001];
    r.vehicle_epsilon = 0.0001;
    r.wall_g = [0.05; 3];
    r.wall_epsilon = 0.002;
    r.q_position = [0.5, 0.5, 1.0];
    r.gate = config::scenario::PenaltyGate::SigmaMin;
    r.horizon = horizon;
    r.solver = SolverKind::ProjectedGradient;
    s
}

/// The problem at the alley mouth with `count` neighbours ahead and around, flying towards us.
fn problem(horizon: u32, count: usize) -> (Scenario, HorizonProblem) {
    let s = scenario(horizon);
    let map = Map::from_spec(&s.map);
    let speed = 10.0;
    let reference = ReferencePath {
        start_time_s: 0.0,
        step_s: 0.1,
        positions_m: (0..80)
            .map(|k| [101.0, 110.0 + speed * 0.1 * k as f64, 4.0])
            .collect(),
        velocities_mps: vec![[0.0, speed, 0.0]; 80],
    };
    let mut table = NeighbourTable::new(1.0, agent::Prediction::ConstantVelocity);
    for j in 0..count {
        // In the street and the alley ahead, 6–27 m away, at three altitudes.
        let p = Vector3::new(
            101.0 + [-1.5, 0.0, 1.5][j % 3],
            116.0 + 1.5 * j as f64,
            3.0 + (j % 3) as f64,
        );
        table.update(j as u32 + 1, 0.0, p, Vector3::new(0.0, -5.0, 0.0));
    }
    let mut replanner = match Replanner::new(&s) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    replanner.prepare(
        0.0,
        Vector3::new(101.0, 110.0, 4.0),
        Vector3::new(0.0, speed, 0.0),
        Vector3::zeros(),
        &reference,
        &map,
        Some((3.0, 5.0)),
        &table,
    );
    (s, replanner.problem().clone())
}

/// Solves `pr` once from `start` through the barriers' loop and prints how it ended.
fn print_exit<S: Solver>(
    (label, which): (&str, &str),
    pr: &HorizonProblem,
    start: &[f64],
    solver: &mut S,
    limits: &agent::replanner::SolveLimits,
) {
    let mut p = pr.clone();
    let mut u = start.to_vec();
    match solve_constrained(solver, &mut p, &mut u, limits, &mut Rollout::default()) {
        Ok(r) => eprintln!(
            "{label} {which}: {} iterations ({} outer), cost {:.3}, barrier violation {:.4} m, exit {:?}",
            r.iterations, r.outer_iterations, r.cost, r.violation_m, r.exit
        ),
        Err(e) => eprintln!("{label} {which}: {e}"),
    }
}

/// Prints how one solve of `pr` from `start` ends, then benches it.
fn bench_case<S: Solver>(
    group: &mut BenchmarkGroup<'_, WallTime>,
    (label, name): (String, String),
    pr: &HorizonProblem,
    start: &[f64],
    solver: &mut S,
    limits: &agent::replanner::SolveLimits,
) {
    // The exits the runs report: one solve of each, printed.
    print_exit((&label, &name), pr, start, solver, limits);
    let mut scratch = Rollout::default();
    group.bench_with_input(BenchmarkId::new(name, &label), pr, |b, pr| {
        b.iter_batched_ref(
            || (pr.clone(), start.to_vec()),
            |(p, u)| {
                black_box(
                    solve_constrained(solver, p, u, limits, &mut scratch)
                        .map(|r| r.cost)
                        .unwrap_or(f64::NAN),
                )
            },
            BatchSize::LargeInput,
        )
    });
}

fn bench_solvers(c: &mut Criterion) {
    let mut group = c.benchmark_group("replanner_solve");
    for horizon in [30u32, 60] {
        for count in [0usize, 5, 15] {
            let (s, pr) = problem(horizon, count);
            let n = pr.decision_len();
            let limits = agent::replanner::SolveLimits {
                max_iterations: s.replanner.max_iterations,
                time_budget: std::time::Duration::from_secs_f64(s.replanner.time_budget_ms / 1000.0),
                input_set: agent::replanner::input_set_for(&s),
                tolerance: 1e-4,
            };
            let walls: usize = pr.walls.counts[..=pr.horizon].iter().sum();
            let per_step = walls as f64 / (pr.horizon + 1) as f64;
            let label = format!("N{horizon}_nb{}_walls{per_step:.1}perstep", pr.neighbours.count);
            let mut pg = ProjectedGradient::default();
            let mut panoc = Panoc::new(pr.horizon, 1e-4);
            // Warm start: the converged answer shifted by one step, as in the closed loop.
            let mut solved = vec![0.0; n];
            let mut converge = limits;
            converge.max_iterations = 2000;
            converge.time_budget = std::time::Duration::from_secs(1);
            if let Err(e) = panoc.solve(&pr, &mut solved, &converge) {
                panic!("{e}");
            }
            let mut warm = vec![0.0; n];
            warm[..n - 3].copy_from_slice(&solved[3..]);
            warm[n - 3..].copy_from_slice(&solved[n - 3..]);
            // Gauss-Newton flies from its own first penalty (as the replanner sets it).
            let mut pr_gn = pr.clone();
            pr_gn.barriers.penalty = agent::replanner::newton::FIRST_PENALTY;
            let mut gn = GaussNewton::default();
            for (start, name) in [(&vec![0.0; n], "cold"), (&warm, "warm")] {
                let case = |solver: &str| (label.clone(), format!("{solver}_{name}"));
                bench_case(
                    &mut group,
                    case("projected_gradient"),
                    &pr,
                    start,
                    &mut pg,
                    &limits,
                );
                bench_case(&mut group, case("panoc"), &pr, start, &mut panoc, &limits);
                bench_case(&mut group, case("gauss_newton"), &pr_gn, start, &mut gn, &limits);
            }
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench_solvers
}
criterion_main!(benches);
