//! The neighbour table's tests: expiry, updates, the predictions and the launch manifest.

use super::*;
use config::corridors::Rank;

#[test]
fn expiry_is_half_a_second_on_a_fast_radio_and_three_periods_plus_delay_on_a_slow_one() {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let mut radio = config::load_scenario(&path).expect("scenario loads").radio;
    assert_eq!(expiry_for(&radio), DEFAULT_EXPIRY_S);
    radio.broadcast_period_ms = 640;
    assert!((expiry_for(&radio) - 1.92).abs() < 1e-12);
    radio.broadcast_period_ms = 320;
    radio.latency_ms = 200;
    radio.jitter_ms = 40;
    assert!((expiry_for(&radio) - 1.2).abs() < 1e-12);
}

#[test]
fn an_intent_is_followed_shifted_by_its_age_and_extrapolated_beyond() {
    let mut table = NeighbourTable::new(5.0, Prediction::Intent);
    // Reported at 1 s at the origin flying east, planning to turn north: points every 0.5 s.
    let intent = [
        [5.0, 0.0, 4.0],
        [10.0, 0.0, 4.0],
        [10.0, 5.0, 4.0],
        [10.0, 10.0, 4.0],
    ];
    table.hear(&broadcast(1.0, [0.0, 0.0, 4.0], intent, 500));
    let n = table.get(3).expect("known");
    assert!(n.has_intent());
    let at = |t: f64| n.predicted_position_m(t);
    assert!((at(1.25) - Vector3::new(2.5, 0.0, 4.0)).norm() < 1e-9);
    assert!(
        (at(2.25) - Vector3::new(10.0, 2.5, 4.0)).norm() < 1e-9,
        "{}",
        at(2.25)
    );
    // Beyond the last point: along the last leg (north at 10 m/s).
    assert!(
        (at(3.5) - Vector3::new(10.0, 15.0, 4.0)).norm() < 1e-9,
        "{}",
        at(3.5)
    );
    // A report without an intent falls back to Eq. 8.
    table.hear(&broadcast(1.5, [5.0, 0.0, 4.0], intent, 0));
    let n = table.get(3).expect("known");
    assert!(!n.has_intent());
    assert!((n.predicted_position_m(2.5) - Vector3::new(15.0, 0.0, 4.0)).norm() < 1e-9);
    // Under constant velocity the intent is not kept.
    let mut cv = NeighbourTable::new(5.0, Prediction::ConstantVelocity);
    cv.hear(&broadcast(1.0, [0.0, 0.0, 4.0], intent, 500));
    assert!(!cv.get(3).expect("known").has_intent());
}

#[test]
fn the_launch_manifest_gives_the_neighbours_in_range_at_their_start_states() {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let mut s = config::load_scenario(&path).expect("scenario loads");
    s.vehicles.formation.position_jitter_m = 2.0;
    s.radio.sensing_range_m = 15.0;
    let mut table = NeighbourTable::for_scenario(&s);
    table.hear_launch_manifest(&s, 5);
    let own = Vector3::from(s.start_state(5).position_m);
    let in_range: Vec<u32> = (0..s.vehicles.count)
        .filter(|&j| j != 5 && (Vector3::from(s.start_state(j).position_m) - own).norm() <= 15.0)
        .collect();
    // Vehicle 5's four side neighbours (10 m, 14 m at most with the jitter) are always in range.
    assert!(in_range.len() >= 4, "in range: {in_range:?}");
    assert_eq!(table.len(), in_range.len());
    for j in in_range {
        let n = table.get(j).expect("a neighbour in range is known");
        let start = s.start_state(j);
        assert_eq!((n.time_s, n.position_m), (0.0, Vector3::from(start.position_m)));
        assert_eq!(n.velocity_mps, Vector3::from(start.velocity_mps));
    }
    assert!(table.get(5).is_none(), "a vehicle is not its own neighbour");
}

#[test]
fn silent_neighbour_is_predicted_then_expires() {
    let mut table = NeighbourTable::default();
    table.update(3, 1.0, Vector3::new(0.0, 0.0, 5.0), Vector3::new(10.0, 0.0, 0.0));
    let n = table.get(3).copied().unwrap();
    assert!((n.predicted_position_m(1.3).x - 3.0).abs() < 1e-12);
    assert!((n.age_s(1.3) - 0.3).abs() < 1e-12);
    table.expire(1.4);
    assert_eq!(table.len(), 1);
    table.expire(1.6);
    assert!(table.is_empty());
}

#[test]
fn full_table_replaces_the_stalest_entry() {
    let mut table = NeighbourTable::new(10.0, Prediction::ConstantVelocity);
    for id in 0..MAX_NEIGHBOURS as u32 {
        table.update(id, 1.0 + id as f64, Vector3::zeros(), Vector3::zeros());
    }
    table.update(999, 100.0, Vector3::zeros(), Vector3::zeros());
    assert_eq!(table.len(), MAX_NEIGHBOURS);
    assert!(table.get(0).is_none());
    assert!(table.get(999).is_some());
}

#[test]
fn kalman_filter_converges_to_a_constant_velocity_track() {
    let mut table = NeighbourTable::new(
        1.0,
        Prediction::Kalman {
            process_noise_m2ps3: 1.0,
            position_sigma_m: 0.5,
            velocity_sigma_mps: 0.5,
        },
    );
    for k in 0..50 {
        let t = k as f64 * 0.04;
        // Alternating ±0.3 m measurement error on a 10 m/s track.
        let noise = if k % 2 == 0 { 0.3 } else { -0.3 };
        table.update(
            1,
            t,
            Vector3::new(10.0 * t + noise, 0.0, 4.0),
            Vector3::new(10.0, 0.0, 0.0),
        );
    }
    let n = table.get(1).copied().unwrap();
    let truth = 10.0 * 49.0 * 0.04;
    assert!(
        (n.position_m.x - truth).abs() < 0.3,
        "filtered {} vs {truth}",
        n.position_m.x
    );
    assert!((n.velocity_mps.x - 10.0).abs() < 0.5);
}

/// Vehicle 3's broadcast at `time_s` from `p`, flying east at 10 m/s, with `intent`.
fn broadcast(time_s: f64, p: [f64; 3], intent: [[f32; 3]; INTENT_POINTS], step_ms: u32) -> VehicleState {
    VehicleState {
        sequence: 0,
        tick: (time_s * 50.0).round() as u64,
        time_s,
        position_m: p,
        velocity_mps: [10.0, 0.0, 0.0],
        id: 3,
        mode: 0,
        intent_m: intent,
        intent_step_ms: step_ms,
        goal_plan_s: -1.0,
        mouth_m: config::wire::NO_MOUTH.0,
        mouth_plan_s: config::wire::NO_MOUTH.1,
    }
}

#[test]
fn with_a_rank_only_the_intents_of_neighbours_ranked_before_are_kept() {
    let intent = [
        [15.0, 0.0, 4.0],
        [25.0, 5.0, 4.0],
        [35.0, 10.0, 4.0],
        [45.0, 15.0, 4.0],
    ];
    let heard = |own: Rank, their_goal_s: f32| {
        let mut table = NeighbourTable::new(5.0, Prediction::Intent);
        table.own_rank = Some(own);
        let mut state = broadcast(1.0, [5.0, 0.0, 4.0], intent, 1000);
        state.goal_plan_s = their_goal_s;
        table.hear(&state);
        table.get(3).expect("heard").has_intent()
    };
    // Vehicle 3 ranks before us when its plan reaches its goal later, or as late and its id
    // is lower than ours.
    assert!(heard(
        Rank {
            goal_plan_s: 50.0,
            id: 7
        },
        60.0
    ));
    assert!(
        !heard(
            Rank {
                goal_plan_s: 50.0,
                id: 7
            },
            40.0
        ),
        "ranked after us: Eq. 8"
    );
    assert!(
        heard(
            Rank {
                goal_plan_s: 50.0,
                id: 7
            },
            50.05
        ),
        "a tie: the lower id"
    );
    assert!(!heard(
        Rank {
            goal_plan_s: 50.0,
            id: 1
        },
        50.05
    ));
    assert!(
        !heard(
            Rank {
                goal_plan_s: 50.0,
                id: 7
            },
            -1.0
        ),
        "no goal said: ranked last"
    );
}
