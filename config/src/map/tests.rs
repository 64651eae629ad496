use super::*;

fn box_spec(name: &str, c: [f64; 2], s: [f64; 2], h: f64) -> BuildingSpec {
    BuildingSpec {
        name: name.into(),
        height_m: h,
        footprint_m: None,
        center_m: Some(c),
        size_m: Some(s),
    }
}

fn two_box_map() -> Map {
    Map::from_spec(&MapSpec {
        min_m: [0.0, 0.0, 0.0],
        max_m: [100.0, 100.0, 40.0],
        buildings: vec![
            box_spec("a", [20.0, 20.0], [10.0, 10.0], 8.0),
            box_spec("b", [60.0, 20.0], [30.0, 4.0], 12.0),
        ],
    })
}

#[test]
fn point_inside_box_is_found_and_outside_is_not() {
    let map = two_box_map();
    assert_eq!(map.building_at(Vector3::new(20.0, 20.0, 4.0)), Some(0));
    assert_eq!(map.building_at(Vector3::new(20.0, 20.0, 8.5)), None);
    assert_eq!(map.building_at(Vector3::new(50.0, 21.0, 11.0)), Some(1));
    assert_eq!(map.building_at(Vector3::new(50.0, 23.0, 11.0)), None);
}

#[test]
fn nearest_surface_distances_match_geometry() {
    let map = two_box_map();
    let beside = map.clearance(Vector3::new(28.0, 20.0, 3.0), 30.0).unwrap();
    assert_eq!(beside.building, 0);
    assert!((beside.distance_m - 3.0).abs() < 1e-12);
    assert!((beside.point_m - Vector3::new(25.0, 20.0, 3.0)).norm() < 1e-12);
    let above = map.clearance(Vector3::new(20.0, 20.0, 10.0), 30.0).unwrap();
    assert!((above.distance_m - 2.0).abs() < 1e-12);
    let inside = map.clearance(Vector3::new(24.0, 20.0, 3.0), 30.0).unwrap();
    assert!((inside.distance_m + 1.0).abs() < 1e-12);
    let corner = map.clearance(Vector3::new(28.0, 28.0, 11.0), 30.0).unwrap();
    assert!((corner.distance_m - (9.0f64 + 9.0 + 9.0).sqrt()).abs() < 1e-12);
}

#[test]
fn surfaces_within_radius_visit_each_building_once() {
    let map = two_box_map();
    let mut seen = Vec::new();
    map.for_each_surface_within(Vector3::new(40.0, 20.0, 5.0), 30.0, |s| seen.push(s.building));
    seen.sort();
    assert_eq!(seen, vec![0, 1]);
    let mut far = 0;
    map.for_each_surface_within(Vector3::new(90.0, 90.0, 5.0), 10.0, |_| far += 1);
    assert_eq!(far, 0);
}

#[test]
fn every_building_near_a_point_is_visited_once_among_many_sharing_cells() {
    // 12 m boxes 15 m apart over 20 m index cells: most cells hold several buildings, and
    // most buildings span several cells.
    let mut buildings = Vec::new();
    for i in 0..7 {
        for j in 0..7 {
            let c = [10.0 + 15.0 * i as f64, 10.0 + 15.0 * j as f64];
            buildings.push(box_spec(&format!("b{i}{j}"), c, [12.0, 12.0], 10.0));
        }
    }
    let map = Map::from_spec(&MapSpec {
        min_m: [0.0, 0.0, 0.0],
        max_m: [120.0, 120.0, 40.0],
        buildings,
    });
    for x in (0..120).step_by(7) {
        for y in (0..120).step_by(11) {
            let p = Vector3::new(x as f64, y as f64, 5.0);
            let mut seen = Vec::new();
            map.for_each_surface_within(p, 20.0, |s| seen.push(s.building));
            let visited = seen.len();
            seen.sort();
            seen.dedup();
            assert_eq!(seen.len(), visited, "a building visited twice from {p:?}");
            for (b, building) in map.buildings.iter().enumerate() {
                if building.nearest_surface(p).1 <= 20.0 {
                    assert!(seen.contains(&b), "building {b} missed from {p:?}");
                }
            }
        }
    }
}

#[test]
fn segment_through_a_building_has_negative_clearance() {
    let map = two_box_map();
    let through = map
        .segment_clearance(
            Vector3::new(5.0, 20.0, 3.0),
            Vector3::new(35.0, 20.0, 3.0),
            0.5,
            10.0,
        )
        .unwrap();
    assert!(through.distance_m < 0.0);
    let beside = map
        .segment_clearance(
            Vector3::new(5.0, 30.0, 3.0),
            Vector3::new(35.0, 30.0, 3.0),
            0.5,
            10.0,
        )
        .unwrap();
    assert!((beside.distance_m - 5.0).abs() < 1e-9);
}

#[test]
fn clockwise_polygon_is_normalised_and_l_shape_contains_correctly() {
    let spec = BuildingSpec {
        name: "L".into(),
        height_m: 10.0,
        footprint_m: Some(vec![
            [0.0, 0.0],
            [0.0, 20.0],
            [10.0, 20.0],
            [10.0, 10.0],
            [20.0, 10.0],
            [20.0, 0.0],
        ]),
        center_m: None,
        size_m: None,
    };
    let b = Building::from_spec(&spec).unwrap();
    assert!(signed_area(&b.footprint_m) > 0.0);
    assert!((b.area_m2() - 300.0).abs() < 1e-9);
    assert!(b.footprint_contains(Vector2::new(5.0, 15.0)));
    assert!(!b.footprint_contains(Vector2::new(15.0, 15.0)));
}

#[test]
fn the_roof_line_leaves_out_a_lone_tower_but_not_a_tall_district() {
    // Twenty 20 m blocks of 12 to 20 m and one 80 m tower of the same size: the tower is under
    // a tenth of the built area, so the roof line is the tallest block.
    let mut buildings: Vec<BuildingSpec> = (0..20)
        .map(|k| {
            let c = [30.0 * (k % 5) as f64 + 15.0, 30.0 * (k / 5) as f64 + 15.0];
            box_spec(
                &format!("block {k}"),
                c,
                [20.0, 20.0],
                12.0 + (k % 5) as f64 * 2.0,
            )
        })
        .collect();
    buildings.push(box_spec("tower", [200.0, 100.0], [20.0, 20.0], 80.0));
    let spec = MapSpec {
        min_m: [0.0, 0.0, 0.0],
        max_m: [300.0, 300.0, 120.0],
        buildings,
    };
    let map = Map::from_spec(&spec);
    assert_eq!(map.tallest_roof_m(), 80.0);
    assert_eq!(map.roof_line_m(), 20.0);
    // Half the area at 80 m is a district, not a tower: the line is at its roofs.
    let mut tall = spec.clone();
    for b in tall.buildings.iter_mut().take(10) {
        b.height_m = 80.0;
    }
    assert_eq!(Map::from_spec(&tall).roof_line_m(), 80.0);
    assert_eq!(
        Map::from_spec(&MapSpec {
            buildings: Vec::new(),
            ..spec
        })
        .roof_line_m(),
        0.0
    );
    assert!((polygon_area_m2(&[[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]]) - 6.0).abs() < 1e-12);
}
