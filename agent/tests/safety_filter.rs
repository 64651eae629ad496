//! The replanner's input set against what the controller delivers, the safety filter's lag
//! against the helicopter's, and the crowd chased into a wall with the filter on and off.

mod common;

use agent::replanner::{InputSet, input_set_for, model};
use agent::{
    ControllerGains, HelicopterParams, HelicopterPlant, NeighbourTable, Plant, Replanner, TrackingController,
};
use common::{crowd_at_the_warehouse, map, open_air, polyline_reference, run, scenario};
use config::scenario::InputSetKind;
use nalgebra::Vector3;

/// The largest gap between a planned input and the acceleration the controller commands for
/// it, over a plan that brakes hard on the diagonal (m/s²).
fn worst_unflyable_input_mps2(input_set: InputSetKind) -> f64 {
    let mut s = scenario();
    s.replanner.input_set = input_set;
    let m = open_air(&s);
    // Flying north-east at 12 m/s towards a reference that holds still behind it: the plan
    // brakes as hard as it may, along the diagonal.
    let reference = polyline_reference(0.0, &[[0.0, 0.0, 10.0], [0.1, 0.1, 10.0]], 0.1);
    let mut replanner = Replanner::new(&s).expect("replanner");
    let v = Vector3::new(12.0, 12.0, 0.0) / 2f64.sqrt();
    replanner
        .replan(
            0.0,
            Vector3::new(0.0, 0.0, 10.0),
            v,
            Vector3::zeros(),
            &reference,
            &m,
            None,
            &NeighbourTable::default(),
        )
        .expect("solve");
    let plan = replanner.plan().expect("plan");
    let params = HelicopterParams::default();
    let controller = TrackingController::new(ControllerGains::default(), params);
    // At hover (no drag, level): the controller's limits alone decide what it can deliver.
    let hover = HelicopterPlant::new(params, Vector3::new(0.0, 0.0, 10.0), Vector3::zeros(), 0.0);
    let mut worst: f64 = 0.0;
    for k in 0..plan.horizon {
        let u = model::input_at(&plan.inputs_mps2, k);
        let delivered = controller.command_acceleration(&hover, u, 0.0).accel_mps2;
        worst = worst.max((delivered - u).norm());
    }
    worst
}

#[test]
fn no_plan_asks_for_more_than_the_controller_delivers_on_the_diagonal_too() {
    let paper = worst_unflyable_input_mps2(InputSetKind::Box);
    assert!(
        paper > 0.5,
        "the paper's box should ask for more than 25° of tilt: {paper}"
    );
    let ours = worst_unflyable_input_mps2(InputSetKind::Tilt);
    println!("diagonal braking: largest undelivered input, box {paper:.3} m/s², tilt set {ours:.2e} m/s²");
    assert!(
        ours < 1e-9,
        "a planned input the controller cannot fly: {ours} m/s² short"
    );
}

#[test]
fn the_input_set_keeps_the_tilt_margin_for_the_controller() {
    let s = scenario();
    let set: InputSet = input_set_for(&s);
    let tilt = ControllerGains::default().max_tilt_rad;
    let g = agent::plant::helicopter_gravity_mps2();
    // At the fastest planned descent the thrust's vertical part is g − v̄: the disk fits in
    // the tilt cone there, with room left for the feedback.
    assert!(set.horizontal_mps2 < (g - set.vertical_mps2) * tilt.tan());
}

/// A helicopter at 10 m/s accelerates at `before_mps2` for a second and is then commanded to
/// brake at `brake_mps2`; returns (its stopping distance, the filter's prediction of it from
/// the state and flown acceleration at the moment braking was commanded) (m).
fn stopping_distances_m(before_mps2: f64, brake_mps2: f64, lag_s: f64) -> (f64, f64) {
    let params = HelicopterParams::default();
    let c = TrackingController::new(ControllerGains::default(), params);
    let dt = 0.02;
    let mut p = HelicopterPlant::new(
        params,
        Vector3::new(0.0, 0.0, 5.0),
        Vector3::new(10.0, 0.0, 0.0),
        0.0,
    );
    let mut v_last = p.velocity_mps().x;
    for _ in 0..50 {
        v_last = p.velocity_mps().x;
        let cmd = c.command_acceleration(&p, Vector3::new(before_mps2, 0.0, 0.0), 0.0);
        p.step(dt, &cmd);
    }
    let (x0, v0) = (p.position_m().x, p.velocity_mps().x);
    let flown = ((v0 - v_last) / dt).max(0.0);
    let mut steps = 0;
    while p.velocity_mps().x > 0.0 && steps < 2000 {
        let cmd = c.command_acceleration(&p, Vector3::new(-brake_mps2, 0.0, 0.0), 0.0);
        p.step(dt, &cmd);
        steps += 1;
    }
    let after_lag = v0 + lag_s * flown;
    let predicted = lag_s * v0 + 0.5 * lag_s * lag_s * flown + after_lag * after_lag / (2.0 * brake_mps2);
    (p.position_m().x - x0, predicted)
}

#[test]
fn the_filter_lag_covers_the_helicopters_braking_reversal() {
    let s = scenario();
    let c = TrackingController::new(ControllerGains::default(), HelicopterParams::default());
    let brake = s.safety.braking_share * agent::replanner::InputSet::deliverable_by(&c.gains).horizontal_mps2;
    for before in [0.0, 3.0, s.vehicles.max_accel_mps2] {
        let (flown, predicted) = stopping_distances_m(before, brake, s.safety.lag_s);
        println!(
            "braking at {brake:.2} m/s² after {before} m/s²: stopped in {flown:.2} m, filter predicts {predicted:.2} m"
        );
        assert!(
            flown <= predicted,
            "the helicopter needs {flown:.2} m to stop, the filter counts on {predicted:.2} m"
        );
    }
}

/// The crowd of REPLANNER.md §5 with Eq. 7 alone (no contact term): a leader 6 m ahead of
/// three followers, all with references straight through `sw_warehouse`; returns the
/// smallest building clearance (m), the smallest separation (m) and the interventions.
fn crowd_chased_into_a_wall(safety_on: bool) -> (f64, f64, u32) {
    let mut s = scenario();
    s.replanner.contact_weight = 0.0;
    s.safety.enabled = safety_on;
    let m = map(&s);
    let mut flyers = crowd_at_the_warehouse(&s);
    let f = run(&s, &m, &mut flyers, Some((3.0, 5.0)), 15.0, |_, _| {});
    let interventions = flyers.iter().map(|f| f.vehicle.safety().interventions).sum();
    (f.min_clearance_m, f.min_separation_m, interventions)
}

#[test]
fn a_leader_chased_into_a_wall_stays_out_only_with_the_safety_filter() {
    let radius = scenario().vehicles.radius_m;
    let (without, _, none) = crowd_chased_into_a_wall(false);
    assert_eq!(none, 0);
    assert!(
        without < radius,
        "the crowd no longer pushes the leader in ({without:.3} m): the test shows nothing"
    );
    let (with, separation, interventions) = crowd_chased_into_a_wall(true);
    println!(
        "crowd chased into sw_warehouse: clearance {without:.3} m without the filter, {with:.3} m with it \
         ({interventions} interventions, separation {separation:.3} m)"
    );
    assert!(
        with > radius,
        "a hull entered the building with the filter on ({with:.3} m)"
    );
    assert!(
        separation > 2.0 * radius,
        "the filter traded the wall for a collision"
    );
    assert!(interventions > 0);
}
