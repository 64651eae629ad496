//! The replanner's input set against what the controller delivers, the safety filter's lag
//! against the helicopter's, and the crowd chased into a wall with the filter on and off.

mod common;

use agent::obstacles::ObstacleSet;
use agent::replanner::barriers::{Barrier, Node};
use agent::replanner::{InputSet, TranslationalState, input_set_for, model};
use agent::safety::{SafetyFilter, SafetyParams};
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

// The plan's barriers against the filter they stand for (docs/REPLANNER.md §7).

fn state(z: f64, vz: f64) -> TranslationalState {
    TranslationalState {
        position_m: Vector3::new(0.0, 0.0, z),
        velocity_mps: Vector3::new(0.0, 0.0, vz),
    }
}

fn node(x: &TranslationalState, accel_mps2: Vector3<f64>) -> Node<'_> {
    Node { x, accel_mps2 }
}

fn ground() -> Barrier {
    Barrier {
        normal: Vector3::z(),
        offset_m: 1.3,
        braking_mps2: 1.5,
        keep: 0.9,
        counts_acceleration: false,
        lead_s2: 0.0,
    }
}

fn filter() -> SafetyFilter {
    SafetyFilter::new(
        SafetyParams::from_spec(1.0, &config::scenario::SafetySpec::default()),
        InputSet::disk(4.5, 4.0),
    )
}

#[test]
fn the_plans_barrier_is_the_filters_and_never_above_it() {
    let f = filter();
    let b = Barrier {
        offset_m: f.params.radius_m + f.params.margin_m,
        braking_mps2: f.braking_mps2(&Vector3::z()),
        counts_acceleration: true,
        ..ground()
    };
    let mut closest: f64 = f64::INFINITY;
    for z in [1.5, 4.0, 12.0] {
        for vz in [-6.0, -2.0, 0.0, 1.5] {
            for az in [-3.0, -1.0, -0.1, 0.0, 0.5, 2.0] {
                let x = state(z, vz);
                let a = Vector3::new(0.7, -0.2, az);
                let p = x.position_m;
                let (want, _, _) = f
                    .barrier(&p, &x.velocity_mps, &a, &Vector3::new(p.x, p.y, 0.0), z)
                    .unwrap();
                let got = b.value(node(&x, a), f.params.lag_s);
                assert!(
                    got <= want + 1e-12,
                    "z {z} vz {vz} az {az}: plan {got} > filter {want}"
                );
                closest = closest.min(want - got);
                assert!(
                    want - got < 0.1,
                    "z {z} vz {vz} az {az}: plan {got}, filter {want}"
                );
            }
        }
    }
    assert!(
        closest < 1e-3,
        "the smoothing should vanish away from a = 0: {closest}"
    );
}

/// Descends from rest at `z_m` with dt `dt_s`, each step the fastest-falling vertical input in
/// [−3, 3] m/s² that keeps the ground plane `b`'s g ≥ 0 (a plan on the boundary), through
/// the safety filter; returns the filter's interventions and the lowest altitude.
fn descend_on_the_barrier(b: &Barrier, z_m: f64, dt_s: f64) -> (u32, f64) {
    let mut f = filter();
    let map = config::Map::from_spec(&config::scenario::MapSpec {
        min_m: [-50.0, -50.0, 0.0],
        max_m: [50.0, 50.0, 30.0],
        buildings: vec![],
    });
    let lag = f.params.lag_s;
    let (mut x, mut flown) = (state(z_m, 0.0), Vector3::zeros());
    let mut lowest = x.position_m.z;
    for k in 0..300 {
        let g = |u: f64| {
            let a = Vector3::new(0.0, 0.0, u);
            let next = model::step(&x, &a, dt_s);
            b.constraint(node(&x, flown), node(&next, a), lag)
        };
        let (mut lo, mut hi) = (-3.0, 3.0);
        if g(lo) < 0.0 {
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if g(mid) >= 0.0 { hi = mid } else { lo = mid }
            }
            lo = hi;
        }
        let u = Vector3::new(0.0, 0.0, lo);
        let out = f.filter(
            x.position_m,
            x.velocity_mps,
            u,
            k as f64 * dt_s,
            &map,
            &ObstacleSet::default(),
            &NeighbourTable::default(),
        );
        assert!(out == u || f.interventions > 0);
        x = model::step(&x, &u, dt_s);
        flown = u;
        lowest = lowest.min(x.position_m.z);
    }
    (f.interventions, lowest)
}

#[test]
fn a_plan_on_the_ground_barrier_asks_the_filter_for_nothing() {
    let f = filter();
    let dt_s = 0.05;
    let clearance = f.params.radius_m + f.params.margin_m;
    let planned = Barrier {
        offset_m: clearance,
        braking_mps2: f.braking_mps2(&Vector3::z()),
        keep: 1.0 - 0.5 * f.params.rate_ps * dt_s,
        counts_acceleration: true,
        lead_s2: f.params.lag_s * dt_s,
        ..ground()
    };
    // Without the flown acceleration the same descents are ones the filter must correct.
    let blind = Barrier {
        counts_acceleration: false,
        lead_s2: 0.0,
        ..planned
    };
    let mut corrected = 0;
    for z_m in [2.0, 3.0, 5.0, 12.0] {
        let (interventions, lowest) = descend_on_the_barrier(&planned, z_m, dt_s);
        assert_eq!(
            interventions, 0,
            "from {z_m} m the filter acted on a plan that kept its barrier"
        );
        assert!(
            lowest < clearance + 0.5 && lowest >= clearance,
            "from {z_m} m: lowest {lowest} m"
        );
        let (blind_interventions, _) = descend_on_the_barrier(&blind, z_m, dt_s);
        corrected += blind_interventions;
    }
    assert!(corrected > 0);
}
