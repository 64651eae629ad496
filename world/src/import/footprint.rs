//! From a feature's polygons in degrees to footprints the validator accepts: projected onto the
//! local tangent plane, simplified, repaired, cleared of slivers, and cut into pieces without
//! holes (a courtyard stays open air: our buildings are prisms over simple polygons).
//!
//! All polygon work is georust's `geo` (i_overlay inside): this file only chooses the steps.

use geo::algorithm::buffer::{BufferStyle, LineJoin};
use geo::{
    Area, BooleanOps, BoundingRect, Buffer, Coord, Distance, Geodesic, LineString, MultiPolygon, Point,
    Polygon, Rect, RemoveRepeatedPoints, Simplify, Validation,
};

/// WGS 84 semi-major axis (m).
const WGS84_A_M: f64 = 6_378_137.0;
/// WGS 84 first eccentricity squared.
const WGS84_E2: f64 = 6.694_379_990_14e-3;
/// Ramer–Douglas–Peucker tolerance for footprints (m): below what a map of buildings knows.
const SIMPLIFY_M: f64 = 0.1;
/// Smallest footprint kept (m²): less is a shape without area (collinear or collapsed).
const MIN_AREA_M2: f64 = 0.01;
/// Area of thin parts (m²) below which the difference is the offsets' rounding, not a part.
const THIN_TOLERANCE_M2: f64 = 0.05;
/// Area a footprint may lose to the clip's snapping without counting as cut (m²).
const CLIP_TOLERANCE_M2: f64 = 0.01;
/// Smallest interior angle a restored corner keeps sharp (rad); sharper ones are bevelled.
const MITER_MIN_ANGLE_RAD: f64 = 0.2;

/// The local tangent plane at an origin: east and north (m) of a longitude and latitude.
#[derive(Debug, Clone, Copy)]
pub struct TangentPlane {
    lat0_rad: f64,
    lon0_rad: f64,
    origin_ecef_m: [f64; 3],
}

impl TangentPlane {
    /// The plane touching the WGS 84 ellipsoid at (`lat_deg`, `lon_deg`).
    pub fn new(lat_deg: f64, lon_deg: f64) -> TangentPlane {
        let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
        TangentPlane {
            lat0_rad: lat,
            lon0_rad: lon,
            origin_ecef_m: ecef(lat, lon),
        }
    }

    /// East, north and up (m) of a point on the ellipsoid: up is negative away from the origin,
    /// where the ground falls below the plane.
    pub fn enu(&self, lon_deg: f64, lat_deg: f64) -> [f64; 3] {
        let p = ecef(lat_deg.to_radians(), lon_deg.to_radians());
        let d = [0, 1, 2].map(|k| p[k] - self.origin_ecef_m[k]);
        let (sl, cl) = self.lat0_rad.sin_cos();
        let (so, co) = self.lon0_rad.sin_cos();
        [
            -so * d[0] + co * d[1],
            -sl * co * d[0] - sl * so * d[1] + cl * d[2],
            cl * co * d[0] + cl * so * d[1] + sl * d[2],
        ]
    }

    /// How far the plane's horizontal distance from the origin differs from the geodesic one
    /// at a point (m): the projection's error there.
    pub fn distance_error_m(&self, lon_deg: f64, lat_deg: f64) -> f64 {
        let [e, n, _] = self.enu(lon_deg, lat_deg);
        let origin = Point::new(self.lon0_rad.to_degrees(), self.lat0_rad.to_degrees());
        let geodesic = Geodesic.distance(origin, Point::new(lon_deg, lat_deg));
        (e.hypot(n) - geodesic).abs()
    }
}

/// Earth-centred, earth-fixed coordinates of a point on the ellipsoid (m).
fn ecef(lat: f64, lon: f64) -> [f64; 3] {
    let n = WGS84_A_M / (1.0 - WGS84_E2 * lat.sin().powi(2)).sqrt();
    [
        n * lat.cos() * lon.cos(),
        n * lat.cos() * lon.sin(),
        n * (1.0 - WGS84_E2) * lat.sin(),
    ]
}

/// What [`footprints`] did to one polygon, for the import's report.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub struct Repairs {
    /// Polygons whose rings crossed themselves or each other, made valid.
    pub self_intersecting: usize,
    /// Polygons with parts thinner than the vehicle's radius (walls, spikes), grown to it.
    pub thickened: usize,
    /// Polygons without area (collinear, collapsed), dropped.
    pub dropped: usize,
    /// Holes (courtyards) kept open by cutting their building into pieces.
    pub holes: usize,
    /// Polygons cut at the edge of the imported area.
    pub clipped: usize,
}

impl std::ops::AddAssign for Repairs {
    fn add_assign(&mut self, o: Repairs) {
        self.self_intersecting += o.self_intersecting;
        self.thickened += o.thickened;
        self.dropped += o.dropped;
        self.holes += o.holes;
        self.clipped += o.clipped;
    }
}

/// A polygon in degrees onto the plane (m).
pub fn project(plane: &TangentPlane, polygon: &Polygon<f64>) -> Polygon<f64> {
    let ring = |line: &LineString<f64>| {
        LineString::new(
            line.coords()
                .map(|c| {
                    let [x, y, _] = plane.enu(c.x, c.y);
                    Coord { x, y }
                })
                .collect(),
        )
    };
    Polygon::new(
        ring(polygon.exterior()),
        polygon.interiors().iter().map(ring).collect(),
    )
}

/// The footprints (counter-clockwise simple rings, m) of one projected polygon: cut to `area`
/// when given, every part thinner than `min_width_m` grown to that width. Solid matter is never
/// removed (a vehicle would fly into a wall the map forgot); only shapes without area go.
pub fn footprints(
    polygon: &Polygon<f64>,
    area: Option<&Rect<f64>>,
    min_width_m: f64,
) -> (Vec<Vec<[f64; 2]>>, Repairs) {
    let mut repairs = Repairs::default();
    let simplified = polygon.remove_repeated_points().simplify(SIMPLIFY_M);
    // A union with nothing: i_overlay resolves crossings with the even-odd rule GeoJSON rings
    // follow, whatever their winding.
    let mut shape = simplified.union(&MultiPolygon::<f64>::new(Vec::new()));
    if !simplified.is_valid() {
        repairs.self_intersecting += 1;
    }
    if let Some(rect) = area {
        let whole_m2 = shape.unsigned_area();
        shape = shape.intersection(&rect.to_polygon());
        // i_overlay snaps to a grid fitted to both shapes: a loss within it is no cut.
        if shape.unsigned_area() < whole_m2 - CLIP_TOLERANCE_M2 {
            repairs.clipped += 1;
        }
    }
    if shape.unsigned_area() < MIN_AREA_M2 {
        repairs.dropped += 1;
        return (Vec::new(), repairs);
    }
    let d_m = min_width_m / 2.0;
    let thin = shape.difference(&open(&shape, d_m));
    if thin.unsigned_area() > THIN_TOLERANCE_M2 {
        repairs.thickened += 1;
        shape = shape.union(&thin.buffer_with_style(sharp(d_m)));
    }
    let mut out = Vec::new();
    for piece in shape {
        repairs.holes += piece.interiors().len();
        split_holes(piece, &mut out);
    }
    let rings = out.into_iter().filter_map(|p| ring_of(&p)).collect::<Vec<_>>();
    if rings.is_empty() {
        repairs.dropped += 1;
    }
    (rings, repairs)
}

/// Offsets by `d_m` (inwards when negative) keeping corners sharp.
fn sharp(d_m: f64) -> BufferStyle<f64> {
    BufferStyle::new(d_m).line_join(LineJoin::Miter(MITER_MIN_ANGLE_RAD))
}

/// Erosion then dilation by `d_m` with sharp corners: what is thinner than 2 `d_m` goes, the
/// rest keeps its shape.
fn open(shape: &MultiPolygon<f64>, d_m: f64) -> MultiPolygon<f64> {
    let eroded = shape.buffer_with_style(sharp(-d_m));
    if eroded.0.is_empty() {
        return eroded;
    }
    // Dilation may round a corner out past the original; the original bounds the result.
    eroded.buffer_with_style(sharp(d_m)).intersection(shape)
}

/// Cuts a polygon along north-south lines through its holes until no piece has one.
fn split_holes(polygon: Polygon<f64>, out: &mut Vec<Polygon<f64>>) {
    let Some(hole) = polygon.interiors().first() else {
        out.push(polygon);
        return;
    };
    let (Some(h), Some(b)) = (hole.bounding_rect(), polygon.bounding_rect()) else {
        return;
    };
    let x_cut = (h.min().x + h.max().x) / 2.0;
    let pad = 1.0;
    let west = Rect::new(
        Coord {
            x: b.min().x - pad,
            y: b.min().y - pad,
        },
        Coord {
            x: x_cut,
            y: b.max().y + pad,
        },
    );
    let east = Rect::new(
        Coord {
            x: x_cut,
            y: b.min().y - pad,
        },
        Coord {
            x: b.max().x + pad,
            y: b.max().y + pad,
        },
    );
    for side in [west, east] {
        for piece in polygon.intersection(&side.to_polygon()) {
            split_holes(piece, out);
        }
    }
}

/// The exterior ring as a counter-clockwise footprint without its closing vertex, when it is a
/// simple polygon with area.
fn ring_of(polygon: &Polygon<f64>) -> Option<Vec<[f64; 2]>> {
    // Centimetres: what a scenario file writes, rounded before the ring is judged.
    let mut ring: Vec<[f64; 2]> = polygon
        .exterior()
        .coords()
        .map(|c| [c.x, c.y].map(|v| (v * 100.0).round() / 100.0))
        .collect();
    ring.dedup();
    if ring.len() > 1 && ring.first() == ring.last() {
        ring.pop();
    }
    if ring.len() < 3 || config::map::signed_area(&ring).abs() < MIN_AREA_M2 {
        return None;
    }
    if config::map::signed_area(&ring) < 0.0 {
        ring.reverse();
    }
    is_simple_ring(&ring).then_some(ring)
}

/// The validator's own test: no two edges cross. Quadratic, so only for simplified rings.
fn is_simple_ring(ring: &[[f64; 2]]) -> bool {
    let n = ring.len();
    if n > 20_000 {
        return false;
    }
    (0..n).all(|i| {
        (i + 1..n)
            .all(|j| !config::map::segments_cross(ring[i], ring[(i + 1) % n], ring[j], ring[(j + 1) % n]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, y0: f64, side: f64) -> LineString<f64> {
        LineString::from(vec![
            (x0, y0),
            (x0 + side, y0),
            (x0 + side, y0 + side),
            (x0, y0 + side),
            (x0, y0),
        ])
    }

    #[test]
    fn the_plane_is_within_centimetres_over_a_kilometre() {
        let plane = TangentPlane::new(32.36, -84.95);
        // About 1 km north-east.
        let error = plane.distance_error_m(-84.95 + 0.0076, 32.36 + 0.0064);
        assert!(error < 0.05, "{error}");
        let [e, n, _] = plane.enu(-84.95, 32.36 + 0.009);
        assert!(e.abs() < 1e-6 && (n - 998.0).abs() < 5.0, "{e} {n}");
    }

    #[test]
    fn a_courtyard_stays_open_air() {
        let p = Polygon::new(square(0.0, 0.0, 30.0), vec![square(10.0, 10.0, 10.0)]);
        let (rings, repairs) = footprints(&p, None, 1.0);
        assert_eq!(repairs.holes, 1);
        assert!(rings.len() >= 2);
        let area: f64 = rings.iter().map(|r| config::map::signed_area(r)).sum();
        assert!((area - 800.0).abs() < 1e-3, "{area}");
        let courtyard = nalgebra::Vector2::new(15.0, 15.0);
        assert!(rings.iter().all(|r| !inside(r, courtyard)));
    }

    #[test]
    fn a_bowtie_becomes_two_triangles_and_thin_parts_grow() {
        let bowtie = Polygon::new(
            LineString::from(vec![
                (0.0, 0.0),
                (10.0, 10.0),
                (10.0, 0.0),
                (0.0, 10.0),
                (0.0, 0.0),
            ]),
            vec![],
        );
        let (rings, repairs) = footprints(&bowtie, None, 1.0);
        assert_eq!((rings.len(), repairs.self_intersecting), (2, 1));
        // A wall thinner than a vehicle stays a wall, grown to the vehicle's radius.
        let wall = Polygon::new(
            LineString::from(vec![(0.0, 0.0), (40.0, 0.0), (40.0, 0.4), (0.0, 0.4), (0.0, 0.0)]),
            vec![],
        );
        let (rings, repairs) = footprints(&wall, None, 1.0);
        assert_eq!((rings.len(), repairs.thickened, repairs.dropped), (1, 1, 0));
        let area = config::map::signed_area(&rings[0]);
        assert!(area >= 40.0 - 1e-6, "{area}");
        // A spike thinner than a vehicle grows; the block it hangs from keeps its corners.
        let spiked = Polygon::new(
            LineString::from(vec![
                (0.0, 0.0),
                (10.0, 0.0),
                (10.0, 5.0),
                (20.0, 5.0),
                (20.0, 5.3),
                (10.0, 5.3),
                (10.0, 10.0),
                (0.0, 10.0),
                (0.0, 0.0),
            ]),
            vec![],
        );
        let (rings, repairs) = footprints(&spiked, None, 1.0);
        assert_eq!((rings.len(), repairs.thickened), (1, 1));
        let area = config::map::signed_area(&rings[0]);
        // The 0.3 m spike grows by half the radius on every side: 10.5 m by 1.3 m.
        assert!((area - (100.0 + 10.5 * 1.3)).abs() < 0.5, "{area}");
        assert!(rings[0].contains(&[0.0, 0.0]) && rings[0].contains(&[10.0, 10.0]));
        // A collinear ring has no area: it goes.
        let flat = Polygon::new(
            LineString::from(vec![(0.0, 0.0), (5.0, 0.0), (10.0, 0.0), (0.0, 0.0)]),
            vec![],
        );
        assert_eq!(footprints(&flat, None, 1.0).1.dropped, 1);
    }

    fn inside(ring: &[[f64; 2]], p: nalgebra::Vector2<f64>) -> bool {
        let b = config::map::Building {
            name: String::new(),
            footprint_m: ring.to_vec(),
            height_m: 1.0,
            bbox_min_m: [f64::NEG_INFINITY; 2],
            bbox_max_m: [f64::INFINITY; 2],
        };
        b.footprint_contains(p)
    }
}
