use super::*;

#[test]
fn wall_normals_point_out_of_the_building_from_either_side() {
    let mut walls = NearestWalls::default();
    let surface = Vector3::new(30.0, 60.0, 4.0);
    // West of a wall at x = 30: outward is −x.
    walls.insert(Vector3::new(27.0, 60.0, 4.0), surface, 3.0);
    // 1.5 m inside the same wall: the nearest point is the same, outward is still −x.
    walls.insert(Vector3::new(31.5, 60.0, 4.0), surface, -1.5);
    assert_eq!(walls.count, 2);
    // Sorted by signed distance: the inside one first.
    assert_eq!(walls.normals[0], Vector3::new(-1.0, 0.0, 0.0));
    assert_eq!(walls.normals[1], Vector3::new(-1.0, 0.0, 0.0));
    assert_eq!(walls.points[0], surface);
}

#[test]
fn a_point_on_the_surface_gets_no_contact_normal() {
    let mut walls = NearestWalls::default();
    let q = Vector3::new(1.0, 2.0, 3.0);
    walls.insert(q, q, 0.0);
    assert_eq!(walls.normals[0], Vector3::zeros());
}

#[test]
fn only_the_nearest_walls_are_kept_with_their_normals() {
    let mut walls = NearestWalls::default();
    let p = Vector3::zeros();
    for i in (0..MAX_WALLS_PER_STEP + 3).rev() {
        let d = 1.0 + i as f64;
        walls.insert(p, Vector3::new(d, 0.0, 0.0), d);
    }
    assert_eq!(walls.count, MAX_WALLS_PER_STEP);
    for i in 0..MAX_WALLS_PER_STEP {
        assert_eq!(walls.dists[i], 1.0 + i as f64);
        assert_eq!(walls.normals[i], Vector3::new(-1.0, 0.0, 0.0));
    }
}

/// Two vehicles stopped face to face (no relative velocity to take a side from) still pass
/// on the right with `pass_right_sight_mps`, each on its own: the bias of the one to the
/// north is to the west of it, and the other's to the east. Without the option the relative
/// velocity alone decides, as before.
#[test]
fn a_pair_stopped_face_to_face_still_passes_on_the_right() {
    let at = |y: f64| TranslationalState {
        position_m: Vector3::new(10.0, y, 5.0),
        velocity_mps: Vector3::zeros(),
    };
    let (south, north) = (at(0.0), at(8.0));
    let sight = PassRight {
        bias_m: 1.0,
        sight_mps: 0.5,
    };
    let left = |d: Vector3<f64>| Vector3::new(-d.y, d.x, 0.0) / d.xy().norm();
    let from_south = sight.direction(&south, &north.position_m, &north.velocity_mps);
    let from_north = sight.direction(&north, &south.position_m, &south.velocity_mps);
    // Displacing the neighbour to the left of the way to it: passing it on the right.
    assert_eq!(left(from_south), Vector3::new(-1.0, 0.0, 0.0));
    assert_eq!(left(from_north), Vector3::new(1.0, 0.0, 0.0));
    let off = PassRight {
        sight_mps: 0.0,
        ..sight
    };
    assert_eq!(
        off.direction(&south, &north.position_m, &north.velocity_mps),
        Vector3::zeros()
    );
    let fast = TranslationalState {
        velocity_mps: Vector3::new(0.0, 10.0, 1.0),
        ..south
    };
    assert_eq!(
        off.direction(&fast, &north.position_m, &north.velocity_mps),
        Vector3::new(0.0, 10.0, 0.0)
    );
    assert_eq!(
        sight.direction(&fast, &north.position_m, &north.velocity_mps),
        Vector3::new(0.0, 10.5, 0.0)
    );
}

/// Fastest horizontal speed of the plan made by a vehicle 8 m behind a reference that flies
/// east at 4 m/s, in open air, with `catch_up_mps` = `catch_up`.
fn fastest_catching_up(catch_up: Option<f64>) -> f64 {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let mut s = config::load_scenario(&path).expect("fort_benning.toml loads");
    s.replanner.catch_up_mps = catch_up;
    s.map.buildings.clear();
    let map = Map::from_spec(&s.map);
    let mut r = Replanner::new(&s).expect("replanner");
    r.limits.time_budget = std::time::Duration::MAX;
    let positions_m: Vec<[f64; 3]> = (0..=100).map(|k| [8.0 + 0.4 * k as f64, 0.0, 5.0]).collect();
    let reference = ReferencePath {
        start_time_s: 0.0,
        step_s: 0.1,
        velocities_mps: vec![[4.0, 0.0, 0.0]; positions_m.len()],
        positions_m,
    };
    let neighbours = crate::neighbours::NeighbourTable::default();
    let at = Vector3::new(0.0, 0.0, 5.0);
    let east = Vector3::new(4.0, 0.0, 0.0);
    r.replan(
        0.0,
        at,
        east,
        Vector3::zeros(),
        &reference,
        &map,
        None,
        &neighbours,
    )
    .expect("solve");
    let plan = r.plan().expect("a plan");
    plan.rollout.states[..=plan.horizon]
        .iter()
        .map(|x| x.velocity_mps.xy().norm())
        .fold(0.0, f64::max)
}

/// A vehicle that has fallen behind catches up at most `catch_up_mps` faster than the plan
/// was timed for (S(x) is soft: a little over); with the limit off it closes the gap faster.
#[test]
fn a_vehicle_behind_its_reference_catches_up_at_most_the_catch_up_speed_faster() {
    let limited = fastest_catching_up(Some(2.0));
    assert!(limited <= 4.0 + 2.0 + 0.2, "{limited} m/s with a 2 m/s catch-up");
    let free = fastest_catching_up(None);
    assert!(free > 6.5, "{free} m/s without the limit");
}

/// The scenario's map with its buildings replaced by one 10 m block centred `east_m` east of
/// the origin.
fn block_ahead(s: &config::Scenario, east_m: f64) -> Map {
    let mut spec = s.map.clone();
    spec.buildings.clear();
    spec.buildings.push(config::scenario::BuildingSpec {
        name: "ahead".into(),
        height_m: 10.0,
        footprint_m: None,
        center_m: Some([east_m, 0.0]),
        size_m: Some([10.0, 10.0]),
    });
    Map::from_spec(&spec)
}

#[test]
fn the_plan_takes_walls_from_beyond_where_its_braking_barrier_reaches() {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let mut s = config::load_scenario(&path).expect("fort_benning.toml loads");
    let set = input_set_for(&s);
    let sensing = s.radio.sensing_range_m;
    // A block whose west face is 32 m east of a hovering vehicle: beyond the sensing range,
    // within the braking barrier's reach at the speed limit plus a period and the lag.
    let map = block_ahead(&s, 37.0);
    let hold = ReferencePath {
        start_time_s: 0.0,
        step_s: 100.0,
        positions_m: vec![[0.0, 0.0, 4.0]; 2],
        velocities_mps: vec![[0.0; 3]; 2],
    };
    let walls_at_start = |r: &mut Replanner| {
        r.prepare(
            0.0,
            Vector3::new(0.0, 0.0, 4.0),
            Vector3::zeros(),
            Vector3::zeros(),
            &hold,
            &map,
            None,
            &crate::neighbours::NeighbourTable::default(),
        );
        r.problem().walls.counts[0]
    };
    let mut r = Replanner::new(&s).expect("replanner");
    assert!(r.ranges.walls_m > 32.0 && sensing < 32.0, "{:?}", r.ranges);
    assert_eq!(walls_at_start(&mut r), 1, "the face 32 m ahead is in the problem");
    r.ranges.walls_m = sensing;
    assert_eq!(walls_at_start(&mut r), 0, "cut at the sensing range, it was not");
    // A slower vehicle reaches less far, and the sensing range is the least.
    let v = s.vehicles.max_speed_mps;
    s.vehicles.max_speed_mps = 4.0;
    assert_eq!(wall_range_m(&s, &set), sensing);
    // With penalties only there is no braking barrier.
    s.vehicles.max_speed_mps = v;
    s.replanner.constraints = config::scenario::PlanConstraints::Penalties;
    assert_eq!(wall_range_m(&s, &set), sensing);
}

#[test]
fn a_cost_cut_short_for_a_line_search_is_the_cost_or_above_its_limit() {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let s = config::load_scenario(&path).expect("fort_benning.toml loads");
    // Flying east at 10 m/s at a block 15 m ahead: the walls' barriers bind.
    let map = block_ahead(&s, 20.0);
    let east = ReferencePath {
        start_time_s: 0.0,
        step_s: 0.1,
        positions_m: (0..80).map(|k| [k as f64, 0.0, 4.0]).collect(),
        velocities_mps: vec![[10.0, 0.0, 0.0]; 80],
    };
    let mut r = Replanner::new(&s).expect("replanner");
    let neighbours = crate::neighbours::NeighbourTable::default();
    let (p, v) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(10.0, 0.0, 0.0));
    r.prepare(0.0, p, v, Vector3::zeros(), &east, &map, None, &neighbours);
    let mut pr = r.problem().clone();
    assert!(pr.barriers.any(), "the block is guarded");
    // Multipliers from a solve, so that the augmented terms can be negative.
    let mut u = vec![0.0; pr.decision_len()];
    let limits = SolveLimits {
        max_iterations: 50,
        time_budget: std::time::Duration::from_secs(10),
        input_set: input_set_for(&s),
        tolerance: 1e-4,
    };
    let solved = solver::solve_constrained(
        &mut GaussNewton::default(),
        &mut pr,
        &mut u,
        &limits,
        &mut Rollout::default(),
    );
    assert!(solved.is_ok());
    assert!(
        pr.barriers.multipliers.iter().flatten().any(|&mu| mu > 0.0),
        "some plane is active"
    );
    let mut floors = [0.0; MAX_HORIZON + 1];
    pr.cost_floors(&mut floors);
    let mut values = barriers::ConstraintValues::default();
    let mut seed = 7u64;
    let mut draw = || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut cut = 0;
    for trial in 0..200 {
        let scale = [0.1, 1.0, 4.0][trial % 3];
        let candidate: Vec<f64> = u.iter().map(|x| x + scale * draw()).collect();
        let full = pr.cost_recording(&candidate, &mut values);
        assert_eq!(
            pr.cost_recording_within(&candidate, &mut values, (full, &floors)),
            full
        );
        for limit in [full - 1.0, 0.5 * full, full - 1e-3 * full.abs()] {
            let within = pr.cost_recording_within(&candidate, &mut values, (limit, &floors));
            if within == f64::INFINITY {
                cut += 1;
                assert!(full > limit, "cut short at {limit} with a cost of {full}");
            } else {
                assert_eq!(within.to_bits(), full.to_bits());
            }
        }
    }
    assert!(cut > 0, "some evaluation was cut short");
}
