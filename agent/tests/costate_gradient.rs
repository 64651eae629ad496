//! The costate gradient of the replanning cost against central finite differences.

mod common;

use agent::replanner::barriers::{Barrier, ConstraintValues, NeighbourBarrier, UNSHARED};
use agent::replanner::{
    CostWeights, Gate, HorizonProblem, MAX_PROBLEM_NEIGHBOURS, MAX_WALLS_PER_STEP, NeighbourPrediction,
    Rollout, TranslationalState,
};
use nalgebra::Vector3;
use proptest::prelude::*;

fn vec3(r: std::ops::Range<f64>) -> impl Strategy<Value = Vector3<f64>> {
    (r.clone(), r.clone(), r).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A random problem: state, reference, neighbours, walls, band and gate.
fn problem_strategy() -> impl Strategy<Value = (HorizonProblem, Vec<f64>)> {
    let n = 12usize;
    (
        vec3(-5.0..5.0),
        vec3(-12.0..12.0),
        prop::collection::vec(vec3(-4.0..4.0), 3 * n),
        prop::collection::vec((vec3(-15.0..15.0), vec3(-10.0..10.0)), 0..=MAX_PROBLEM_NEIGHBOURS),
        prop::collection::vec(
            prop::collection::vec(vec3(-12.0..12.0), 0..=MAX_WALLS_PER_STEP),
            n + 1,
        ),
        any::<bool>(),
        any::<bool>(),
        vec3(-3.0..3.0),
        any::<bool>(),
    )
        .prop_map(move |(p0, v0, u, nbs, walls, band, gated, drift, barriers)| {
            let s = common::scenario();
            let mut w = CostWeights::from_spec(&s.replanner, &s.vehicles);
            if gated {
                w.vehicle_gate = Gate::Inside {
                    d2_threshold: 16.0 * w.vehicle_g.min(),
                };
            }
            let mut pr = HorizonProblem::new(n, 0.1, w);
            pr.initial = TranslationalState {
                position_m: p0 + Vector3::new(0.0, 0.0, 4.0),
                velocity_mps: v0,
            };
            for k in 0..=n {
                pr.reference_position_m[k] = Vector3::new(10.0 * k as f64 * 0.1, 0.0, 4.0) + drift;
                pr.reference_velocity_mps[k] = Vector3::new(10.0, 0.0, 0.0);
            }
            for (j, (p, v)) in nbs.iter().enumerate() {
                pr.set_neighbour(
                    j,
                    &NeighbourPrediction {
                        position_m: p0 + p,
                        velocity_mps: *v,
                    },
                );
            }
            pr.neighbours.count = nbs.len();
            for (k, ws) in walls.iter().enumerate() {
                for (i, q) in ws.iter().enumerate() {
                    pr.walls.points[k][i] = p0 + q;
                    // A wall facing the start, so the contact term is active for some states.
                    pr.walls.normals[k][i] = if q.norm() > 1e-3 {
                        -q.normalize()
                    } else {
                        Vector3::zeros()
                    };
                }
                pr.walls.counts[k] = ws.len();
            }
            pr.band = band.then_some((3.0, 5.0));
            if barriers {
                guard_everything(&mut pr, drift);
            }
            let flat: Vec<f64> = u.iter().flat_map(|x| [x.x, x.y, x.z]).collect();
            (pr, flat)
        })
}

/// Barrier constraints on every step, all active: the ground and each wall as planes that
/// count the flown acceleration, the band's floor without it, each neighbour's cylinder, with
/// multipliers; the acceleration flown at the start is `flown`.
fn guard_everything(pr: &mut HorizonProblem, flown: Vector3<f64>) {
    let b = &mut pr.barriers;
    b.enabled = true;
    b.lag_s = 0.4;
    b.flown_accel_mps2 = flown;
    b.penalty = 100.0;
    for k in 1..=pr.horizon {
        let mut count = 0;
        let mut plane = |normal: Vector3<f64>, offset_m: f64, counts_acceleration: bool| {
            b.planes[k][count] = Barrier {
                normal,
                offset_m,
                braking_mps2: 3.0,
                keep: 0.95,
                counts_acceleration,
                lead_s2: if counts_acceleration { 0.04 } else { 0.0 },
            };
            // Large enough that every constraint is active for most plans.
            b.multipliers[k][count] = 50.0 + k as f64;
            count += 1;
        };
        plane(Vector3::z(), 1.3, true);
        plane(Vector3::z(), 3.0, false);
        for j in 0..pr.walls.counts[k] {
            let n = pr.walls.normals[k][j];
            if n != Vector3::zeros() {
                plane(n, n.dot(&pr.walls.points[k][j]) + 1.3, true);
            }
        }
        b.counts[k] = count;
        // Hint that plane j of step k has the h of plane j of step k − 1: true of the ground
        // and the 3 m plane, and of a wall only where its plane did not move (the cost checks
        // the hint); every third step gives no hint.
        for j in 0..count {
            b.plane_ids[k][j] = if k % 3 == 0 { UNSHARED } else { j as u8 };
        }
        for j in 0..pr.neighbours.count {
            let eta = |i: usize| pr.neighbours.tracks[j][i];
            // Each node's velocity, as the replanner's guard has it: the one a step carries
            // to the next must be the same.
            let velocity = |i: usize| (eta(i + 1) - eta(i)) / pr.dt_s;
            b.neighbours[k][j] = NeighbourBarrier {
                eta_m: [eta(k - 1), eta(k)],
                velocity_mps: [velocity(k - 1), velocity(k)],
                coast_m: [pr.initial.position_m; 2],
                coast_velocity_mps: pr.initial.velocity_mps,
                distance_m: 2.3,
                closing_bias_mps: 0.1,
                braking_mps2: 6.0,
                keep: 0.95,
            };
            b.neighbour_multipliers[k][j] = 20.0;
            // Slot j is neighbour j at every step, so its h at x_{k−1} may be carried from
            // step k − 1; every third step does not say so, and computes it afresh.
            b.neighbour_ids[k][j] = if k % 3 == 0 { UNSHARED } else { j as u8 };
        }
        b.neighbour_counts[k] = pr.neighbours.count;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, .. ProptestConfig::default() })]

    #[test]
    fn costate_gradient_equals_central_differences_to_1e_5_relative((pr, u) in problem_strategy()) {
        let n = pr.decision_len();
        let mut g = vec![0.0; n];
        let mut rollout = Rollout::default();
        let v = pr.gradient(&u, &mut g, &mut rollout);
        prop_assert!((v - pr.cost(&u)).abs() <= 1e-12 * v.abs().max(1.0));
        let scale = g.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let mut probe = u.clone();
        for i in 0..n {
            let h = 1e-6 * u[i].abs().max(1.0);
            probe[i] = u[i] + h;
            let up = pr.cost(&probe);
            probe[i] = u[i] - h;
            let down = pr.cost(&probe);
            probe[i] = u[i];
            let fd = (up - down) / (2.0 * h);
            prop_assert!(
                (fd - g[i]).abs() <= 1e-5 * scale,
                "component {i}: costate {} vs finite difference {fd} (scale {scale})", g[i]
            );
        }
    }

    #[test]
    fn the_recorded_constraint_values_give_the_same_cost_and_gradient_bit_for_bit((pr, u) in problem_strategy()) {
        let n = pr.decision_len();
        let mut values = ConstraintValues::default();
        let recorded = pr.cost_recording(&u, &mut values);
        prop_assert_eq!(recorded.to_bits(), pr.cost(&u).to_bits());
        let (mut plain, mut reused) = (vec![0.0; n], vec![0.0; n]);
        let mut rollout = Rollout::default();
        pr.gradient_only(&u, &mut plain, &mut rollout);
        pr.gradient_with(&u, &mut reused, &mut rollout, Some(&values));
        for i in 0..n {
            prop_assert_eq!(plain[i].to_bits(), reused[i].to_bits(), "component {}", i);
        }
    }
}
