//! The replanner's input set U of Eq. 6: the accelerations the tracking controller can follow.
//!
//! The paper's box |a_i| ≤ a_max lets a diagonal plan ask for √2 a_max horizontally, while the
//! controller tilts at most `max_tilt_rad`, which at hover delivers g·tan(tilt) (4.57 m/s² at
//! 25°) in any horizontal direction, and less while descending (the thrust's vertical part is
//! then smaller). U is therefore a disk for the horizontal part and an interval for the
//! vertical part:
//!
//! ```text
//! |a_z| ≤ v̄ = ½ a_max,   ‖a_xy‖ ≤ h̄ = min(a_max, margin · (g − v̄) · tan(tilt))
//! ```
//!
//! so every plan is flyable even at the fastest planned descent, with `margin` of the tilt left
//! for the controller's feedback on the tracking error. The projection onto U is exact and
//! cheap (scale the horizontal part, clamp the vertical one).

use nalgebra::Vector3;

/// Share of the tilt-limited horizontal acceleration the plan may use; the rest is the
/// controller's, to correct the tracking error on top of the plan's feed-forward.
pub const TILT_MARGIN: f64 = 0.9;

/// The vertical bound as a share of the vehicle's acceleration limit.
pub const VERTICAL_SHARE: f64 = 0.5;

/// The input set: a horizontal disk times a vertical interval (m/s²), or the paper's box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputSet {
    /// Largest horizontal acceleration magnitude ‖a_xy‖ (m/s²); per axis for the box.
    pub horizontal_mps2: f64,
    /// Largest vertical acceleration |a_z| (m/s²).
    pub vertical_mps2: f64,
    /// The paper's per-axis box |a_i| ≤ `horizontal_mps2` instead of the disk (ablations).
    pub per_axis_box: bool,
}

impl InputSet {
    /// The accelerations a tracking controller with `gains` flies without saturating at
    /// hover: the tilt limit's horizontal g·tan(tilt) (capped by the acceleration limit) and
    /// the acceleration limit vertically.
    pub fn deliverable_by(gains: &crate::controller::ControllerGains) -> InputSet {
        InputSet::disk(
            (crate::plant::helicopter_gravity_mps2() * gains.max_tilt_rad.tan()).min(gains.max_accel_mps2),
            gains.max_accel_mps2,
        )
    }

    /// The set a controller with tilt limit `max_tilt_rad` can follow, for a vehicle whose
    /// acceleration limit is `max_accel_mps2`, under gravity `gravity_mps2`.
    pub fn for_vehicle(max_accel_mps2: f64, max_tilt_rad: f64, gravity_mps2: f64) -> InputSet {
        let vertical = VERTICAL_SHARE * max_accel_mps2;
        let tilt_limited = TILT_MARGIN * (gravity_mps2 - vertical).max(0.0) * max_tilt_rad.tan();
        InputSet {
            horizontal_mps2: max_accel_mps2.min(tilt_limited),
            vertical_mps2: vertical,
            per_axis_box: false,
        }
    }

    /// The paper's box |a_i| ≤ `max_accel_mps2` on every axis.
    pub fn paper_box(max_accel_mps2: f64) -> InputSet {
        InputSet {
            horizontal_mps2: max_accel_mps2,
            vertical_mps2: max_accel_mps2,
            per_axis_box: true,
        }
    }

    /// A horizontal disk of `horizontal_mps2` times |a_z| ≤ `vertical_mps2`.
    pub fn disk(horizontal_mps2: f64, vertical_mps2: f64) -> InputSet {
        InputSet {
            horizontal_mps2,
            vertical_mps2,
            per_axis_box: false,
        }
    }

    /// The nearest point of the set to `a`.
    #[inline]
    pub fn project(&self, a: Vector3<f64>) -> Vector3<f64> {
        if self.per_axis_box {
            let m = self.horizontal_mps2;
            return Vector3::new(
                a.x.clamp(-m, m),
                a.y.clamp(-m, m),
                a.z.clamp(-self.vertical_mps2, self.vertical_mps2),
            );
        }
        let h = a.xy().norm();
        let scale = if h > self.horizontal_mps2 {
            self.horizontal_mps2 / h
        } else {
            1.0
        };
        Vector3::new(
            a.x * scale,
            a.y * scale,
            a.z.clamp(-self.vertical_mps2, self.vertical_mps2),
        )
    }

    /// Projects a flat decision vector (three inputs per step) onto the set, step by step.
    pub fn project_inputs(&self, u: &mut [f64]) {
        for uk in u.chunks_exact_mut(3) {
            let p = self.project(Vector3::new(uk[0], uk[1], uk[2]));
            uk.copy_from_slice(p.as_slice());
        }
    }

    /// Whether `a` lies in the set (up to `tolerance`).
    pub fn contains(&self, a: &Vector3<f64>, tolerance: f64) -> bool {
        let horizontal = if self.per_axis_box {
            a.x.abs().max(a.y.abs())
        } else {
            a.xy().norm()
        };
        horizontal <= self.horizontal_mps2 + tolerance && a.z.abs() <= self.vertical_mps2 + tolerance
    }

    /// The largest acceleration along the unit vector `n` the set holds: max n·a over the set.
    pub fn support(&self, n: &Vector3<f64>) -> f64 {
        let horizontal = if self.per_axis_box {
            n.x.abs() + n.y.abs()
        } else {
            n.xy().norm()
        };
        self.horizontal_mps2 * horizontal + self.vertical_mps2 * n.z.abs()
    }
}

impl optimization_engine::constraints::Constraint for InputSet {
    fn project(&self, x: &mut [f64]) -> optimization_engine::FunctionCallResult {
        self.project_inputs(x);
        Ok(())
    }

    fn is_convex(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;

    #[test]
    fn a_diagonal_input_is_scaled_to_the_disk_not_clamped_per_axis() {
        let set = InputSet::for_vehicle(4.0, 25f64.to_radians(), G);
        let p = set.project(Vector3::new(4.0, 4.0, 0.0));
        assert!((p.xy().norm() - set.horizontal_mps2).abs() < 1e-12);
        assert!((p.x - p.y).abs() < 1e-12, "direction kept");
    }

    #[test]
    fn the_horizontal_bound_leaves_the_controller_its_margin_at_the_fastest_descent() {
        let tilt = 25f64.to_radians();
        let set = InputSet::for_vehicle(4.0, tilt, G);
        assert_eq!(set.vertical_mps2, 2.0);
        let deliverable = (G - set.vertical_mps2) * tilt.tan();
        assert!((set.horizontal_mps2 - TILT_MARGIN * deliverable).abs() < 1e-12);
        assert!(set.horizontal_mps2 < 4.0);
    }

    #[test]
    fn projection_is_idempotent_and_a_point_inside_stays() {
        let set = InputSet::for_vehicle(4.0, 25f64.to_radians(), G);
        let inside = Vector3::new(1.0, -1.0, 0.5);
        assert_eq!(set.project(inside), inside);
        let p = set.project(Vector3::new(-9.0, 3.0, -7.0));
        assert_eq!(set.project(p), p);
        assert!(set.contains(&p, 1e-12));
        assert_eq!(p.z, -set.vertical_mps2);
    }

    #[test]
    fn support_is_the_largest_acceleration_along_a_direction() {
        let set = InputSet::for_vehicle(4.0, 25f64.to_radians(), G);
        assert!((set.support(&Vector3::x()) - set.horizontal_mps2).abs() < 1e-12);
        assert!((set.support(&-Vector3::z()) - set.vertical_mps2).abs() < 1e-12);
    }
}
