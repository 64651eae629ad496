//! The building surface points a solve keeps per horizon step, and the outward normal the
//! plan and the safety filter guard each one along.

use nalgebra::{Vector2, Vector3};

use super::problem::MAX_WALLS_PER_STEP;

/// Below this distance from a surface point its normal is not defined by the two points.
const MIN_NORMAL_DISTANCE_M: f64 = 1e-9;

/// The outward unit normal of a surface at its point `q` nearest `p`, given the signed distance
/// `dist_m` (negative inside): from q to p outside, from p to q inside; `None` when p is on q.
/// The replanner's contact term and the safety filter both push along it.
pub fn outward_normal(p: &Vector3<f64>, q: &Vector3<f64>, dist_m: f64) -> Option<Vector3<f64>> {
    let span = (p - q).norm();
    if span < MIN_NORMAL_DISTANCE_M {
        None
    } else if dist_m < 0.0 {
        Some((q - p) / span)
    } else {
        Some((p - q) / span)
    }
}

/// The outward normal to guard the surface point `q` along, for a vehicle at `p` headed for
/// `toward`: at a convex corner of a wall (`corner`: the normals of its two walls and the
/// clearance to keep) the plane through the corner that keeps `p` at that clearance and
/// `toward` farthest out ([`config::map::corner_plane_normal`]); elsewhere
/// [`outward_normal`]. The plan (headed for its reference) and the safety filter (headed along
/// the plan) both use it, so a plan that turns past a corner keeps the planes the filter holds
/// it to there.
pub fn guard_normal(
    (p, toward): (&Vector3<f64>, &Vector3<f64>),
    (q, dist_m): (&Vector3<f64>, f64),
    corner: Option<([Vector2<f64>; 2], f64)>,
) -> Option<Vector3<f64>> {
    match corner {
        Some((walls, clearance_m)) => {
            let n = config::map::corner_plane_normal(walls, (p - q).xy(), (toward - q).xy(), clearance_m);
            Some(Vector3::new(n.x, n.y, 0.0))
        }
        None => outward_normal(p, q, dist_m),
    }
}

/// The `MAX_WALLS_PER_STEP` nearest wall points of one horizon step with their outward
/// normals, sorted by signed distance (insertion, no heap).
pub(super) struct NearestWalls {
    pub(super) points: [Vector3<f64>; MAX_WALLS_PER_STEP],
    pub(super) normals: [Vector3<f64>; MAX_WALLS_PER_STEP],
    pub(super) dists: [f64; MAX_WALLS_PER_STEP],
    pub(super) count: usize,
}

impl Default for NearestWalls {
    fn default() -> NearestWalls {
        NearestWalls {
            points: [Vector3::zeros(); MAX_WALLS_PER_STEP],
            normals: [Vector3::zeros(); MAX_WALLS_PER_STEP],
            dists: [f64::INFINITY; MAX_WALLS_PER_STEP],
            count: 0,
        }
    }
}

impl NearestWalls {
    /// Adds surface point `q` at signed distance `dist` (negative inside) from the predicted
    /// position `p`, if it is among the nearest.
    ///
    /// Outside, the outward normal points from q to p; inside, from p to q. (Inside, Eq. 7
    /// pushes away from q, deeper in; the contact term's push there is at least
    /// contact_weight × (radius + margin), 39 000 per metre with the shipped weights, over
    /// twice Eq. 7's strongest, about 14 500.)
    pub(super) fn insert(&mut self, p: Vector3<f64>, q: Vector3<f64>, dist: f64) {
        self.insert_along(q, dist, outward_normal(&p, &q, dist));
    }

    /// Adds surface point `q` at signed distance `dist` with its outward `normal` (`None`:
    /// no contact term), if it is among the nearest.
    pub(super) fn insert_along(&mut self, q: Vector3<f64>, dist: f64, normal: Option<Vector3<f64>>) {
        let normal = normal.unwrap_or_else(Vector3::zeros);
        let mut i = self.count;
        if i == MAX_WALLS_PER_STEP {
            if dist >= self.dists[MAX_WALLS_PER_STEP - 1] {
                return;
            }
            i = MAX_WALLS_PER_STEP - 1;
        } else {
            self.count += 1;
        }
        while i > 0 && self.dists[i - 1] > dist {
            self.dists[i] = self.dists[i - 1];
            self.points[i] = self.points[i - 1];
            self.normals[i] = self.normals[i - 1];
            i -= 1;
        }
        self.dists[i] = dist;
        self.points[i] = q;
        self.normals[i] = normal;
    }
}
