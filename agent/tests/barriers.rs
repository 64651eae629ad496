//! The plan's braking barriers (docs/REPLANNER.md §7): their values and gradients, the
//! multipliers of the augmented Lagrangian, and the plan's barrier against the safety filter
//! it stands for.

use agent::neighbours::NeighbourTable;
use agent::obstacles::ObstacleSet;
use agent::replanner::barriers::{
    Barrier, Barriers, MAX_BARRIERS_PER_STEP, NeighbourBarrier, Node, NodeGradient, UNSHARED,
};
use agent::replanner::{InputSet, TranslationalState, model};
use agent::safety::{SafetyFilter, SafetyParams};
use nalgebra::Vector3;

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
        f.filter(
            x.position_m,
            x.velocity_mps,
            u,
            k as f64 * dt_s,
            &map,
            &ObstacleSet::default(),
            &NeighbourTable::default(),
        );
        // The plan is flown as planned: the filter only counts where it would have acted.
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

#[test]
fn the_barrier_is_the_clearance_left_after_a_stop() {
    let still = Vector3::zeros();
    // 10 m up, descending at 3 m/s, lag 0.4 s: 10 − 1.3 − 1.2 − 9/3 = 4.5 m.
    assert!((ground().value(node(&state(10.0, -3.0), still), 0.4) - 4.5).abs() < 1e-12);
    // Climbing: no stopping distance, the lag's travel counts up.
    assert!((ground().value(node(&state(10.0, 1.0), still), 0.4) - 9.1).abs() < 1e-12);
}

/// Asserts that `analytic` is the gradient of `h` over (p, v, a) at `x`, `a` by central
/// differences.
fn assert_gradient(
    h: impl Fn(&TranslationalState, &Vector3<f64>) -> f64,
    x: &TranslationalState,
    a: &Vector3<f64>,
    analytic: NodeGradient,
) {
    let step = 1e-6;
    for i in 0..3 {
        for (which, want) in [("p", analytic.0[i]), ("v", analytic.1[i]), ("a", analytic.2[i])] {
            let (mut xp, mut xm, mut ap, mut am) = (*x, *x, *a, *a);
            let (up, down) = match which {
                "p" => (&mut xp.position_m[i], &mut xm.position_m[i]),
                "v" => (&mut xp.velocity_mps[i], &mut xm.velocity_mps[i]),
                _ => (&mut ap[i], &mut am[i]),
            };
            *up += step;
            *down -= step;
            let fd = (h(&xp, &ap) - h(&xm, &am)) / (2.0 * step);
            assert!((fd - want).abs() < 1e-6, "{which}{i}: {fd} vs {want}");
        }
    }
}

#[test]
fn the_barrier_gradient_matches_finite_differences() {
    let b = Barrier {
        normal: Vector3::new(0.6, 0.0, 0.8),
        counts_acceleration: true,
        lead_s2: 0.04,
        ..ground()
    };
    let x = TranslationalState {
        position_m: Vector3::new(1.0, 2.0, 3.0),
        velocity_mps: Vector3::new(-2.0, 1.0, -1.5),
    };
    for a in [
        Vector3::new(-1.0, 0.5, -0.4),
        Vector3::new(0.02, 0.0, -0.05),
        Vector3::new(2.0, 0.0, 1.0),
    ] {
        assert_gradient(
            |x, a| b.value(node(x, *a), 0.4),
            &x,
            &a,
            b.gradient(node(&x, a), 0.4),
        );
        let before = state(3.5, -1.0);
        let g = |x: &TranslationalState, a: &Vector3<f64>| {
            b.constraint(node(&before, Vector3::zeros()), node(x, *a), 0.4)
        };
        assert_gradient(g, &x, &a, b.constraint_gradient_at(node(&x, a), 0.4));
    }
}

#[test]
fn the_neighbour_barrier_gradient_matches_finite_differences() {
    let b = NeighbourBarrier {
        eta_m: [Vector3::new(5.0, 1.0, 4.0); 2],
        velocity_mps: [Vector3::new(-3.0, 0.5, 0.0); 2],
        coast_m: [Vector3::new(0.5, -0.2, 4.0); 2],
        coast_velocity_mps: Vector3::new(3.0, 0.0, 0.0),
        distance_m: 2.3,
        closing_bias_mps: 0.2,
        braking_mps2: 6.0,
        keep: 0.95,
    };
    let x = TranslationalState {
        position_m: Vector3::new(0.0, 0.0, 4.2),
        velocity_mps: Vector3::new(4.0, 1.0, 0.1),
    };
    let (gp, gv) = b.gradient(&x, 1, 0.4);
    assert_gradient(
        |x, _| b.value(x, 1, 0.4),
        &x,
        &Vector3::zeros(),
        (gp, gv, Vector3::zeros()),
    );
}

#[test]
fn a_violated_plane_raises_its_multiplier_and_a_slack_one_releases_it() {
    let mut set = Barriers {
        enabled: true,
        lag_s: 0.4,
        ..Barriers::default()
    };
    set.planes[1][0] = ground();
    set.counts[1] = 1;
    let u = [0.0; 3];
    // Falling towards the ground: g < 0.
    let states = [state(3.0, -3.0), state(2.7, -3.0)];
    let (residual, violation) = set.update(&states, &u);
    assert!(violation > 0.0 && residual > 0.0);
    assert!(set.multipliers[1][0] > 0.0);
    // Hovering high: g > 0, the multiplier falls back to zero.
    let states = [state(20.0, 0.0), state(20.0, 0.0)];
    for _ in 0..10 {
        set.update(&states, &u);
    }
    assert_eq!(set.multipliers[1][0], 0.0);
    assert_eq!(set.update(&states, &u), (0.0, 0.0));
}

mod common;

/// The replanner's own barriers of one neighbour in two consecutive steps hold the same node
/// between them (track, velocity, coast and bounds), so the cost may carry h at x_{k−1} from
/// step k − 1 to step k (`Barriers::neighbour_ids`).
#[test]
fn a_neighbours_barriers_of_consecutive_steps_share_their_common_node() {
    let s = common::scenario();
    let reference = common::polyline_reference(0.0, &[[0.0, 0.0, 5.0], [200.0, 0.0, 5.0]], 8.0);
    let mut flyer = common::flyer(&s, 0, reference);
    // Oncoming and crossing neighbours 6–25 m ahead, in the vertical reach.
    for (id, p, v) in [
        (1, [12.0, 1.0, 5.0], [-6.0, 0.0, 0.0]),
        (2, [20.0, -4.0, 5.5], [-4.0, 1.0, 0.0]),
        (3, [6.0, 6.0, 4.5], [0.0, -3.0, 0.0]),
        (4, [25.0, 0.0, 5.0], [-8.0, 0.0, 0.0]),
    ] {
        flyer
            .vehicle
            .neighbours_mut()
            .update(id, 0.0, Vector3::from(p), Vector3::from(v));
    }
    let map = common::open_air(&s);
    flyer
        .vehicle
        .step(0.0, 0.02, &flyer.reference, &map, None)
        .expect("steps");
    let pr = flyer.vehicle.replanner().problem();
    let b = &pr.barriers;
    let mut rollout = agent::replanner::Rollout::default();
    pr.rollout(&vec![0.3; pr.decision_len()], &mut rollout);
    let mut shared = 0;
    for k in 2..=pr.horizon {
        for j in 0..b.neighbour_counts[k] {
            let id = b.neighbour_ids[k][j];
            let Some(i) = (0..b.neighbour_counts[k - 1]).find(|&i| b.neighbour_ids[k - 1][i] == id) else {
                continue;
            };
            let x = &rollout.states[k - 1];
            let carried = b.neighbours[k - 1][i].value(x, 1, b.lag_s);
            let fresh = b.neighbours[k][j].value(x, 0, b.lag_s);
            assert_eq!(carried.to_bits(), fresh.to_bits(), "step {k}, neighbour {id}");
            shared += 1;
        }
    }
    assert!(shared > 10, "only {shared} barriers shared a node");
}

/// The replanner's guard marks the planes of consecutive steps that have the same h (the
/// ground in every step, a wall's face), and the cost that carries their h from step to step
/// is the cost that computes it afresh, bit for bit, even where a hint names the wrong plane.
#[test]
fn planes_shared_by_consecutive_steps_give_the_cost_computed_afresh() {
    let s = common::scenario();
    // Along the warehouse row, close enough for its walls to be guarded.
    let reference = common::polyline_reference(0.0, &[[-4.0, 60.0, 4.0], [200.0, 60.0, 4.0]], 8.0);
    let mut flyer = common::flyer(&s, 0, reference);
    let map = common::map(&s);
    flyer
        .vehicle
        .step(0.0, 0.02, &flyer.reference, &map, None)
        .expect("steps");
    let mut pr = flyer.vehicle.replanner().problem().clone();
    let b = &pr.barriers;
    let hinted: usize = (1..=pr.horizon)
        .map(|k| {
            b.plane_ids[k][..b.counts[k]]
                .iter()
                .filter(|&&id| id != UNSHARED)
                .count()
        })
        .sum();
    let walls: usize = (1..=pr.horizon).map(|k| b.counts[k]).sum::<usize>() - pr.horizon;
    assert!(walls > 0, "no wall planes guarded");
    assert!(
        hinted >= pr.horizon - 1,
        "only {hinted} planes shared with the step before"
    );
    let u: Vec<f64> = (0..pr.decision_len())
        .map(|i| 0.4 * ((i as f64) * 0.7).sin())
        .collect();
    let shared = pr.cost(&u);
    for k in 1..=pr.horizon {
        // Every hint at plane 0, the ground: right for the ground, wrong for the rest.
        pr.barriers.plane_ids[k] = [0; MAX_BARRIERS_PER_STEP];
    }
    assert_eq!(pr.cost(&u).to_bits(), shared.to_bits());
    pr.barriers.plane_ids = [[UNSHARED; MAX_BARRIERS_PER_STEP]; agent::replanner::model::MAX_HORIZON + 1];
    assert_eq!(pr.cost(&u).to_bits(), shared.to_bits());
}

/// With `resume_capped_solves`, a solve that stopped at the iteration cap is solved again at
/// the next control step instead of being flown for a whole period; a converged one is not.
#[test]
fn a_solve_stopped_at_the_cap_is_solved_again_at_the_next_control_step() {
    let mut s = common::scenario();
    let m = common::open_air(&s);
    let (control_step_s, period_s) = (0.02, f64::from(s.replanner.period_ms) / 1000.0);
    // Catching up with a reference 8 m ahead that flies east at 8 m/s: not solved in one
    // iteration. Holding still on a reference that holds still: solved at once.
    let chase = common::polyline_reference(0.0, &[[8.0, 0.0, 5.0], [200.0, 0.0, 5.0]], 8.0);
    let hold = common::polyline_reference(0.0, &[[0.0, 0.0, 5.0], [0.0, 0.0, 5.0]], 1.0);
    for (resume, cap, reference, capped) in [
        (true, 1, &chase, true),
        (false, 1, &chase, true),
        (true, 2000, &hold, false),
    ] {
        s.replanner.resume_capped_solves = resume;
        s.replanner.max_iterations = cap;
        let mut replanner = agent::Replanner::new(&s).expect("replanner");
        // As in lockstep runs: the cap, not the machine's load, ends these solves.
        replanner.limits.time_budget = std::time::Duration::MAX;
        let report = replanner
            .replan(
                0.0,
                Vector3::new(0.0, 0.0, 5.0),
                Vector3::zeros(),
                Vector3::zeros(),
                reference,
                &m,
                None,
                &NeighbourTable::default(),
            )
            .expect("solve");
        let case = format!("resume {resume}, cap {cap}, exit {:?}", report.exit);
        assert_eq!(
            report.exit == agent::replanner::SolveExit::IterationCap,
            capped,
            "{case}"
        );
        assert_eq!(replanner.due(control_step_s), resume && capped, "{case}");
        assert!(replanner.due(period_s), "{case}");
    }
}

/// With `walls_from_step_start`, the first pair of steps keeps the walls seen from the
/// measured state, along the normals the safety filter uses there; without it, the walls seen
/// from the state one step on.
#[test]
fn the_walls_of_a_step_pair_are_seen_from_its_first_state_when_asked() {
    let mut s = common::scenario();
    let m = common::map(&s);
    // Along the warehouse row at 8 m/s: the nearest wall points move with the vehicle.
    let reference = common::polyline_reference(0.0, &[[-4.0, 60.0, 4.0], [200.0, 60.0, 4.0]], 8.0);
    let walls_of_step_1 = |from_start: bool, s: &mut config::Scenario| {
        s.replanner.walls_from_step_start = from_start;
        let mut replanner = agent::Replanner::new(s).expect("replanner");
        replanner.prepare(
            0.0,
            Vector3::new(-4.0, 60.0, 4.0),
            Vector3::new(8.0, 0.0, 0.0),
            Vector3::zeros(),
            &reference,
            &m,
            None,
            &NeighbourTable::default(),
        );
        let pr = replanner.problem();
        let b = &pr.barriers;
        let planes: Vec<Vector3<f64>> = b.planes[1][..b.counts[1]]
            .iter()
            .filter(|p| p.normal.z.abs() < 0.5)
            .map(|p| p.normal)
            .collect();
        let seen = |k: usize| -> Vec<Vector3<f64>> {
            pr.walls.normals[k][..pr.walls.counts[k]]
                .iter()
                .filter(|n| **n != Vector3::zeros() && n.z.abs() < 0.5)
                .copied()
                .collect()
        };
        (planes, seen(0), seen(1))
    };
    let (planes, at_start, at_end) = walls_of_step_1(true, &mut s);
    assert!(!planes.is_empty(), "no wall guarded at step 1");
    assert_ne!(
        at_start, at_end,
        "the walls seen from steps 0 and 1 should differ"
    );
    assert_eq!(planes, at_start);
    let (planes, _, at_end) = walls_of_step_1(false, &mut s);
    assert_eq!(planes, at_end);
}
