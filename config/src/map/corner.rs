//! The walls that meet at a building's corner, and the separating plane chosen there.
//!
//! From a point whose nearest surface point is a convex corner of a footprint, every vertical
//! plane through the corner whose normal lies between the outward normals of the two walls
//! meeting there separates the point's side from the (convex) corner: the corner's normal
//! cone. The plane along the direction to the point (the distance's gradient) is one of them;
//! at a narrow opening it also cuts off the opening. [`corner_plane_normal`] picks, among the
//! planes that keep a vehicle at its clearance, the one that keeps where it is headed farthest
//! on the free side.

use nalgebra::Vector2;

use super::Building;

/// A vertex closer than this to a point is that point (m).
const SAME_POINT_M: f64 = 1e-9;

impl Building {
    /// The outward normals of the two walls meeting at `q` (horizontal), when `q` is a convex
    /// corner of the footprint; `None` elsewhere.
    pub fn corner_normals(&self, q: Vector2<f64>) -> Option<[Vector2<f64>; 2]> {
        let fp = &self.footprint_m;
        let n = fp.len();
        let i = fp
            .iter()
            .position(|v| (Vector2::from(*v) - q).norm() < SAME_POINT_M)?;
        let (prev, at, next) = (
            Vector2::from(fp[(i + n - 1) % n]),
            Vector2::from(fp[i]),
            Vector2::from(fp[(i + 1) % n]),
        );
        let (before, after) = (at - prev, next - at);
        // Footprints are counter-clockwise: a left turn is a convex corner.
        if before.perp(&after) <= 0.0 {
            return None;
        }
        let outward = |e: Vector2<f64>| Vector2::new(e.y, -e.x).normalize();
        Some([outward(before), outward(after)])
    }
}

/// The unit normal within the cone of `walls` (the outward normals at a convex corner, the
/// first turning counter-clockwise into the second) that keeps the offset `a` from the corner
/// at least `clearance_m` out and, among those, keeps the offset `b` farthest out. Where no
/// plane keeps `a` that far (it is nearer the corner than that), the normal along `a`.
pub fn corner_plane_normal(
    walls: [Vector2<f64>; 2],
    a: Vector2<f64>,
    b: Vector2<f64>,
    clearance_m: f64,
) -> Vector2<f64> {
    let [n1, _] = walls;
    // Angles from n1, counter-clockwise; the cone is [0, span].
    let angle = |v: Vector2<f64>| n1.perp(&v).atan2(n1.dot(&v));
    let span = angle(walls[1]);
    let along_a = angle(a).clamp(0.0, span);
    // Planes within `half` of a's direction keep a at least `clearance_m` out.
    let half = (clearance_m / a.norm().max(1e-12)).min(1.0).acos();
    let (lo, hi) = ((along_a - half).max(0.0), (along_a + half).min(span));
    let best = if b.norm() > 1e-12 {
        angle(b).clamp(lo, hi)
    } else {
        along_a
    };
    let (sin, cos) = best.sin_cos();
    n1 * cos + Vector2::new(-n1.y, n1.x) * sin
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::BuildingSpec;

    fn block() -> Building {
        Building::from_spec(&BuildingSpec {
            name: "b".into(),
            height_m: 8.0,
            center_m: Some([0.5, 0.5]),
            size_m: Some([1.0, 1.0]),
            footprint_m: None,
        })
        .expect("building")
    }

    #[test]
    fn a_corner_has_the_normals_of_its_two_walls_and_an_edge_point_none() {
        let b = block();
        let [n1, n2] = b.corner_normals(Vector2::new(1.0, 0.0)).expect("corner");
        assert_eq!((n1, n2), (Vector2::new(0.0, -1.0), Vector2::new(1.0, 0.0)));
        assert!(b.corner_normals(Vector2::new(0.5, 0.0)).is_none());
    }

    #[test]
    fn the_corner_plane_keeps_the_vehicle_clear_and_then_its_heading() {
        let walls = [Vector2::new(0.0, -1.0), Vector2::new(1.0, 0.0)];
        let close = |n: Vector2<f64>, m: Vector2<f64>| (n - m).norm() < 1e-12;
        // Headed where it is: the plane along the direction to it.
        let a = Vector2::new(1.5, -1.5);
        assert!(close(corner_plane_normal(walls, a, a, 1.0), a.normalize()));
        // Heading north past the east wall: the east wall's normal keeps both clear, where the
        // diagonal would put the heading behind the plane.
        let b = Vector2::new(1.5, 2.0);
        assert!(a.normalize().dot(&b) < 0.0);
        let n = corner_plane_normal(walls, a, b, 1.0);
        assert!(close(n, Vector2::new(1.0, 0.0)), "{n}");
        // With a clearance the east wall's plane would not keep, the plane turns back as far
        // as it must: the vehicle stays exactly the clearance out.
        let n = corner_plane_normal(walls, a, b, 1.8);
        assert!((n.dot(&a) - 1.8).abs() < 1e-9, "{n}");
        assert!(n.dot(&b) > a.normalize().dot(&b));
        // Nearer the corner than the clearance: the plane along the direction to the vehicle.
        let near = Vector2::new(0.5, -0.5);
        assert!(close(corner_plane_normal(walls, near, b, 1.0), near.normalize()));
    }
}
