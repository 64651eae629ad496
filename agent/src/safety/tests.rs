use super::*;

fn filter() -> SafetyFilter {
    SafetyFilter::new(
        SafetyParams::from_spec(1.0, &config::scenario::SafetySpec::default()),
        InputSet::disk(4.5, 4.0),
    )
}

/// A 20 m tall block whose west wall is the plane x = 0.
fn block_east_of_x0() -> Map {
    Map::from_spec(&config::scenario::MapSpec {
        min_m: [-100.0, -50.0, 0.0],
        max_m: [50.0, 50.0, 30.0],
        buildings: vec![config::scenario::BuildingSpec {
            name: "block".into(),
            height_m: 20.0,
            center_m: Some([20.0, 0.0]),
            size_m: Some([40.0, 40.0]),
            footprint_m: None,
        }],
    })
}

#[test]
fn far_from_a_wall_the_command_passes_bit_for_bit() {
    let mut f = filter();
    let map = block_east_of_x0();
    let a = Vector3::new(1.0, 0.3, -0.2);
    let out = f.filter(
        Vector3::new(-30.0, 0.0, 4.0),
        Vector3::new(2.0, 0.0, 0.0),
        a,
        0.0,
        &map,
        &ObstacleSet::default(),
        &NeighbourTable::default(),
    );
    assert_eq!(out, a);
    assert_eq!(f.interventions, 0);
}

/// Flies a double integrator at 10 m/s at the wall, commanded to keep accelerating into
/// it; returns the smallest clearance of its centre (m) and the filter.
fn chase_into_the_wall(enabled: bool) -> (f64, SafetyFilter) {
    let mut f = filter();
    f.enabled = enabled;
    let map = block_east_of_x0();
    let obstacles = ObstacleSet::default();
    let mut p = Vector3::new(-40.0, 0.0, 4.0);
    let mut v = Vector3::new(10.0, 0.0, 0.0);
    let dt = 0.02;
    let mut min_clearance = f64::INFINITY;
    for k in 0..500 {
        let a = f.filter(
            p,
            v,
            Vector3::new(3.0, 0.0, 0.0),
            k as f64 * dt,
            &map,
            &obstacles,
            &NeighbourTable::default(),
        );
        if enabled {
            assert!(
                f.deliverable.contains(&a, 1e-9),
                "{a:?} outside what can be flown"
            );
        }
        v += a * dt;
        p += v * dt;
        min_clearance = min_clearance.min(-p.x);
    }
    (min_clearance, f)
}

#[test]
fn a_vehicle_commanded_into_a_wall_stops_outside_the_margin() {
    let (unfiltered, _) = chase_into_the_wall(false);
    assert!(
        unfiltered < 0.0,
        "the test needs a command that flies into the wall"
    );
    let (clearance, f) = chase_into_the_wall(true);
    assert!(
        clearance >= 1.0 + f.params.margin_m - 0.05,
        "came within {clearance} m of the wall"
    );
    assert!(f.interventions > 0);
    // Every intervention was for the wall, none for the ground 4 m below.
    assert_eq!(f.causes, [f.interventions, 0, 0]);
}

#[test]
fn a_vehicle_commanded_down_stops_above_the_ground() {
    let mut f = filter();
    let map = block_east_of_x0();
    let (mut p, mut v) = (Vector3::new(-40.0, 0.0, 6.0), Vector3::new(0.0, 0.0, -3.0));
    let mut lowest = f64::INFINITY;
    for k in 0..300 {
        let a = f.filter(
            p,
            v,
            Vector3::new(0.0, 0.0, -4.0),
            k as f64 * 0.02,
            &map,
            &ObstacleSet::default(),
            &NeighbourTable::default(),
        );
        v += a * 0.02;
        p += v * 0.02;
        lowest = lowest.min(p.z);
    }
    assert!(lowest >= 1.0 + f.params.margin_m - 0.05, "down to {lowest} m");
    assert!(f.interventions > 0);
    assert_eq!(f.causes, [0, f.interventions, 0]);
}

#[test]
fn an_intervention_for_a_neighbour_counts_as_one() {
    let mut f = filter();
    let mut table = NeighbourTable::default();
    // Nose to nose, 8 m apart, closing at 10 m/s, far from the block and the ground.
    table.update(
        7,
        0.0,
        Vector3::new(-52.0, 0.0, 8.0),
        Vector3::new(-5.0, 0.0, 0.0),
    );
    f.filter(
        Vector3::new(-60.0, 0.0, 8.0),
        Vector3::new(5.0, 0.0, 0.0),
        Vector3::new(2.0, 0.0, 0.0),
        0.0,
        &block_east_of_x0(),
        &ObstacleSet::default(),
        &table,
    );
    assert_eq!((f.interventions, f.causes), (1, [0, 0, 1]));
}

#[test]
fn inside_the_margin_a_hovering_vehicle_is_pushed_out() {
    let mut f = filter();
    let map = block_east_of_x0();
    let a = f.filter(
        Vector3::new(-1.1, 0.0, 4.0),
        Vector3::zeros(),
        Vector3::zeros(),
        0.0,
        &map,
        &ObstacleSet::default(),
        &NeighbourTable::default(),
    );
    assert!(a.x < -0.1, "not pushed out: {a:?}");
    assert_eq!(f.interventions, 1);
    assert_eq!(f.causes, [1, 0, 0]);
}

/// Passing the block's south-west corner (0, −20) northwards 1.8 m west of its west wall: the
/// plane along the direction to the corner sees the vehicle closing on it and brakes; headed
/// north along the plan, the plane through the corner is the west wall's, which it keeps.
#[test]
fn at_a_corner_the_plane_is_the_one_that_keeps_the_heading_clear() {
    let map = block_east_of_x0();
    let p = Vector3::new(-1.8, -21.0, 4.0);
    let v = Vector3::new(0.0, 4.0, 0.0);
    let a = Vector3::zeros();
    let fly = |heading: Option<Vector3<f64>>| {
        let mut f = filter();
        f.heading_m = heading;
        let out = f.filter(
            p,
            v,
            a,
            0.0,
            &map,
            &ObstacleSet::default(),
            &NeighbourTable::default(),
        );
        (out, f.interventions)
    };
    let (braked, braking_steps) = fly(None);
    assert_eq!(braking_steps, 1, "the diagonal plane should brake: {braked}");
    assert!(braked.y < 0.0);
    let (kept, none) = fly(Some(p + v * HEADING_LOOKAHEAD_S));
    assert_eq!((kept, none), (a, 0));
}
