//! `wall_updates`: after a solve the walls are found again along its plan and the problem is
//! solved again, so planes found along a warm start that goes straight on do not hold the plan
//! out of a turn.

mod common;

use agent::NeighbourTable;
use nalgebra::Vector3;

/// One replan of a vehicle flying east along the street south of the 5 m alley, whose
/// reference turns north into the alley: the plan's end and the walls of its last solve.
fn turn_into_the_alley(solver: config::scenario::SolverKind, updates: u32) -> (Vector3<f64>, Vec<usize>) {
    let mut s = common::scenario();
    s.replanner.solver = solver;
    s.replanner.wall_updates = updates;
    // Every exit the iterations', as in lockstep: this machine's load does not decide.
    s.replanner.time_budget_ms = 10_000.0;
    let m = common::map(&s);
    let speed = s.vehicles.cruise_speed_mps;
    let reference = common::polyline_reference(
        0.0,
        &[[93.0, 121.5, 4.0], [101.0, 121.5, 4.0], [101.0, 150.0, 4.0]],
        speed,
    );
    let mut replanner = agent::Replanner::new(&s).expect("replanner");
    replanner
        .replan(
            0.0,
            Vector3::new(93.0, 121.5, 4.0),
            Vector3::new(speed, 0.0, 0.0),
            Vector3::zeros(),
            &reference,
            &m,
            Some((3.0, 5.0)),
            &NeighbourTable::default(),
        )
        .expect("solve");
    let plan = replanner.plan().expect("plan");
    let pr = replanner.problem();
    (
        plan.rollout.states[plan.horizon].position_m,
        pr.walls.counts[..=pr.horizon].to_vec(),
    )
}

/// Gauss-Newton converges within the cap, so it has iterations left for the updates: found
/// along its first plan, the walls no longer hold it to the street, and its plan ends nearer
/// the turning reference. PANOC stops at the cap here, and the updates share that cap: its
/// plan is the same with them or without.
#[test]
fn walls_found_again_along_the_plan_let_it_turn_into_the_alley() {
    use config::scenario::SolverKind::{GaussNewton, Panoc};
    // The reference at the horizon's end (3 s at cruise speed): 5 m into the alley.
    let goal = Vector3::new(101.0, 126.0, 4.0);
    let (straight, walls_straight) = turn_into_the_alley(GaussNewton, 0);
    let (updated, walls_updated) = turn_into_the_alley(GaussNewton, 2);
    println!(
        "Gauss-Newton: the plan ends {:.1} m from the turn's goal without updates, {:.1} m with two",
        (straight - goal).norm(),
        (updated - goal).norm()
    );
    assert_ne!(walls_straight, walls_updated, "the walls were not found again");
    assert!(
        (updated - goal).norm() + 2.0 < (straight - goal).norm(),
        "ends at {updated:?} with updates, {straight:?} without"
    );
    let (panoc, _) = turn_into_the_alley(Panoc, 0);
    let (panoc_updated, _) = turn_into_the_alley(Panoc, 2);
    assert_eq!(panoc, panoc_updated);
}
