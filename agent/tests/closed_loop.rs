//! Closed loop (replanner + controller + helicopter plant) on the Fort Benning map and in open
//! air: one vehicle through the 5 m alley, head-on and crossing encounters.

mod common;

use common::{Flyer, crowd_at_the_warehouse, flyer, map, open_air, polyline_reference, run, scenario};
use nalgebra::Vector3;

/// Collision distance: two vehicle radii (m).
fn collision_distance_m(s: &config::Scenario) -> f64 {
    2.0 * s.vehicles.radius_m
}

#[test]
fn one_vehicle_flies_the_5_m_alley_without_touching_a_building() {
    let s = scenario();
    let m = map(&s);
    let speed = s.vehicles.cruise_speed_mps;
    let reference = polyline_reference(
        0.0,
        &[[101.0, 100.0, 4.0], [101.0, 140.0, 4.0], [90.0, 150.0, 4.0]],
        speed,
    );
    let mut flyers = vec![flyer(&s, 0, reference)];
    let mut max_x_dev_in_alley: f64 = 0.0;
    let figures = run(&s, &m, &mut flyers, Some((3.0, 5.0)), 15.0, |_, p| {
        if (125.0..=135.0).contains(&p[0].y) {
            max_x_dev_in_alley = max_x_dev_in_alley.max((p[0].x - 101.0).abs());
        }
    });
    println!(
        "alley: min building clearance {:.3} m, max |x − 101| in the alley {:.3} m, goal error {:.3} m, \
         solve mean {:.3} ms max {:.3} ms",
        figures.min_clearance_m,
        max_x_dev_in_alley,
        figures.max_goal_error_m,
        figures.mean_solve_s * 1e3,
        figures.max_solve_s * 1e3
    );
    assert!(
        figures.min_clearance_m > s.vehicles.radius_m,
        "touched a building"
    );
    assert!(figures.max_goal_error_m < 1.0, "did not reach the yard");
}

fn head_on(s: &config::Scenario, offset_m: f64) -> Vec<Flyer> {
    let speed = s.vehicles.cruise_speed_mps;
    vec![
        flyer(
            s,
            0,
            polyline_reference(0.0, &[[0.0, 0.0, 10.0], [120.0, 0.0, 10.0]], speed),
        ),
        flyer(
            s,
            1,
            polyline_reference(0.0, &[[120.0, offset_m, 10.0], [0.0, offset_m, 10.0]], speed),
        ),
    ]
}

#[test]
fn two_vehicles_head_on_at_10_mps_in_open_air_keep_sigma_min() {
    let s = scenario();
    let m = open_air(&s);
    let mut flyers = head_on(&s, 0.0);
    let f = run(&s, &m, &mut flyers, None, 20.0, |_, _| {});
    println!(
        "head-on: min separation {:.3} m (σ_min {} m), goal error {:.3} m, solve mean {:.3} ms max {:.3} ms",
        f.min_separation_m,
        s.replanner.sigma_min_m,
        f.max_goal_error_m,
        f.mean_solve_s * 1e3,
        f.max_solve_s * 1e3
    );
    assert!(f.min_separation_m >= s.replanner.sigma_min_m);
    assert!(f.max_goal_error_m < 2.0, "did not get past each other");
}

#[test]
fn two_vehicles_head_on_with_panoc_keep_sigma_min() {
    let mut s = scenario();
    s.replanner.solver = config::scenario::SolverKind::Panoc;
    let m = open_air(&s);
    let mut flyers = head_on(&s, 0.0);
    let f = run(&s, &m, &mut flyers, None, 20.0, |_, _| {});
    println!(
        "head-on (PANOC): min separation {:.3} m, goal error {:.3} m, solve mean {:.3} ms max {:.3} ms",
        f.min_separation_m,
        f.max_goal_error_m,
        f.mean_solve_s * 1e3,
        f.max_solve_s * 1e3
    );
    assert!(f.min_separation_m >= s.replanner.sigma_min_m);
    assert!(f.max_goal_error_m < 2.0);
}

#[test]
fn four_vehicles_crossing_one_point_keep_sigma_min() {
    let s = scenario();
    let m = open_air(&s);
    let speed = s.vehicles.cruise_speed_mps;
    let c = Vector3::new(0.0, 0.0, 10.0);
    let mut flyers: Vec<Flyer> = (0..4)
        .map(|i| {
            let a = std::f64::consts::FRAC_PI_2 * i as f64;
            let d = Vector3::new(a.cos(), a.sin(), 0.0) * 60.0;
            let from = c - d;
            let to = c + d;
            flyer(&s, i, polyline_reference(0.0, &[from.into(), to.into()], speed))
        })
        .collect();
    let f = run(&s, &m, &mut flyers, None, 20.0, |_, _| {});
    println!(
        "four crossing: min separation {:.3} m (σ_min {} m), goal error {:.3} m, solve mean {:.3} ms max {:.3} ms",
        f.min_separation_m,
        s.replanner.sigma_min_m,
        f.max_goal_error_m,
        f.mean_solve_s * 1e3,
        f.max_solve_s * 1e3
    );
    assert!(f.min_separation_m >= s.replanner.sigma_min_m);
    assert!(f.max_goal_error_m < 2.0, "did not clear the crossing");
}

#[test]
fn two_vehicles_head_on_in_the_5_m_alley_do_not_collide() {
    let mut s = scenario();
    // The projected gradient, capped at the scenario's 50 iterations, stalls on the stiff
    // alley problem (walls 2.5 m either side, the oncoming vehicle closing at 20 m/s) and lets
    // the pair squeeze past 1.2 m apart; PANOC solves it and they pass 2.6 m apart. The
    // finding is recorded in docs/REPLANNER.md.
    s.replanner.solver = config::scenario::SolverKind::Panoc;
    let m = map(&s);
    let speed = s.vehicles.cruise_speed_mps;
    let south = [101.0, 105.0, 4.0];
    let north = [101.0, 155.0, 4.0];
    let mut flyers = vec![
        flyer(&s, 0, polyline_reference(0.0, &[south, north], speed)),
        flyer(&s, 1, polyline_reference(0.0, &[north, south], speed)),
    ];
    let mut last_progress_s = 0.0;
    let mut best = [f64::INFINITY; 2];
    let mut z_range = (f64::INFINITY, f64::NEG_INFINITY);
    let mut closest = (f64::INFINITY, Vector3::zeros(), Vector3::zeros());
    let goals = [Vector3::from(north), Vector3::from(south)];
    let duration = 40.0;
    let f = run(&s, &m, &mut flyers, Some((3.0, 5.0)), duration, |t, p| {
        z_range = (
            z_range.0.min(p[0].z.min(p[1].z)),
            z_range.1.max(p[0].z.max(p[1].z)),
        );
        let sep = (p[0] - p[1]).norm();
        if sep < closest.0 {
            closest = (sep, p[0], p[1]);
        }
        for i in 0..2 {
            let d = (p[i] - goals[i]).norm();
            if d < best[i] - 0.5 {
                best[i] = d;
                last_progress_s = t;
            }
        }
    });
    let deadlock = f.max_goal_error_m > 2.0;
    println!(
        "alley head-on: min separation {:.3} m (collision {} m, σ_min {} m), min building clearance {:.3} m, \
         goal error {:.3} m, last progress at {:.1} s of {duration} s → {}",
        f.min_separation_m,
        collision_distance_m(&s),
        s.replanner.sigma_min_m,
        f.min_clearance_m,
        f.max_goal_error_m,
        last_progress_s,
        if deadlock {
            "DEADLOCK (no vehicle passed)"
        } else {
            "both passed"
        }
    );
    println!(
        "alley head-on: closest approach {:.2} m at {:.2?} and {:.2?}; altitude range {:.2}–{:.2} m",
        closest.0,
        closest.1.as_slice(),
        closest.2.as_slice(),
        z_range.0,
        z_range.1
    );
    assert!(f.min_separation_m > collision_distance_m(&s), "vehicles collided");
    assert!(
        f.min_clearance_m > s.vehicles.radius_m,
        "a vehicle touched a building"
    );
}

#[test]
fn sixteen_vehicles_in_the_loose_formation_fly_straight_without_breaking_up() {
    let s = scenario();
    let m = open_air(&s);
    let speed = s.vehicles.formation.speed_mps;
    let mut flyers: Vec<Flyer> = (0..s.vehicles.count)
        .map(|id| {
            let st = s.start_state(id);
            let end = [st.position_m[0] + 150.0, st.position_m[1], st.position_m[2]];
            flyer(&s, id, polyline_reference(0.0, &[st.position_m, end], speed))
        })
        .collect();
    let mut worst_dev: f64 = 0.0;
    let refs: Vec<_> = flyers.iter().map(|f| f.reference.clone()).collect();
    let f = run(&s, &m, &mut flyers, None, 12.0, |t, p| {
        for (i, r) in refs.iter().enumerate() {
            worst_dev = worst_dev.max((p[i] - Vector3::from(r.at(t).0)).norm());
        }
    });
    println!(
        "formation of 16: largest deviation from own reference {worst_dev:.3} m, min separation {:.3} m, \
         solve mean {:.3} ms max {:.3} ms",
        f.min_separation_m,
        f.mean_solve_s * 1e3,
        f.max_solve_s * 1e3
    );
    assert!(f.min_separation_m >= s.replanner.sigma_min_m);
    assert!(worst_dev < 3.0, "formation broke up: {worst_dev} m");
}

/// A crowd of four whose references run straight through `sw_warehouse` (8 m tall) inside
/// the 3–5 m band, the leader 6 m ahead of the other three, which push it towards the wall;
/// returns the crowd's smallest building clearance (m) over 15 s.
fn clearance_of_a_crowd_pushed_into_a_building(s: &config::Scenario) -> f64 {
    let m = map(s);
    let mut flyers = crowd_at_the_warehouse(s);
    let f = run(s, &m, &mut flyers, Some((3.0, 5.0)), 15.0, |_, _| {});
    println!(
        "crowd pushed at a building, contact weight {}: min building clearance {:.3} m, min separation {:.3} m",
        s.replanner.contact_weight, f.min_clearance_m, f.min_separation_m
    );
    f.min_clearance_m
}

#[test]
fn the_contact_penalty_keeps_a_hull_pushed_by_a_crowd_out_of_a_building() {
    let mut s = scenario();
    // The planner's layer alone: the safety filter would keep the hull out on its own
    // (safety_filter.rs shows that), hiding what the contact term does.
    s.safety.enabled = false;
    let with_contact = clearance_of_a_crowd_pushed_into_a_building(&s);
    s.replanner.contact_weight = 0.0;
    let paper_only = clearance_of_a_crowd_pushed_into_a_building(&s);
    // Eq. 7 is bounded, and three neighbours push harder than one wall point.
    assert!(
        paper_only < s.vehicles.radius_m,
        "Eq. 7 alone kept the crowd out ({paper_only:.3} m): the test no longer shows the need"
    );
    assert!(
        with_contact > s.vehicles.radius_m,
        "a hull touched the building with the contact penalty ({with_contact:.3} m)"
    );
}
