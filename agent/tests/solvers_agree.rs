//! The solvers reach the same cost on problems recorded from closed-loop encounters.

mod common;

use std::time::Duration;

use agent::replanner::{GaussNewton, HorizonProblem, SolveLimits};
use agent::{Panoc, ProjectedGradient, Solver};
use common::{flyer, map, open_air, polyline_reference, scenario};

/// Records the problem vehicle 0 solves at every replan of a head-on encounter.
fn recorded_problems(alley: bool) -> Vec<HorizonProblem> {
    // Flown and compared on V itself (Eq. 3–8), the paper's penalties: the barriers' outer
    // loop changes the cost between its inner solves, so no recorded state of it is a fixed
    // target for both solvers.
    let mut s = scenario();
    s.replanner.constraints = config::scenario::PlanConstraints::Penalties;
    let m = if alley { map(&s) } else { open_air(&s) };
    let speed = s.vehicles.cruise_speed_mps;
    let (a, b) = if alley {
        ([101.0, 105.0, 4.0], [101.0, 155.0, 4.0])
    } else {
        ([0.0, 0.0, 10.0], [120.0, 0.0, 10.0])
    };
    let mut flyers = [
        flyer(&s, 0, polyline_reference(0.0, &[a, b], speed)),
        flyer(&s, 1, polyline_reference(0.0, &[b, a], speed)),
    ];
    let band = alley.then_some((3.0, 5.0));
    let mut problems = Vec::new();
    let dt = 0.02;
    for tick in 0..400 {
        let t = tick as f64 * dt;
        if tick % 2 == 0 {
            common::exchange_states(&mut flyers, t, f64::INFINITY);
        }
        for f in flyers.iter_mut() {
            let out = f.vehicle.step(t, dt, &f.reference, &m, band).expect("step");
            if f.vehicle.id == 0
                && out.solve.is_some()
                && f.vehicle.replanner().problem().neighbours.count > 0
            {
                problems.push(f.vehicle.replanner().problem().clone());
            }
        }
    }
    problems
}

/// Solves every third recorded problem with the solvers `a` and `b` (each made per problem)
/// from zero and checks that they reach the same cost within 1 %, or distinct local minima.
fn agree<A: Solver, B: Solver>(
    names: (&str, &str),
    a: impl Fn(&HorizonProblem) -> A,
    b: impl Fn(&HorizonProblem) -> B,
) {
    let s = scenario();
    let limits = SolveLimits {
        max_iterations: 5000,
        time_budget: Duration::from_secs(2),
        input_set: agent::replanner::input_set_for(&s),
        tolerance: 1e-7,
    };
    let (na, nb) = names;
    let mut worst: f64 = 0.0;
    let mut count = 0;
    let mut local_splits = 0;
    for alley in [false, true] {
        for pr in recorded_problems(alley).iter().step_by(3) {
            let n = pr.decision_len();
            let (mut sa, mut sb) = (a(pr), b(pr));
            let mut u1 = vec![0.0; n];
            let mut u2 = vec![0.0; n];
            let r1 = sa.solve(pr, &mut u1, &limits).expect(na);
            let r2 = sb.solve(pr, &mut u2, &limits).expect(nb);
            let (c1, c2) = (pr.cost(&u1), pr.cost(&u2));
            let rel = (c1 - c2).abs() / c1.min(c2).max(1e-9);
            println!(
                "alley {alley}: {na} {c1:.6} ({} it, {:.2} ms), {nb} {c2:.6} ({} it, {:.2} ms), rel diff {rel:.2e}",
                r1.iterations,
                r1.solve_time_s * 1e3,
                r2.iterations,
                r2.solve_time_s * 1e3
            );
            count += 1;
            if rel >= 0.01 {
                // The problem is non-convex (pass left, right or over): check that the two answers
                // are distinct local minima, i.e. each solver, started at the other's answer,
                // stays at the other's cost.
                let mut from_b = u2.clone();
                sa.solve(pr, &mut from_b, &limits).expect("restart");
                let mut from_a = u1.clone();
                sb.solve(pr, &mut from_a, &limits).expect("restart");
                let back1 = (pr.cost(&from_b) - c2).abs() / c2;
                let back2 = (pr.cost(&from_a) - c1).abs() / c1;
                println!(
                    "  distinct local minima? {na} from {nb}'s answer {back1:.2e}, {nb} from {na}'s {back2:.2e}"
                );
                assert!(back1 < 0.01 && back2 < 0.01, "not a local-minimum split");
                local_splits += 1;
            } else {
                worst = worst.max(rel);
            }
        }
    }
    println!(
        "{count} recorded problems: worst relative cost difference {worst:.2e} where both found the same \
         minimum; {local_splits} split into distinct local minima"
    );
    assert!(count >= 5);
    assert!(
        local_splits * 10 <= count,
        "too many local-minimum splits: {local_splits} of {count}"
    );
    assert!(worst < 0.01, "solvers disagree by {worst}");
}

#[test]
fn both_solvers_reach_the_same_cost_within_1_percent_on_recorded_problems() {
    agree(
        ("PG", "PANOC"),
        |_| ProjectedGradient::default(),
        |pr| Panoc::new(pr.horizon, 1e-7),
    );
}

#[test]
fn gauss_newton_reaches_panocs_cost_within_1_percent_on_recorded_problems() {
    agree(
        ("Gauss-Newton", "PANOC"),
        |_| GaussNewton::default(),
        |pr| Panoc::new(pr.horizon, 1e-7),
    );
}
