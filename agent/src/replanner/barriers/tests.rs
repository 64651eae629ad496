use super::*;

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
