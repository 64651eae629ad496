//! Building map geometry and the queries every process needs: inside a building, nearest
//! building surfaces (the replanner's wall term), clearance of a point or a segment.
//!
//! Buildings are vertical prisms over simple polygons standing on the ground (z = 0). A
//! uniform grid over the plane indexes them so a query touches only the buildings near it.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::scenario::{BuildingSpec, MapSpec};

mod corner;
pub use corner::corner_plane_normal;

/// Side of one spatial-index cell (m): about a street block, so a 30 m query reads few cells.
const INDEX_CELL_M: f64 = 20.0;

/// A building: a prism from the ground to `height_m` over `footprint_m`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Building {
    /// Name from the scenario file.
    pub name: String,
    /// Footprint polygon, counter-clockwise (m).
    pub footprint_m: Vec<[f64; 2]>,
    /// Roof height (m).
    pub height_m: f64,
    /// Footprint bounding box: south-west corner (m).
    pub bbox_min_m: [f64; 2],
    /// Footprint bounding box: north-east corner (m).
    pub bbox_max_m: [f64; 2],
}

/// The point of a building surface nearest to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// Index of the building in [`Map::buildings`].
    pub building: usize,
    /// The nearest surface point (m).
    pub point_m: Vector3<f64>,
    /// Signed distance from the query point: negative inside the building (m).
    pub distance_m: f64,
    /// The outward normals of the two walls meeting at the point, when it is a convex corner
    /// of a wall at the query point's height, seen from outside ([`Building::corner_normals`]).
    pub corner_normals: Option<[Vector2<f64>; 2]>,
}

/// The building map with its spatial index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Map {
    /// South-west-bottom corner of the simulated volume (m).
    pub min_m: [f64; 3],
    /// North-east-top corner of the simulated volume (m).
    pub max_m: [f64; 3],
    /// All buildings.
    pub buildings: Vec<Building>,
    index: GridIndex,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct GridIndex {
    origin_m: [f64; 2],
    columns: usize,
    rows: usize,
    /// Where each cell's ids start in `ids`, row-major, and one past the last cell's end: one
    /// `u32` a cell, where a `Vec` a cell cost 24 bytes and an allocation (docs/PERFORMANCE.md,
    /// "Memory per agent").
    starts: Vec<u32>,
    /// Building ids of every cell, cell after cell, each cell's in building order.
    ids: Vec<u32>,
}

impl Building {
    /// Builds a building from its scenario entry; `None` when it has no valid footprint form.
    pub fn from_spec(spec: &BuildingSpec) -> Option<Building> {
        let mut footprint = match (&spec.footprint_m, spec.center_m, spec.size_m) {
            (Some(poly), None, None) => poly.clone(),
            (None, Some(c), Some(s)) => {
                let (hx, hy) = (s[0] / 2.0, s[1] / 2.0);
                vec![
                    [c[0] - hx, c[1] - hy],
                    [c[0] + hx, c[1] - hy],
                    [c[0] + hx, c[1] + hy],
                    [c[0] - hx, c[1] + hy],
                ]
            }
            _ => return None,
        };
        if signed_area(&footprint) < 0.0 {
            footprint.reverse();
        }
        let mut bbox_min = [f64::INFINITY; 2];
        let mut bbox_max = [f64::NEG_INFINITY; 2];
        for v in &footprint {
            for k in 0..2 {
                bbox_min[k] = bbox_min[k].min(v[k]);
                bbox_max[k] = bbox_max[k].max(v[k]);
            }
        }
        Some(Building {
            name: spec.name.clone(),
            footprint_m: footprint,
            height_m: spec.height_m,
            bbox_min_m: bbox_min,
            bbox_max_m: bbox_max,
        })
    }

    /// Footprint area (m²).
    pub fn area_m2(&self) -> f64 {
        signed_area(&self.footprint_m).abs()
    }

    /// Whether the horizontal point lies inside the footprint (boundary counts as inside).
    pub fn footprint_contains(&self, p: Vector2<f64>) -> bool {
        if p.x < self.bbox_min_m[0]
            || p.x > self.bbox_max_m[0]
            || p.y < self.bbox_min_m[1]
            || p.y > self.bbox_max_m[1]
        {
            return false;
        }
        if self.nearest_edge_point(p).1 == 0.0 {
            return true;
        }
        polygon_contains(&self.footprint_m, p)
    }

    /// Nearest point of the footprint boundary and its distance.
    fn nearest_edge_point(&self, p: Vector2<f64>) -> (Vector2<f64>, f64) {
        let n = self.footprint_m.len();
        let mut best = (p, f64::INFINITY);
        for i in 0..n {
            let a = Vector2::from(self.footprint_m[i]);
            let b = Vector2::from(self.footprint_m[(i + 1) % n]);
            let q = nearest_on_segment(a, b, p);
            let d = (p - q).norm();
            if d < best.1 {
                best = (q, d);
            }
        }
        best
    }

    /// Nearest surface point of this building to `p`, with signed distance (negative inside).
    pub fn nearest_surface(&self, p: Vector3<f64>) -> (Vector3<f64>, f64) {
        let pxy = p.xy();
        let (q, d_h) = self.nearest_edge_point(pxy);
        let h = self.height_m;
        if polygon_contains(&self.footprint_m, pxy) || d_h == 0.0 {
            if p.z >= h {
                return (Vector3::new(pxy.x, pxy.y, h), p.z - h);
            }
            // Inside the volume: the nearest way out is a wall or the roof.
            let to_roof = h - p.z;
            if d_h <= to_roof {
                (Vector3::new(q.x, q.y, p.z), -d_h)
            } else {
                (Vector3::new(pxy.x, pxy.y, h), -to_roof)
            }
        } else {
            let z = p.z.clamp(0.0, h);
            let nearest = Vector3::new(q.x, q.y, z);
            (nearest, (p - nearest).norm())
        }
    }

    /// Lower bound of the distance from `p` to this building, from its bounding box.
    fn bbox_distance(&self, p: Vector3<f64>) -> f64 {
        let dx = (self.bbox_min_m[0] - p.x).max(p.x - self.bbox_max_m[0]).max(0.0);
        let dy = (self.bbox_min_m[1] - p.y).max(p.y - self.bbox_max_m[1]).max(0.0);
        let dz = (p.z - self.height_m).max(0.0);
        (dx * dx + dy * dy + dz * dz).sqrt()
    }
}

impl Map {
    /// Builds the map of a validated scenario; buildings without a valid footprint are skipped
    /// (validation reports them before this is called).
    pub fn from_spec(spec: &MapSpec) -> Map {
        let buildings: Vec<Building> = spec.buildings.iter().filter_map(Building::from_spec).collect();
        let index = GridIndex::build(
            [spec.min_m[0], spec.min_m[1]],
            [spec.max_m[0], spec.max_m[1]],
            &buildings,
        );
        Map {
            min_m: spec.min_m,
            max_m: spec.max_m,
            buildings,
            index,
        }
    }

    /// Builds the map of `spec` and empties its building list, which the map then holds: a
    /// process that keeps the scenario need not keep a large town twice.
    pub fn take_from(spec: &mut MapSpec) -> Map {
        let map = Map::from_spec(spec);
        spec.buildings = Vec::new();
        map
    }

    /// Whether `p` lies inside the simulated volume.
    pub fn in_bounds(&self, p: Vector3<f64>) -> bool {
        (0..3).all(|k| p[k] >= self.min_m[k] && p[k] <= self.max_m[k])
    }

    /// The building that contains `p`, if any (its surface counts as inside).
    pub fn building_at(&self, p: Vector3<f64>) -> Option<usize> {
        let mut found = None;
        self.index.for_each_near(p.xy(), 0.0, &self.buildings, |i| {
            let b = &self.buildings[i];
            if found.is_none() && p.z >= 0.0 && p.z <= b.height_m && b.footprint_contains(p.xy()) {
                found = Some(i);
            }
        });
        found
    }

    /// Calls `visit` with the nearest surface point of every building within `radius_m` of `p`.
    ///
    /// Allocation-free, so the replanner can call it every solve.
    pub fn for_each_surface_within(
        &self,
        p: Vector3<f64>,
        radius_m: f64,
        mut visit: impl FnMut(SurfacePoint),
    ) {
        self.index.for_each_near(p.xy(), radius_m, &self.buildings, |i| {
            let b = &self.buildings[i];
            if b.bbox_distance(p) > radius_m {
                return;
            }
            let (point_m, distance_m) = b.nearest_surface(p);
            if distance_m <= radius_m {
                let on_wall = distance_m > 0.0 && point_m.z == p.z;
                visit(SurfacePoint {
                    building: i,
                    point_m,
                    distance_m,
                    corner_normals: if on_wall {
                        b.corner_normals(point_m.xy())
                    } else {
                        None
                    },
                });
            }
        });
    }

    /// Signed distance from `p` to the nearest building (negative inside), and which building;
    /// `None` when no building lies within `search_m`.
    pub fn clearance(&self, p: Vector3<f64>, search_m: f64) -> Option<SurfacePoint> {
        let mut best: Option<SurfacePoint> = None;
        self.for_each_surface_within(p, search_m, |s| {
            if best.is_none_or(|b| s.distance_m < b.distance_m) {
                best = Some(s);
            }
        });
        best
    }

    /// Smallest clearance along the segment a→b, sampled every `step_m` (and at both ends);
    /// `None` when nothing lies within `search_m` of any sample.
    pub fn segment_clearance(
        &self,
        a: Vector3<f64>,
        b: Vector3<f64>,
        step_m: f64,
        search_m: f64,
    ) -> Option<SurfacePoint> {
        let length = (b - a).norm();
        let samples = (length / step_m.max(1e-3)).ceil().max(1.0) as usize;
        let mut best: Option<SurfacePoint> = None;
        for k in 0..=samples {
            let p = a + (b - a) * (k as f64 / samples as f64);
            if let Some(s) = self.clearance(p, search_m)
                && best.is_none_or(|b| s.distance_m < b.distance_m)
            {
                best = Some(s);
            }
        }
        best
    }

    /// Height of the tallest roof (m); 0 without buildings.
    pub fn tallest_roof_m(&self) -> f64 {
        self.buildings.iter().map(|b| b.height_m).fold(0.0, f64::max)
    }

    /// The roof line (m): the lowest roof height that only towers rise above, buildings
    /// covering at most [`TOWER_AREA_SHARE`] of the built footprint area between them. An
    /// above-roofs band clears it and goes around the towers; 0 without buildings.
    pub fn roof_line_m(&self) -> f64 {
        let mut by_height: Vec<(f64, f64)> = self
            .buildings
            .iter()
            .map(|b| (b.height_m, polygon_area_m2(&b.footprint_m)))
            .collect();
        by_height.sort_by(|a, b| b.0.total_cmp(&a.0));
        let total_m2: f64 = by_height.iter().map(|b| b.1).sum();
        let mut above_m2 = 0.0;
        for (height_m, area_m2) in by_height {
            if above_m2 + area_m2 > TOWER_AREA_SHARE * total_m2 {
                return height_m;
            }
            above_m2 += area_m2;
        }
        0.0
    }
}

/// The most of a map's built footprint area that towers, the buildings above its roof line,
/// may cover between them ([`Map::roof_line_m`]).
pub const TOWER_AREA_SHARE: f64 = 0.1;

/// The area of a simple polygon (m², either winding).
pub fn polygon_area_m2(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum();
    twice.abs() / 2.0
}

impl GridIndex {
    fn build(min: [f64; 2], max: [f64; 2], buildings: &[Building]) -> GridIndex {
        let columns = (((max[0] - min[0]) / INDEX_CELL_M).ceil() as usize).max(1);
        let rows = (((max[1] - min[1]) / INDEX_CELL_M).ceil() as usize).max(1);
        // Two passes: count each cell's buildings, then place them, so each cell's ids keep
        // building order and nothing is allocated per cell.
        let covered = |b: &Building| {
            let (c0, r0) = cell_of(min, columns, rows, b.bbox_min_m);
            let (c1, r1) = cell_of(min, columns, rows, b.bbox_max_m);
            (r0..=r1).flat_map(move |r| (c0..=c1).map(move |c| r * columns + c))
        };
        let mut starts = vec![0u32; columns * rows + 1];
        for b in buildings {
            for cell in covered(b) {
                starts[cell + 1] += 1;
            }
        }
        for cell in 0..columns * rows {
            starts[cell + 1] += starts[cell];
        }
        let mut next: Vec<u32> = starts[..columns * rows].to_vec();
        let mut ids = vec![0u32; starts[columns * rows] as usize];
        for (i, b) in buildings.iter().enumerate() {
            for cell in covered(b) {
                ids[next[cell] as usize] = i as u32;
                next[cell] += 1;
            }
        }
        GridIndex {
            origin_m: min,
            columns,
            rows,
            starts,
            ids,
        }
    }

    /// The buildings whose box touches `cell` (row-major), in building order.
    // Inline: the queries that call it are generic, so they are built in the caller's crate.
    #[inline]
    fn cell(&self, cell: usize) -> &[u32] {
        &self.ids[self.starts[cell] as usize..self.starts[cell + 1] as usize]
    }

    /// Calls `visit` once for each building whose box touches a cell within `radius_m` of `p`.
    fn for_each_near(
        &self,
        p: Vector2<f64>,
        radius_m: f64,
        buildings: &[Building],
        mut visit: impl FnMut(usize),
    ) {
        let (c0, r0) = cell_of(
            self.origin_m,
            self.columns,
            self.rows,
            [p.x - radius_m, p.y - radius_m],
        );
        let (c1, r1) = cell_of(
            self.origin_m,
            self.columns,
            self.rows,
            [p.x + radius_m, p.y + radius_m],
        );
        for r in r0..=r1 {
            for c in c0..=c1 {
                for &i in self.cell(r * self.columns + c) {
                    // Report a building only from the first window cell it occupies, so that
                    // a building spanning several cells is visited once, with no scratch set.
                    let b = &buildings[i as usize];
                    let (bc, br) = cell_of(self.origin_m, self.columns, self.rows, b.bbox_min_m);
                    if c == bc.max(c0) && r == br.max(r0) {
                        visit(i as usize);
                    }
                }
            }
        }
    }
}

fn cell_of(origin: [f64; 2], columns: usize, rows: usize, p: [f64; 2]) -> (usize, usize) {
    let c = ((p[0] - origin[0]) / INDEX_CELL_M).floor();
    let r = ((p[1] - origin[1]) / INDEX_CELL_M).floor();
    let clamp = |v: f64, n: usize| {
        if v.is_nan() || v < 0.0 {
            0
        } else {
            (v as usize).min(n - 1)
        }
    };
    (clamp(c, columns), clamp(r, rows))
}

/// Signed area of a polygon: positive when counter-clockwise.
pub fn signed_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

/// Whether two segments a-b and c-d cross at a point interior to both.
pub fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient =
        |p: [f64; 2], q: [f64; 2], r: [f64; 2]| (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

fn polygon_contains(poly: &[[f64; 2]], p: Vector2<f64>) -> bool {
    // Even-odd ray casting towards +x.
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p.y) != (b[1] > p.y) {
            let x = a[0] + (p.y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

fn nearest_on_segment(a: Vector2<f64>, b: Vector2<f64>, p: Vector2<f64>) -> Vector2<f64> {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 == 0.0 {
        return a;
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    a + ab * t
}

#[cfg(test)]
mod tests;
