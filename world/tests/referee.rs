//! The referee on synthetic trajectories with known collisions, separations, conflicts and
//! arrival times. Positions are west of the village (x < −100 m) unless a building is meant.

use std::path::PathBuf;

use config::wire::TelemetrySample;
use config::{Map, Scenario};
use world::events::EventKind;
use world::referee::{Referee, RefereeSettings};

fn fort_benning() -> (Scenario, Map) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let s = config::load_scenario(&path).expect("scenario loads");
    let map = Map::from_spec(&s.map);
    (s, map)
}

fn sample(id: u32, time_s: f64, p: [f64; 3], reference: [f64; 3]) -> TelemetrySample {
    TelemetrySample {
        tick: (time_s * 1000.0) as u64,
        time_s,
        position_m: p,
        velocity_mps: [0.0; 3],
        attitude_rad: [0.0; 3],
        reference_m: reference,
        id,
        mode: 0,
        safety: 0,
        reserved: 0,
    }
}

#[test]
fn head_on_pass_1_5m_apart_is_one_collision_one_conflict_and_min_separation_1_5m() {
    let (s, map) = fort_benning();
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    // Vehicles 0 and 1 meet head-on at x = −125 m, 1.5 m apart across the track, 0.25 s ticks.
    for k in 0..=40 {
        let t = k as f64 * 0.25;
        let a = [-150.0 + 5.0 * t, 50.0, 10.0];
        let b = [-100.0 - 5.0 * t, 51.5, 10.0];
        referee.observe_tick(&[sample(0, t, a, a), sample(1, t, b, b)]);
    }
    let summary = referee.summary();
    assert_eq!(summary.vehicle_collisions, 1);
    assert_eq!(summary.conflicts, 1);
    assert!((summary.min_separation_m - 1.5).abs() < 1e-12);
    assert_eq!(summary.min_separation_pair, Some((0, 1)));
    assert!((referee.pair_min_separation_m(1, 0) - 1.5).abs() < 1e-12);
    assert_eq!(referee.pair_min_separation_m(0, 2), f64::INFINITY);
    assert_eq!(summary.building_collisions, 0);
    let kinds: Vec<EventKind> = referee.events().iter().map(|e| e.kind).collect();
    assert_eq!(kinds, vec![EventKind::Conflict, EventKind::VehicleCollision]);
    // The conflict starts when the gap closes under σ_min = 4 m: |50 − 10 t| < sqrt(16 − 2.25).
    let conflict = &referee.events()[0];
    assert_eq!((conflict.vehicle, conflict.other), (0, Some(1)));
    assert_eq!(conflict.time_s, 4.75);
}

#[test]
fn separation_jittering_around_sigma_min_counts_one_conflict_until_it_clears_the_hysteresis() {
    let (s, map) = fort_benning();
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    // σ_min = 4 m, hysteresis 0.5 m: 3.9, 4.1, 3.9, 4.3 is one encounter; 4.6 ends it.
    let gaps = [6.0, 3.9, 4.1, 3.9, 4.3, 3.95, 4.6, 3.8, 6.0];
    for (k, gap) in gaps.iter().enumerate() {
        let t = k as f64;
        let a = [-150.0, 50.0, 10.0];
        let b = [-150.0 + gap, 50.0, 10.0];
        referee.observe_tick(&[sample(4, t, a, a), sample(5, t, b, b)]);
    }
    let summary = referee.summary();
    assert_eq!(summary.conflicts, 2);
    assert_eq!(summary.vehicle_collisions, 0);
    assert!((summary.min_separation_m - 3.8).abs() < 1e-9);
    let times: Vec<f64> = referee.events().iter().map(|e| e.time_s).collect();
    assert_eq!(times, vec![1.0, 7.0]);
}

#[test]
fn flying_into_the_town_hall_is_one_building_collision_with_negative_clearance() {
    let (s, map) = fort_benning();
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    // The town hall spans x 78–104 at y 72; fly east at 5 m altitude from x = 60 to x = 80.
    for k in 0..=80 {
        let t = k as f64 * 0.25;
        let p = [60.0 + t, 72.0, 5.0];
        referee.observe_tick(&[sample(2, t, p, p)]);
    }
    let summary = referee.summary();
    assert_eq!(summary.building_collisions, 1);
    assert!(
        (summary.min_building_clearance_m + 2.0).abs() < 1e-9,
        "{}",
        summary.min_building_clearance_m
    );
    let e = &referee.events()[0];
    assert_eq!(e.kind, EventKind::BuildingCollision);
    assert_eq!(e.detail, "town_hall");
    // The sphere (radius 1 m) first meets the wall when the centre is under 1 m from x = 78.
    assert_eq!(e.time_s, 17.25);
    // The event has the distance of the first tick of contact; the depth reached is per vehicle.
    assert!((e.value_m.expect("distance") - 0.75).abs() < 1e-9);
    let deepest = referee
        .vehicle_min_building_clearance_m(2)
        .expect("vehicle 2 near a building");
    assert!((deepest + 2.0).abs() < 1e-9, "{deepest}");
    assert_eq!(referee.vehicle_min_building_clearance_m(0), None);
}

#[test]
fn sinking_below_the_radius_is_one_ground_collision_until_it_climbs_clear() {
    let (s, map) = fort_benning();
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    // West of the village: descend from 3 m to 0.6 m, climb back to 3 m, descend again to 0.9 m.
    let heights = [3.0, 2.0, 1.2, 0.95, 0.6, 0.8, 1.5, 3.0, 2.0, 0.9, 2.0];
    for (k, z) in heights.iter().enumerate() {
        let t = k as f64 * 0.5;
        let p = [-150.0, 100.0, *z];
        referee.observe_tick(&[sample(1, t, p, p)]);
    }
    let summary = referee.summary();
    assert_eq!(summary.ground_collisions, 2);
    assert!((summary.min_altitude_m - 0.6).abs() < 1e-12);
    let grounds: Vec<_> = referee
        .events()
        .iter()
        .filter(|e| e.kind == EventKind::GroundCollision)
        .collect();
    assert_eq!(grounds.len(), 2);
    assert_eq!(grounds[0].time_s, 1.5);
    assert_eq!(grounds[0].value_m, Some(0.95));
    assert_eq!(summary.building_collisions, 0);
}

#[test]
fn per_vehicle_separation_is_the_smallest_to_any_other_vehicle() {
    let (s, map) = fort_benning();
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    // Vehicle 1 passes 6 m from vehicle 0 and 3 m from vehicle 2; 0 and 2 stay 9 m apart.
    let (a, c) = ([-150.0, 50.0, 10.0], [-150.0, 59.0, 10.0]);
    for k in 0..=40 {
        let t = k as f64 * 0.25;
        let b = [-160.0 + t, 56.0, 10.0];
        referee.observe_tick(&[sample(0, t, a, a), sample(1, t, b, b), sample(2, t, c, c)]);
    }
    let separation = |id| referee.vehicle_min_separation_m(id).expect("seen beside another");
    assert!((separation(0) - 6.0).abs() < 1e-9);
    assert!((separation(1) - 3.0).abs() < 1e-9);
    assert!((separation(2) - 3.0).abs() < 1e-9);
    assert_eq!(referee.vehicle_min_separation_m(5), None);
}

#[test]
fn arrival_time_is_the_first_sample_within_the_arrival_radius_and_ends_the_mission() {
    let (s, map) = fort_benning();
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    for id in 0..16 {
        if id != 3 && id != 7 {
            referee.mark_lost(id);
        }
    }
    referee.set_target(3, [-140.0, 20.0, 8.0]);
    referee.set_target(7, [-140.0, 40.0, 8.0]);
    // Vehicle 3 flies at 2 m/s from 10 m away: within the 2 m arrival radius at t = 4 s.
    // Vehicle 7 flies at 1 m/s from 6 m away: within 2 m at t = 4 s too, then 3 holds.
    for k in 0..=40 {
        let t = k as f64 * 0.25;
        let p3 = [(-150.0 + 2.0 * t).min(-140.0), 20.0, 8.0];
        let p7 = [(-146.0 + 1.0 * t).min(-140.0), 40.0, 8.0];
        // The reference leads by 0.5 m for vehicle 3 and sits on vehicle 7.
        referee.observe_tick(&[sample(3, t, p3, [p3[0] + 0.5, 20.0, 8.0]), sample(7, t, p7, p7)]);
    }
    assert_eq!(referee.arrival_time_s(3), Some(4.0));
    assert_eq!(referee.arrival_time_s(7), Some(4.0));
    let summary = referee.summary();
    assert_eq!((summary.agents, summary.arrived, summary.lost), (16, 2, 14));
    assert!(summary.all_arrived);
    assert_eq!(summary.mission_time_s, 4.0);
    assert_eq!(referee.tracking_error_m(3), Some((0.5, 0.5)));
    assert_eq!(referee.tracking_error_m(7), Some((0.0, 0.0)));
    assert!((summary.tracking_error_mean_m - 0.25).abs() < 1e-12);
    assert_eq!(summary.tracking_error_max_m, 0.5);
    let arrivals = referee
        .events()
        .iter()
        .filter(|e| e.kind == EventKind::Arrival)
        .count();
    assert_eq!(arrivals, 2);
    // Only the two judged arrivals: a loss is the world's to log, not the referee's.
    assert_eq!(referee.new_events().len(), 2);
    assert!(referee.new_events().is_empty());
}

#[test]
fn samples_of_lost_vehicles_and_unknown_ids_are_ignored() {
    let (s, map) = fort_benning();
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    referee.mark_lost(1);
    let p = [-150.0, 50.0, 10.0];
    referee.observe_tick(&[sample(0, 1.0, p, p), sample(1, 1.0, p, p), sample(99, 1.0, p, p)]);
    let summary = referee.summary();
    assert_eq!(summary.vehicle_collisions, 0);
    assert_eq!(summary.min_separation_m, f64::INFINITY);
    assert!(!summary.all_arrived);
    assert_eq!(summary.mission_time_s, 1.0);
}

#[test]
fn flying_through_an_unmapped_obstacle_is_one_obstacle_collision_and_a_negative_clearance() {
    let (s, map) = fort_benning();
    let mut referee = Referee::new(&s, &map, RefereeSettings::default());
    // A 2 m cylinder at (−125, 50), 10 m tall; vehicle 0 flies straight through it, vehicle 1
    // passes 6 m north of its axis (5 m from its surface, 4 m from the vehicle's).
    let tree = config::obstacles::Solid {
        shape: config::scenario::ObstacleShape::Cylinder,
        center_m: nalgebra::Vector2::new(-125.0, 50.0),
        half_m: nalgebra::Vector2::new(2.0, 2.0),
        base_m: 0.0,
        top_m: 10.0,
    };
    for k in 0..=40 {
        let t = k as f64 * 0.25;
        let a = [-150.0 + 5.0 * t, 50.0, 5.0];
        let b = [-150.0 + 5.0 * t, 56.0, 5.0];
        referee.observe_tick(&[sample(0, t, a, a), sample(1, t, b, b)]);
        referee.observe_obstacles([(3, tree, "tree")].into_iter());
    }
    let summary = referee.summary();
    assert_eq!(
        summary.obstacle_collisions, 1,
        "one collision while inside, not one per tick"
    );
    assert!((summary.min_threat_clearance_m - (0.0 - s.vehicles.radius_m)).abs() < 1e-12);
    let hits: Vec<_> = referee
        .events()
        .iter()
        .filter(|e| e.kind == EventKind::ObstacleCollision)
        .collect();
    assert_eq!(hits.len(), 1);
    assert_eq!((hits[0].vehicle, hits[0].other), (0, Some(3)));
    assert_eq!(hits[0].detail, "tree");
    // Vehicle 0 touches the surface once its centre is within its 1 m radius of it (x > −128 m):
    // the first tick after t = 4.4 s.
    assert_eq!(hits[0].time_s, 4.5);
}
