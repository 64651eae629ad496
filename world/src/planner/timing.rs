//! Time parametrisation of a planned curve: a speed limit at every point (cruise speed, lower
//! in narrow passages, on tight turns and on steep climbs), an acceleration-limited forward
//! and backward pass, then sampling at a fixed time step into a [`ReferencePath`].

use config::{Map, ReferencePath};
use nalgebra::Vector3;

/// Largest distance between two points of a timed curve (m).
const PROFILE_STEP_M: f64 = 0.25;

/// Speed limits of the time parametrisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimits {
    /// Speed where the path is open (m/s).
    pub cruise_mps: f64,
    /// Speed where the clearance is under `narrow_clearance_m` (m/s).
    pub narrow_mps: f64,
    /// Below this clearance the narrow speed applies (m).
    pub narrow_clearance_m: f64,
    /// From this clearance on the cruise speed applies; linear in between (m).
    pub open_clearance_m: f64,
    /// Vertical speed limit (m/s).
    pub climb_mps: f64,
    /// Acceleration limit along and across the path (m/s²).
    pub accel_mps2: f64,
}

impl SpeedLimits {
    /// Speed allowed at a point with `clearance_m` from the nearest building (m/s).
    pub fn for_clearance(&self, clearance_m: f64) -> f64 {
        if clearance_m <= self.narrow_clearance_m {
            return self.narrow_mps.min(self.cruise_mps);
        }
        let span = (self.open_clearance_m - self.narrow_clearance_m).max(1e-9);
        let f = ((clearance_m - self.narrow_clearance_m) / span).min(1.0);
        self.narrow_mps + (self.cruise_mps - self.narrow_mps).max(0.0) * f
    }

    /// How many times longer a metre takes at `clearance_m` than at cruise speed (≥ 1).
    pub fn slowdown(&self, clearance_m: f64) -> f64 {
        (self.cruise_mps / self.for_clearance(clearance_m).max(1e-9)).max(1.0)
    }
}

/// A curve with arc length, speed and time at each point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimedCurve {
    /// Points (m).
    pub points_m: Vec<Vector3<f64>>,
    /// Speed limit at each point before the acceleration passes (m/s).
    pub limit_mps: Vec<f64>,
    /// Speed at each point (m/s).
    pub speed_mps: Vec<f64>,
    /// Time of each point (s).
    pub time_s: Vec<f64>,
}

impl TimedCurve {
    /// Densifies `curve` to at most `PROFILE_STEP_M` (0.25 m) between points and computes its speed
    /// limits; speeds and times stay empty until [`TimedCurve::profile`].
    pub fn with_limits(curve: &[Vector3<f64>], map: &Map, limits: &SpeedLimits) -> TimedCurve {
        let mut points = Vec::with_capacity(curve.len() * 2);
        for w in curve.windows(2) {
            let n = ((w[1] - w[0]).norm() / PROFILE_STEP_M).ceil().max(1.0) as usize;
            for k in 0..n {
                points.push(w[0] + (w[1] - w[0]) * (k as f64 / n as f64));
            }
        }
        if let Some(&last) = curve.last() {
            points.push(last);
        }
        let n = points.len();
        let mut limit = vec![limits.cruise_mps; n];
        for i in 0..n {
            let clearance = map
                .clearance(points[i], limits.open_clearance_m)
                .map_or(f64::INFINITY, |s| s.distance_m);
            let mut v = limits.for_clearance(clearance);
            if i > 0 && i + 1 < n {
                let (a, b) = (points[i] - points[i - 1], points[i + 1] - points[i]);
                let (la, lb) = (a.norm(), b.norm());
                if la > 1e-9 && lb > 1e-9 {
                    let angle = (a.dot(&b) / (la * lb)).clamp(-1.0, 1.0).acos();
                    let curvature = angle / ((la + lb) / 2.0);
                    if curvature > 1e-9 {
                        v = v.min((limits.accel_mps2 / curvature).sqrt());
                    }
                }
            }
            for seg in [
                i.checked_sub(1).map(|j| (j, i)),
                (i + 1 < n).then_some((i, i + 1)),
            ]
            .into_iter()
            .flatten()
            {
                let d = points[seg.1] - points[seg.0];
                let slope = d.z.abs() / d.norm().max(1e-9);
                if slope > 1e-9 {
                    v = v.min(limits.climb_mps / slope);
                }
            }
            limit[i] = v;
        }
        TimedCurve {
            points_m: points,
            limit_mps: limit,
            speed_mps: Vec::new(),
            time_s: Vec::new(),
        }
    }

    /// Total length (m).
    pub fn length_m(&self) -> f64 {
        self.points_m.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }

    /// The highest speed the curve can start with and still stop at the end (m/s).
    pub fn max_start_speed_mps(&self, accel_mps2: f64, end_mps: f64) -> f64 {
        let mut v = backward_pass(&self.points_m, &self.limit_mps, accel_mps2, end_mps);
        v.truncate(1);
        v.first().copied().unwrap_or(0.0)
    }

    /// Computes speeds (starting at `start_mps`, ending at `end_mps`) and times from `t0_s`.
    pub fn profile(&mut self, accel_mps2: f64, start_mps: f64, end_mps: f64, t0_s: f64) {
        let n = self.points_m.len();
        let mut v = backward_pass(&self.points_m, &self.limit_mps, accel_mps2, end_mps);
        if n == 0 {
            return;
        }
        v[0] = v[0].min(start_mps.max(0.0));
        for i in 1..n {
            let ds = (self.points_m[i] - self.points_m[i - 1]).norm();
            v[i] = v[i].min((v[i - 1] * v[i - 1] + 2.0 * accel_mps2 * ds).sqrt());
        }
        let mut t = vec![t0_s; n];
        for i in 1..n {
            let ds = (self.points_m[i] - self.points_m[i - 1]).norm();
            // From rest, the first piece takes sqrt(2 ds / a): never divide by zero speed.
            let mean = ((v[i] + v[i - 1]) / 2.0).max((accel_mps2 * ds / 2.0).sqrt());
            t[i] = t[i - 1] + if ds > 0.0 { ds / mean } else { 0.0 };
        }
        self.speed_mps = v;
        self.time_s = t;
    }

    /// Appends `next` (already profiled), dropping its first point when it repeats our last.
    pub fn append(&mut self, next: &TimedCurve) {
        let skip = match (self.points_m.last(), next.points_m.first()) {
            (Some(a), Some(b)) if (a - b).norm() < 1e-9 => 1,
            _ => 0,
        };
        self.points_m
            .extend_from_slice(&next.points_m[skip.min(next.points_m.len())..]);
        self.limit_mps
            .extend_from_slice(&next.limit_mps[skip.min(next.limit_mps.len())..]);
        self.speed_mps
            .extend_from_slice(&next.speed_mps[skip.min(next.speed_mps.len())..]);
        self.time_s
            .extend_from_slice(&next.time_s[skip.min(next.time_s.len())..]);
    }

    /// Time of the last point (s).
    pub fn end_time_s(&self) -> f64 {
        self.time_s.last().copied().unwrap_or(0.0)
    }

    /// Unit tangent at point `i`, from its neighbours.
    fn tangent(&self, i: usize) -> Vector3<f64> {
        let n = self.points_m.len();
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n.saturating_sub(1)));
        let d = self.points_m[b] - self.points_m[a];
        let l = d.norm();
        if l > 1e-12 { d / l } else { Vector3::zeros() }
    }

    /// Samples the profiled curve every `step_s` from its first time into a reference path.
    pub fn sample(&self, step_s: f64) -> ReferencePath {
        let n = self.points_m.len();
        let t0 = self.time_s.first().copied().unwrap_or(0.0);
        let count = if n == 0 {
            0
        } else {
            ((self.end_time_s() - t0) / step_s).ceil() as usize + 1
        };
        let mut positions = Vec::with_capacity(count);
        let mut velocities = Vec::with_capacity(count);
        let mut i = 0;
        for k in 0..count {
            let t = t0 + k as f64 * step_s;
            while i + 2 < n && self.time_s[i + 1] <= t {
                i += 1;
            }
            if n == 1 || t >= self.end_time_s() {
                positions.push(self.points_m[n - 1].into());
                velocities.push([0.0; 3]);
                continue;
            }
            let (ta, tb) = (self.time_s[i], self.time_s[i + 1]);
            let f = if tb > ta {
                ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let p = self.points_m[i] + (self.points_m[i + 1] - self.points_m[i]) * f;
            let va = self.tangent(i) * self.speed_mps[i];
            let vb = self.tangent(i + 1) * self.speed_mps[i + 1];
            positions.push(p.into());
            velocities.push((va + (vb - va) * f).into());
        }
        ReferencePath {
            start_time_s: t0,
            step_s,
            positions_m: positions,
            velocities_mps: velocities,
        }
    }
}

/// Speeds from the end backwards: never faster than the limit or than can stop in time.
fn backward_pass(points: &[Vector3<f64>], limit: &[f64], accel_mps2: f64, end_mps: f64) -> Vec<f64> {
    let n = points.len();
    let mut v = limit.to_vec();
    if n == 0 {
        return v;
    }
    v[n - 1] = v[n - 1].min(end_mps);
    for i in (0..n - 1).rev() {
        let ds = (points[i + 1] - points[i]).norm();
        v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * accel_mps2 * ds).sqrt());
    }
    v
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use config::scenario::MapSpec;

    /// The limits the planner's tests fly: 4 m/s under 3 m of clearance, 10 m/s from 6 m.
    pub(in crate::planner) fn limits() -> SpeedLimits {
        SpeedLimits {
            cruise_mps: 10.0,
            narrow_mps: 4.0,
            narrow_clearance_m: 3.0,
            open_clearance_m: 6.0,
            climb_mps: 3.0,
            accel_mps2: 2.0,
        }
    }

    #[test]
    fn straight_run_from_rest_accelerates_cruises_and_stops() {
        let map = Map::from_spec(&MapSpec {
            min_m: [0.0, 0.0, 0.0],
            max_m: [200.0, 10.0, 10.0],
            buildings: vec![],
        });
        let line = [Vector3::new(0.0, 5.0, 5.0), Vector3::new(100.0, 5.0, 5.0)];
        let mut curve = TimedCurve::with_limits(&line, &map, &limits());
        curve.profile(2.0, 0.0, 0.0, 3.0);
        // 25 m to reach 10 m/s at 2 m/s², 50 m of cruise, 25 m to stop: 5 + 5 + 5 s.
        assert!(
            (curve.end_time_s() - 18.0).abs() < 0.1,
            "end {}",
            curve.end_time_s()
        );
        let path = curve.sample(0.1);
        assert_eq!(path.start_time_s, 3.0);
        let top = path.velocities_mps.iter().map(|v| v[0]).fold(0.0, f64::max);
        assert!((top - 10.0).abs() < 1e-6);
        assert_eq!(*path.positions_m.last().unwrap(), [100.0, 5.0, 5.0]);
        // Accelerations between samples stay within the limit (plus interpolation slack).
        let worst = path
            .velocities_mps
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).abs() / 0.1)
            .fold(0.0, f64::max);
        assert!(worst <= 2.0 + 0.1, "accel {worst}");
    }

    #[test]
    fn clearance_limit_is_narrow_speed_under_three_metres_and_cruise_in_the_open() {
        let l = limits();
        assert_eq!(l.for_clearance(2.0), 4.0);
        assert_eq!(l.for_clearance(4.5), 7.0);
        assert_eq!(l.for_clearance(50.0), 10.0);
    }
}
