//! The Gauss-Newton solver allocates nothing per solve, through the barriers' augmented
//! Lagrangian loop, on problems recorded in a closed-loop encounter (measured by a counting
//! allocator).

mod common;
#[path = "counting/mod.rs"]
mod counting;

use std::time::Duration;

use agent::replanner::solver::solve_constrained;
use agent::replanner::{GaussNewton, HorizonProblem, Rollout, SolveExit, SolveLimits};
use common::{flyer, map, polyline_reference, scenario};
use counting::allocations;

/// The problems and warm starts vehicle 0 solves in the 5 m alley, head-on, with barriers.
fn recorded() -> Vec<(HorizonProblem, Vec<f64>)> {
    let mut s = scenario();
    s.replanner.solver = config::scenario::SolverKind::GaussNewton;
    let m = map(&s);
    let speed = s.vehicles.cruise_speed_mps;
    let (a, b) = ([101.0, 105.0, 4.0], [101.0, 155.0, 4.0]);
    let mut flyers = [
        flyer(&s, 0, polyline_reference(0.0, &[a, b], speed)),
        flyer(&s, 1, polyline_reference(0.0, &[b, a], speed)),
    ];
    let mut out = Vec::new();
    let dt = 0.02;
    for tick in 0..300 {
        let t = tick as f64 * dt;
        if tick % 2 == 0 {
            common::exchange_states(&mut flyers, t, f64::INFINITY);
        }
        for f in flyers.iter_mut() {
            let id = f.vehicle.id;
            f.vehicle
                .step_observed(t, dt, &f.reference, &m, Some((3.0, 5.0)), |pr, warm| {
                    if id == 0 {
                        out.push((pr.clone(), warm.to_vec()));
                    }
                })
                .expect("step");
        }
    }
    out
}

#[test]
fn a_gauss_newton_solve_with_barriers_allocates_nothing() {
    let s = scenario();
    let mut problems = recorded();
    let limits = SolveLimits {
        max_iterations: s.replanner.max_iterations,
        time_budget: Duration::from_secs(10),
        input_set: agent::replanner::input_set_for(&s),
        tolerance: 1e-4,
    };
    let mut solver = GaussNewton::default();
    let mut scratch = Box::new(Rollout::default());
    let (mut constrained, mut converged) = (0, 0);
    let before = allocations();
    for (pr, warm) in problems.iter_mut() {
        constrained += usize::from(pr.barriers.any());
        let r = solve_constrained(&mut solver, pr, warm, &limits, &mut scratch).expect("solve");
        converged += usize::from(r.exit == SolveExit::Converged);
    }
    let allocated = allocations() - before;
    println!(
        "{} solves ({constrained} with barriers, {converged} converged): {allocated} allocations",
        problems.len()
    );
    assert!(constrained > 10, "too few solves had barriers: {constrained}");
    assert_eq!(allocated, 0);
}
