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
