use nalgebra::Vector3;

use super::*;
use crate::replanner::cost::CostWeights;

/// The shipped scenario, flown with this solver.
fn scenario() -> config::Scenario {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let mut s = config::load_scenario(&path).expect("fort_benning.toml loads");
    s.replanner.solver = config::scenario::SolverKind::GaussNewton;
    s
}

/// A problem of tracking a hovering reference 1 m away in open air, with the tracking
/// quadratic: the cost is a quadratic of the inputs.
fn quadratic_problem() -> HorizonProblem {
    let s = scenario();
    let mut spec = s.replanner.clone();
    spec.tracking_linear_beyond_m = config::scenario::QUADRATIC_TRACKING_BEYOND_M;
    let weights = CostWeights::from_spec(&spec, &s.vehicles);
    let mut pr = HorizonProblem::new(spec.horizon as usize, spec.dt_s, weights);
    pr.initial.position_m = Vector3::new(1.0, -0.5, 10.0);
    for k in 0..=pr.horizon {
        pr.reference_position_m[k] = Vector3::new(0.0, 0.0, 10.0);
    }
    pr
}

fn limits() -> SolveLimits {
    SolveLimits {
        max_iterations: 50,
        time_budget: std::time::Duration::from_secs(10),
        input_set: InputSet::disk(4.0, 2.0),
        tolerance: 1e-6,
    }
}

#[test]
fn one_gauss_newton_step_solves_a_quadratic_problem() {
    let pr = quadratic_problem();
    let mut u = vec![0.0; pr.decision_len()];
    let report = GaussNewton::default()
        .solve(&pr, &mut u, &limits())
        .expect("solve");
    assert_eq!(report.exit, SolveExit::Converged);
    assert_eq!(report.iterations, 1);
    let mut g = vec![0.0; u.len()];
    pr.gradient(&u, &mut g, &mut Rollout::default());
    assert!(g.iter().all(|x| x.abs() < 1e-9), "gradient left {g:?}");
}

#[test]
fn a_bound_the_gradient_pushes_against_is_held_and_the_rest_is_free() {
    let set = InputSet::disk(4.0, 2.0);
    // On the rim, pushed further out: only the rim's tangent is free, and z.
    let a = Vector3::new(4.0, 0.0, 0.0);
    let p = free_projector(&a, &Vector3::new(-1.0, 0.3, 0.0), &set);
    assert_eq!(p * Vector3::x(), Vector3::zeros());
    assert_eq!(p * Vector3::y(), Vector3::y());
    assert_eq!(p * Vector3::z(), Vector3::z());
    // On the rim, pulled inside: everything is free.
    assert_eq!(
        free_projector(&a, &Vector3::new(1.0, 0.0, 0.0), &set),
        Matrix3::identity()
    );
    // At the vertical bound, pushed up: z is held.
    let top = Vector3::new(0.0, 0.0, 2.0);
    let p = free_projector(&top, &Vector3::new(0.0, 0.0, -1.0), &set);
    assert_eq!(p * Vector3::z(), Vector3::zeros());
    assert_eq!(p * Vector3::x(), Vector3::x());
}

#[test]
fn a_reference_out_of_reach_is_followed_at_the_input_sets_rim() {
    // 40 m away: the plan accelerates at the disk's rim, and the step keeps to it.
    let mut pr = quadratic_problem();
    pr.initial.position_m = Vector3::new(40.0, 0.0, 10.0);
    let mut u = vec![0.0; pr.decision_len()];
    let set = limits().input_set;
    let report = GaussNewton::default()
        .solve(&pr, &mut u, &limits())
        .expect("solve");
    assert_eq!(report.exit, SolveExit::Converged, "{report:?}");
    let first = Vector3::new(u[0], u[1], u[2]);
    assert!((first.xy().norm() - set.horizontal_mps2).abs() < 1e-9, "{first}");
    assert!(
        u.chunks(3)
            .all(|a| set.contains(&Vector3::new(a[0], a[1], a[2]), 1e-12))
    );
}

#[test]
fn a_solve_with_the_ground_as_a_constraint_keeps_the_plan_above_it() {
    // A reference 3 m below the ground with the ground's barrier on: the plan stops at the
    // barrier instead of following it down, and the loop converges.
    let s = scenario();
    let mut r = crate::replanner::Replanner::new(&s).expect("replanner");
    // As in lockstep runs: on a loaded machine the shipped wall-time budget would end the
    // solve before it converges.
    r.limits.time_budget = std::time::Duration::MAX;
    let reference = config::ReferencePath {
        start_time_s: 0.0,
        step_s: 100.0,
        positions_m: vec![[0.0, 0.0, -3.0], [0.0, 0.0, -3.0]],
        velocities_mps: vec![[0.0; 3], [0.0; 3]],
    };
    let mut spec = s.map.clone();
    spec.buildings.clear();
    let map = config::Map::from_spec(&spec);
    let neighbours = crate::neighbours::NeighbourTable::default();
    let report = r
        .replan(
            0.0,
            Vector3::new(0.0, 0.0, 2.0),
            Vector3::zeros(),
            Vector3::zeros(),
            &reference,
            &map,
            None,
            &neighbours,
        )
        .expect("solve");
    assert_eq!(report.exit, SolveExit::Converged, "{report:?}");
    let plan = r.plan().expect("plan");
    let lowest = plan.rollout.states[..=plan.horizon]
        .iter()
        .map(|x| x.position_m.z)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest > 0.0, "plan down to {lowest} m");
    assert!(
        report.outer_iterations > 1,
        "no constraint was active: {report:?}"
    );
}
