//! Unmapped obstacles: their solids, where they are at a time, and what an onboard sensor of
//! limited range and field of regard sees of them. The world uses it for ground truth and to
//! simulate each vehicle's sensor; the agents use the same geometry for what they were told.

use nalgebra::{Vector2, Vector3};

use crate::ReferencePath;
use crate::scenario::{BuildingSpec, ObstacleKind, ObstacleShape, ObstacleSpec, SensingSpec};
use crate::wire::ObstacleReport;

/// The most unmapped obstacles a scenario may hold (each agent keeps a fixed-size set).
pub const MAX_OBSTACLES: usize = 32;

/// An obstacle's solid at one time: a vertical prism (box or cylinder) from `base_m` to `top_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solid {
    /// Box or cylinder.
    pub shape: ObstacleShape,
    /// Centre of the footprint (m).
    pub center_m: Vector2<f64>,
    /// Half the box's size, or the cylinder's radius twice (m).
    pub half_m: Vector2<f64>,
    /// Bottom (m).
    pub base_m: f64,
    /// Top (m).
    pub top_m: f64,
}

impl Solid {
    /// The point of the solid nearest to `p` and its distance (0 inside).
    pub fn nearest_point(&self, p: Vector3<f64>) -> (Vector3<f64>, f64) {
        let z = p.z.clamp(self.base_m, self.top_m);
        let rel = p.xy() - self.center_m;
        let xy = match self.shape {
            ObstacleShape::Box => Vector2::new(
                rel.x.clamp(-self.half_m.x, self.half_m.x),
                rel.y.clamp(-self.half_m.y, self.half_m.y),
            ),
            ObstacleShape::Cylinder => {
                let r = self.half_m.x;
                let n = rel.norm();
                if n <= r { rel } else { rel * (r / n) }
            }
        };
        let q = Vector3::new(self.center_m.x + xy.x, self.center_m.y + xy.y, z);
        (q, (p - q).norm())
    }

    /// The solid moved by `offset_m` horizontally.
    pub fn moved(&self, offset_m: Vector2<f64>) -> Solid {
        Solid {
            center_m: self.center_m + offset_m,
            ..*self
        }
    }

    /// Whether `path` passes within `clearance_m` of the solid in the `ahead_s` from `from_s`
    /// (sampled every 0.25 s): the reference is blocked.
    pub fn blocks(&self, path: &ReferencePath, from_s: f64, ahead_s: f64, clearance_m: f64) -> bool {
        const STEP_S: f64 = 0.25;
        let steps = (ahead_s / STEP_S).ceil().max(0.0) as usize;
        (0..=steps).any(|i| {
            let (p, _) = path.at(from_s + i as f64 * STEP_S);
            self.nearest_point(Vector3::from(p)).1 < clearance_m
        })
    }

    /// The solid as a building of the map: a box, or an octagon around the cylinder.
    pub fn to_building(&self, name: &str) -> BuildingSpec {
        match self.shape {
            ObstacleShape::Box => BuildingSpec {
                name: name.to_string(),
                height_m: self.top_m,
                footprint_m: None,
                center_m: Some([self.center_m.x, self.center_m.y]),
                size_m: Some([2.0 * self.half_m.x, 2.0 * self.half_m.y]),
            },
            ObstacleShape::Cylinder => {
                // The octagon's inscribed circle is the cylinder, so it covers the whole solid.
                let r = self.half_m.x / (std::f64::consts::PI / 8.0).cos();
                let footprint = (0..8)
                    .map(|k| {
                        let a = (k as f64 + 0.5) * std::f64::consts::FRAC_PI_4;
                        [self.center_m.x + r * a.cos(), self.center_m.y + r * a.sin()]
                    })
                    .collect();
                BuildingSpec {
                    name: name.to_string(),
                    height_m: self.top_m,
                    footprint_m: Some(footprint),
                    center_m: None,
                    size_m: None,
                }
            }
        }
    }
}

impl ObstacleSpec {
    /// The solid where it first appears.
    pub fn solid(&self) -> Solid {
        let half_m = match self.shape {
            ObstacleShape::Box => {
                let s = self.size_m.unwrap_or([0.0, 0.0]);
                Vector2::new(s[0] / 2.0, s[1] / 2.0)
            }
            ObstacleShape::Cylinder => {
                let r = self.radius_m.unwrap_or(0.0);
                Vector2::new(r, r)
            }
        };
        Solid {
            shape: self.shape,
            center_m: Vector2::from(self.center_m),
            half_m,
            base_m: self.base_m,
            top_m: self.height_m,
        }
    }

    /// Where it is and how fast it moves at `time_s`; `None` before it appears.
    pub fn at(&self, time_s: f64) -> Option<(Solid, Vector2<f64>)> {
        if time_s < self.appear_s {
            return None;
        }
        let solid = self.solid();
        if self.kind != ObstacleKind::Moving {
            return Some((solid, Vector2::zeros()));
        }
        let mut travel_m = (time_s - self.appear_s) * self.speed_mps;
        let mut from = Vector2::from(self.center_m);
        for p in &self.path_m {
            let to = Vector2::from(*p);
            let leg = (to - from).norm();
            if travel_m < leg && leg > 0.0 {
                let dir = (to - from) / leg;
                let here = from + dir * travel_m;
                return Some((solid.moved(here - solid.center_m), dir * self.speed_mps));
            }
            travel_m -= leg;
            from = to;
        }
        Some((solid.moved(from - solid.center_m), Vector2::zeros()))
    }
}

/// What a sensor at `observer_m`, flying along `heading` (horizontal; zero when hovering),
/// sees of `solid`: the distance to its nearest point, or `None` when that point lies beyond
/// the range or outside the field of regard. Buildings do not occlude (a conservative sensor).
pub fn sense(
    solid: &Solid,
    observer_m: Vector3<f64>,
    heading: Vector2<f64>,
    sensing: &SensingSpec,
) -> Option<f64> {
    let (q, d) = solid.nearest_point(observer_m);
    if d > sensing.range_m {
        return None;
    }
    if sensing.field_of_regard_deg < 360.0 && d > 0.0 && heading.norm() > 1e-6 {
        let to = (q - observer_m).xy();
        if to.norm() > 1e-9 {
            let cos = to.dot(&heading) / (to.norm() * heading.norm());
            let half = (sensing.field_of_regard_deg / 2.0).to_radians();
            if cos.clamp(-1.0, 1.0).acos() > half {
                return None;
            }
        }
    }
    Some(d)
}

/// The solid a report describes.
pub fn reported_solid(r: &ObstacleReport) -> Solid {
    Solid {
        shape: if r.shape == SHAPE_CYLINDER {
            ObstacleShape::Cylinder
        } else {
            ObstacleShape::Box
        },
        center_m: Vector2::new(r.center_m[0], r.center_m[1]),
        half_m: Vector2::from(r.half_size_m),
        base_m: r.base_m,
        top_m: r.top_m,
    }
}

/// [`ObstacleReport::shape`] of a box.
pub const SHAPE_BOX: u32 = 0;
/// [`ObstacleReport::shape`] of a cylinder.
pub const SHAPE_CYLINDER: u32 = 1;

/// [`ObstacleReport::kind`] of an obstacle.
pub fn kind_code(kind: ObstacleKind) -> u32 {
    match kind {
        ObstacleKind::Static => 0,
        ObstacleKind::Popup => 1,
        ObstacleKind::Moving => 2,
    }
}

/// The kind a report's code stands for; `None` for a code no peer should send.
pub fn kind_of(code: u32) -> Option<ObstacleKind> {
    match code {
        0 => Some(ObstacleKind::Static),
        1 => Some(ObstacleKind::Popup),
        2 => Some(ObstacleKind::Moving),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(kind: ObstacleKind, shape: ObstacleShape) -> ObstacleSpec {
        ObstacleSpec {
            name: "o".into(),
            kind,
            shape,
            center_m: [10.0, 0.0],
            size_m: (shape == ObstacleShape::Box).then_some([4.0, 2.0]),
            radius_m: (shape == ObstacleShape::Cylinder).then_some(2.0),
            base_m: 0.0,
            height_m: 5.0,
            appear_s: 3.0,
            path_m: if kind == ObstacleKind::Moving {
                vec![[20.0, 0.0], [20.0, 10.0]]
            } else {
                Vec::new()
            },
            speed_mps: if kind == ObstacleKind::Moving { 2.0 } else { 0.0 },
        }
    }

    #[test]
    fn nearest_points_of_boxes_and_cylinders() {
        let b = spec(ObstacleKind::Static, ObstacleShape::Box).solid();
        let (q, d) = b.nearest_point(Vector3::new(0.0, 0.0, 2.0));
        assert_eq!(q, Vector3::new(8.0, 0.0, 2.0));
        assert!((d - 8.0).abs() < 1e-12);
        let (_, d) = b.nearest_point(Vector3::new(10.0, 0.0, 9.0));
        assert!((d - 4.0).abs() < 1e-12, "above the roof");
        assert_eq!(b.nearest_point(Vector3::new(10.5, 0.5, 1.0)).1, 0.0, "inside");
        let c = spec(ObstacleKind::Static, ObstacleShape::Cylinder).solid();
        let (q, d) = c.nearest_point(Vector3::new(10.0, 10.0, 1.0));
        assert!((q - Vector3::new(10.0, 2.0, 1.0)).norm() < 1e-12);
        assert!((d - 8.0).abs() < 1e-12);
    }

    #[test]
    fn obstacles_appear_on_time_and_move_along_their_path() {
        let m = spec(ObstacleKind::Moving, ObstacleShape::Cylinder);
        assert!(m.at(2.9).is_none());
        let (s, v) = m.at(5.0).expect("there");
        assert!((s.center_m - Vector2::new(14.0, 0.0)).norm() < 1e-12);
        assert!((v - Vector2::new(2.0, 0.0)).norm() < 1e-12);
        let (s, _) = m.at(3.0 + 7.5).expect("there");
        assert!((s.center_m - Vector2::new(20.0, 5.0)).norm() < 1e-12);
        let (s, v) = m.at(100.0).expect("there");
        assert!((s.center_m - Vector2::new(20.0, 10.0)).norm() < 1e-12);
        assert_eq!(v, Vector2::zeros(), "stopped at the last waypoint");
    }

    #[test]
    fn the_sensor_sees_within_range_and_field_of_regard_only() {
        let b = spec(ObstacleKind::Static, ObstacleShape::Box).solid();
        let mut k = SensingSpec::default();
        let ahead = Vector2::new(1.0, 0.0);
        assert_eq!(sense(&b, Vector3::new(-21.0, 0.0, 2.0), ahead, &k), Some(29.0));
        assert_eq!(
            sense(&b, Vector3::new(-23.0, 0.0, 2.0), ahead, &k),
            None,
            "31 m away"
        );
        k.field_of_regard_deg = 90.0;
        assert!(sense(&b, Vector3::new(-10.0, 0.0, 2.0), ahead, &k).is_some());
        assert!(
            sense(&b, Vector3::new(-10.0, 0.0, 2.0), -ahead, &k).is_none(),
            "behind"
        );
    }

    #[test]
    fn a_cylinder_becomes_an_octagon_that_covers_it() {
        let c = spec(ObstacleKind::Static, ObstacleShape::Cylinder).solid();
        let b = c.to_building("tree");
        let poly = b.footprint_m.expect("octagon");
        assert_eq!(poly.len(), 8);
        for p in poly {
            let r = (Vector2::from(p) - c.center_m).norm();
            assert!(r > 2.0 && r < 2.2, "{r}");
        }
    }
}
