//! From a lattice path to a smooth curve: line-of-sight shortcutting, then corner rounding
//! with quadratic Bézier blends, each piece checked against the buildings and the band.
//!
//! A shortcut is taken only when it is no slower than the path it replaces, with the speed
//! limit of each point's clearance (`SpeedLimits::for_clearance`): a straight line that hugs a
//! wall is shorter than the search's path down the middle of the street, but slower to fly.

use config::Map;
use nalgebra::Vector3;

use super::lattice::BandRegion;
use super::timing::SpeedLimits;

/// Largest distance between two clearance samples along a checked piece (m).
///
/// With samples `s` apart all `c` clear of the buildings, the piece between them keeps at
/// least `sqrt(c² − s²/4)`; at 0.25 m and c = radius + margin + 0.01 m that is radius + margin.
pub const CHECK_STEP_M: f64 = 0.25;

/// Spacing of the points of a blended corner (m).
const BLEND_STEP_M: f64 = 0.25;

/// Shortest blend kept before a corner is left sharp (m).
const MIN_BLEND_M: f64 = 0.05;

/// The test every piece of a planned path passes: clearance and altitude band.
#[derive(Debug, Clone, Copy)]
pub struct PathCheck<'a> {
    /// The buildings.
    pub map: &'a Map,
    /// Altitudes allowed inside the town.
    pub band: &'a BandRegion,
    /// Clearance every sample must keep from every building (m).
    pub clearance_m: f64,
}

impl PathCheck<'_> {
    /// Whether a point keeps the clearance and lies in the band where it is.
    pub fn point_ok(&self, p: Vector3<f64>) -> bool {
        self.band.allows(p) && self.clear(p, self.clearance_m)
    }

    /// Whether a point keeps `clearance_m` from every building (band not checked).
    pub fn clear(&self, p: Vector3<f64>, clearance_m: f64) -> bool {
        self.map
            .clearance(p, clearance_m)
            .is_none_or(|s| s.distance_m >= clearance_m)
    }

    /// Whether every sample of the straight piece a→b passes [`PathCheck::point_ok`].
    pub fn segment_ok(&self, a: Vector3<f64>, b: Vector3<f64>) -> bool {
        let n = ((b - a).norm() / CHECK_STEP_M).ceil().max(1.0) as usize;
        (0..=n).all(|k| self.point_ok(a + (b - a) * (k as f64 / n as f64)))
    }

    /// Whether the straight piece a→b keeps `clearance_m` (band not checked): for the
    /// connectors between an off-lattice start or goal and the lattice.
    pub fn connector_ok(&self, a: Vector3<f64>, b: Vector3<f64>, clearance_m: f64) -> bool {
        let n = ((b - a).norm() / CHECK_STEP_M).ceil().max(1.0) as usize;
        (0..=n).all(|k| self.clear(a + (b - a) * (k as f64 / n as f64), clearance_m))
    }
}

/// Greedy line-of-sight shortcutting: from each kept point, jump to the farthest later point
/// whose straight piece passes the check and takes no longer to fly than the points it
/// skips. Consecutive points are always kept (they passed).
pub fn shortcut(points: &[Vector3<f64>], check: &PathCheck, limits: &SpeedLimits) -> Vec<Vector3<f64>> {
    let Some(&first) = points.first() else {
        return Vec::new();
    };
    // Flight time to each point along the given path, in metres at cruise speed.
    let mut along = Vec::with_capacity(points.len());
    along.push(0.0);
    let mut total = 0.0;
    for w in points.windows(2) {
        // Unchecked: the given path passed its own checks (its connectors keep less).
        total += piece_time(check, limits, w[0], w[1], false).unwrap_or(0.0);
        along.push(total);
    }
    let faster = |a: usize, b: usize| {
        piece_time(check, limits, points[a], points[b], true).is_some_and(|t| t <= along[b] - along[a] + 1e-9)
    };
    let mut kept = vec![first];
    let mut anchor = 0;
    while anchor + 1 < points.len() {
        // Try the farthest point first, then step back; long clear runs end the loop early.
        let mut next = anchor + 1;
        let mut j = points.len() - 1;
        while j > anchor + 1 {
            if faster(anchor, j) {
                next = j;
                break;
            }
            // Halve the gap while far away, then walk point by point.
            let gap = j - anchor;
            j = if gap > 16 { anchor + gap / 2 } else { j - 1 };
        }
        // Having jumped to `next` after halving, push further while the view stays clear.
        while next + 1 < points.len() && faster(anchor, next + 1) {
            next += 1;
        }
        kept.push(points[next]);
        anchor = next;
    }
    kept
}

/// Flight time of the straight piece a→b at the speed limit of its clearance, in metres at
/// cruise speed, sampled every [`CHECK_STEP_M`] or closer; `None` only when `checked` and a
/// sample fails [`PathCheck::point_ok`].
fn piece_time(
    check: &PathCheck,
    limits: &SpeedLimits,
    a: Vector3<f64>,
    b: Vector3<f64>,
    checked: bool,
) -> Option<f64> {
    let length = (b - a).norm();
    let n = (length / CHECK_STEP_M).ceil().max(1.0) as usize;
    let search = limits.open_clearance_m.max(check.clearance_m);
    let mut time = 0.0;
    let mut previous = None;
    for k in 0..=n {
        let p = a + (b - a) * (k as f64 / n as f64);
        let clearance = check.map.clearance(p, search).map_or(search, |s| s.distance_m);
        if checked && !(check.band.allows(p) && clearance >= check.clearance_m) {
            return None;
        }
        let slowdown = limits.slowdown(clearance);
        if let Some(before) = previous {
            time += length / n as f64 * (before + slowdown) / 2.0;
        }
        previous = Some(slowdown);
    }
    Some(time)
}

/// Rounds every interior corner with a quadratic Bézier blend that passes the check; a blend
/// that fails is shortened, down to a sharp corner. Returns the points of the curve.
pub fn round_corners(waypoints: &[Vector3<f64>], check: &PathCheck, max_blend_m: f64) -> Vec<Vector3<f64>> {
    if waypoints.len() < 3 {
        return waypoints.to_vec();
    }
    let mut out = vec![waypoints[0]];
    for k in 1..waypoints.len() - 1 {
        let (a, p, b) = (waypoints[k - 1], waypoints[k], waypoints[k + 1]);
        let (into, out_of) = (p - a, b - p);
        let (l_in, l_out) = (into.norm(), out_of.norm());
        if l_in < 1e-9 || l_out < 1e-9 {
            out.push(p);
            continue;
        }
        let (u_in, u_out) = (into / l_in, out_of / l_out);
        // Each neighbouring corner may use at most half of the shared piece.
        let mut d = max_blend_m.min(l_in / 2.0).min(l_out / 2.0);
        let mut blend = None;
        while d >= MIN_BLEND_M {
            let samples = bezier_points(p - u_in * d, p, p + u_out * d);
            let ok = samples.windows(2).all(|w| check.point_ok(w[1])) && check.point_ok(samples[0]);
            if ok {
                blend = Some(samples);
                break;
            }
            d /= 2.0;
        }
        match blend {
            Some(samples) => out.extend(samples),
            None => out.push(p),
        }
    }
    if let Some(&last) = waypoints.last() {
        out.push(last);
    }
    out
}

/// Points of the quadratic Bézier from `a` to `c` with control `p`, at most
/// [`BLEND_STEP_M`] apart, checked at [`CHECK_STEP_M`] or closer.
fn bezier_points(a: Vector3<f64>, p: Vector3<f64>, c: Vector3<f64>) -> Vec<Vector3<f64>> {
    let chord = (p - a).norm() + (c - p).norm();
    let n = (chord / BLEND_STEP_M.min(CHECK_STEP_M)).ceil().max(2.0) as usize;
    (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            a * ((1.0 - t) * (1.0 - t)) + p * (2.0 * t * (1.0 - t)) + c * (t * t)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::timing::tests::limits;
    use super::*;
    use config::scenario::{BuildingSpec, MapSpec};

    fn block_map() -> Map {
        Map::from_spec(&MapSpec {
            min_m: [0.0, 0.0, 0.0],
            max_m: [60.0, 60.0, 20.0],
            buildings: vec![BuildingSpec {
                name: "block".into(),
                height_m: 10.0,
                footprint_m: None,
                center_m: Some([30.0, 30.0]),
                size_m: Some([10.0, 10.0]),
            }],
        })
    }

    fn open_band() -> BandRegion {
        BandRegion {
            town_min_m: [0.0, 0.0],
            town_max_m: [60.0, 60.0],
            altitude_min_m: 0.0,
            altitude_max_m: 20.0,
            floor_m: 0.0,
            ceiling_m: 20.0,
        }
    }

    /// The check every test here applies: 1.5 m from the buildings, the band open.
    fn path_check<'a>(map: &'a Map, band: &'a BandRegion) -> PathCheck<'a> {
        PathCheck {
            map,
            band,
            clearance_m: 1.5,
        }
    }

    #[test]
    fn shortcut_removes_collinear_points_and_keeps_the_corner_around_a_block() {
        let map = block_map();
        let band = open_band();
        let check = path_check(&map, &band);
        // Around the block's south-west corner (25, 25): east along y = 20, then north.
        let mut pts: Vec<Vector3<f64>> = (10..=40).map(|x| Vector3::new(x as f64, 20.0, 5.0)).collect();
        pts.extend((21..=45).map(|y| Vector3::new(40.0, y as f64, 5.0)));
        let kept = shortcut(&pts, &check, &limits());
        assert!(kept.len() >= 3 && kept.len() <= 4, "kept {kept:?}");
        assert!(kept.windows(2).all(|w| check.segment_ok(w[0], w[1])));
        let curve = round_corners(&kept, &check, 5.0);
        assert!(curve.iter().all(|&p| check.point_ok(p)));
    }

    #[test]
    fn shortcut_keeps_a_detour_down_the_street_that_is_faster_than_the_kerb() {
        let map = block_map();
        let band = open_band();
        let check = path_check(&map, &band);
        // Past the block's south face (y = 25) from x = 10 to 50, 1.5 m from it at both ends:
        // out to y = 19, where the street is open, along, and back.
        let mut pts: Vec<Vector3<f64>> = (0..=4)
            .map(|k| Vector3::new(10.0, 23.5 - 1.125 * k as f64, 5.0))
            .collect();
        pts.extend((11..=50).map(|x| Vector3::new(x as f64, 19.0, 5.0)));
        pts.extend((1..=4).map(|k| Vector3::new(50.0, 19.0 + 1.125 * k as f64, 5.0)));
        assert!(
            check.segment_ok(pts[0], *pts.last().unwrap()),
            "the kerb line is clear"
        );
        let kept = shortcut(&pts, &check, &limits());
        assert!(
            kept.len() > 2,
            "the straight line along the kerb is slower: {kept:?}"
        );
        // Beside the block (x 25–35) the path keeps more than the narrow clearance of 3 m.
        let beside = kept
            .windows(2)
            .flat_map(|w| (0..=100).map(move |k| w[0] + (w[1] - w[0]) * (k as f64 / 100.0)));
        let mut beside = beside.filter(|p| (25.0..=35.0).contains(&p.x));
        assert!(
            beside.all(|p| 25.0 - p.y > 3.0),
            "beside the block the path stays in the open: {kept:?}"
        );
    }
}
