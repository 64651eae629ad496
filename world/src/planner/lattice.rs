//! The free-space lattice the global planner searches: nodes on whole multiples of the
//! resolution, free when the vehicle sphere inflated by the margin (and a sampling allowance)
//! clears every building, and allowed when inside the town they lie in the team's band.
//!
//! Freeness and clearance are computed lazily, once per node, and cached for the life of the
//! lattice: they depend only on the map, so all teams share one cache. The clearance is kept
//! up to a cap (beyond it the search's cost no longer changes), to 1/253 of the span above
//! the node clearance.

use config::Map;
use nalgebra::Vector3;

/// Cache state of a node that has not been tested yet.
const UNKNOWN: u8 = 0;
/// Cache state of a blocked node.
const BLOCKED: u8 = 1;
/// Cache state of a free node at the node clearance; up to 255 at the cap.
const FREE_AT_NODE_CLEARANCE: u8 = 2;
/// Clearance levels of a free node above [`FREE_AT_NODE_CLEARANCE`].
const FREE_LEVELS: f64 = (u8::MAX - FREE_AT_NODE_CLEARANCE) as f64;

/// Index of a lattice node: x, y, z counts from the lattice origin.
pub type Node = (i32, i32, i32);

/// The altitudes a team may use inside the town, and the town's horizontal extent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandRegion {
    /// South-west corner of the town including its margin (m).
    pub town_min_m: [f64; 2],
    /// North-east corner of the town including its margin (m).
    pub town_max_m: [f64; 2],
    /// Lowest altitude inside the town (m).
    pub altitude_min_m: f64,
    /// Highest altitude inside the town (m).
    pub altitude_max_m: f64,
    /// Lowest altitude anywhere (m): clear of the ground.
    pub floor_m: f64,
    /// Highest altitude anywhere (m): clear of the map's ceiling.
    pub ceiling_m: f64,
}

impl BandRegion {
    /// Whether the horizontal position lies inside the town (with its margin).
    pub fn in_town(&self, x_m: f64, y_m: f64) -> bool {
        x_m >= self.town_min_m[0]
            && x_m <= self.town_max_m[0]
            && y_m >= self.town_min_m[1]
            && y_m <= self.town_max_m[1]
    }

    /// Whether a point's altitude is allowed where it is.
    pub fn allows(&self, p: Vector3<f64>) -> bool {
        const EPS_M: f64 = 1e-9;
        if p.z < self.floor_m - EPS_M || p.z > self.ceiling_m + EPS_M {
            return false;
        }
        !self.in_town(p.x, p.y) || (p.z >= self.altitude_min_m - EPS_M && p.z <= self.altitude_max_m + EPS_M)
    }
}

/// A regular 3-D lattice over the map volume with a lazily filled freeness cache.
#[derive(Debug, Clone)]
pub struct FreeSpaceLattice {
    origin_m: [f64; 3],
    resolution_m: f64,
    dims: [i32; 3],
    /// Required clearance of a node from every building (m).
    node_clearance_m: f64,
    /// Clearance beyond which a node's clearance is not told apart (m).
    clearance_cap_m: f64,
    cache: Vec<u8>,
    tested: usize,
}

impl FreeSpaceLattice {
    /// A lattice over the map volume whose nodes must keep `node_clearance_m` from buildings,
    /// and whose clearance is known up to `clearance_cap_m`.
    ///
    /// The origin is the map's south-west-bottom corner rounded down to a whole multiple of
    /// the resolution, so nodes sit on whole multiples of it (on whole metres at 1 m).
    pub fn new(
        map: &Map,
        resolution_m: f64,
        node_clearance_m: f64,
        clearance_cap_m: f64,
    ) -> FreeSpaceLattice {
        let origin_m = [
            (map.min_m[0] / resolution_m).floor() * resolution_m,
            (map.min_m[1] / resolution_m).floor() * resolution_m,
            (map.min_m[2] / resolution_m).floor() * resolution_m,
        ];
        let dims = [0, 1, 2].map(|k| ((map.max_m[k] - origin_m[k]) / resolution_m).floor() as i32 + 1);
        let count = dims.iter().map(|&d| d.max(0) as usize).product();
        FreeSpaceLattice {
            origin_m,
            resolution_m,
            dims,
            node_clearance_m,
            clearance_cap_m: clearance_cap_m.max(node_clearance_m),
            cache: vec![UNKNOWN; count],
            tested: 0,
        }
    }

    /// Distance between neighbouring nodes along an axis (m).
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// Number of nodes whose freeness has been computed so far.
    pub fn tested_nodes(&self) -> usize {
        self.tested
    }

    /// Position of a node (m).
    pub fn position(&self, n: Node) -> Vector3<f64> {
        Vector3::new(
            self.origin_m[0] + n.0 as f64 * self.resolution_m,
            self.origin_m[1] + n.1 as f64 * self.resolution_m,
            self.origin_m[2] + n.2 as f64 * self.resolution_m,
        )
    }

    /// The node nearest to a position, clamped into the lattice.
    pub fn nearest_node(&self, p: Vector3<f64>) -> Node {
        let k = |axis: usize| {
            let v = ((p[axis] - self.origin_m[axis]) / self.resolution_m).round();
            (v.max(0.0) as i32).min(self.dims[axis] - 1)
        };
        (k(0), k(1), k(2))
    }

    fn index(&self, n: Node) -> Option<usize> {
        let inside = |v: i32, d: i32| v >= 0 && v < d;
        if !(inside(n.0, self.dims[0]) && inside(n.1, self.dims[1]) && inside(n.2, self.dims[2])) {
            return None;
        }
        Some((n.2 as usize * self.dims[1] as usize + n.1 as usize) * self.dims[0] as usize + n.0 as usize)
    }

    /// Whether the node exists and its inflated sphere clears every building (cached).
    pub fn is_free(&mut self, map: &Map, n: Node) -> bool {
        self.level(map, n) >= FREE_AT_NODE_CLEARANCE
    }

    /// The clearance of a free node from every building, up to the cap (m); `None` when the
    /// node is blocked or outside the lattice.
    pub fn clearance_m(&mut self, map: &Map, n: Node) -> Option<f64> {
        let level = self.level(map, n);
        (level >= FREE_AT_NODE_CLEARANCE).then(|| {
            let span = self.clearance_cap_m - self.node_clearance_m;
            self.node_clearance_m + span * f64::from(level - FREE_AT_NODE_CLEARANCE) / FREE_LEVELS
        })
    }

    /// The node's cache state, computed on first use; [`BLOCKED`] outside the lattice.
    fn level(&mut self, map: &Map, n: Node) -> u8 {
        let Some(i) = self.index(n) else {
            return BLOCKED;
        };
        if self.cache[i] != UNKNOWN {
            return self.cache[i];
        }
        let p = self.position(n);
        let cap = self.clearance_cap_m;
        let distance = map.clearance(p, cap).map_or(cap, |s| s.distance_m.min(cap));
        let span = cap - self.node_clearance_m;
        self.cache[i] = if distance < self.node_clearance_m {
            BLOCKED
        } else if span <= 0.0 {
            FREE_AT_NODE_CLEARANCE
        } else {
            let above = ((distance - self.node_clearance_m) / span * FREE_LEVELS).round();
            FREE_AT_NODE_CLEARANCE + above as u8
        };
        self.tested += 1;
        self.cache[i]
    }

    /// Whether the node is free and its altitude allowed by the band where it lies.
    pub fn is_open(&mut self, map: &Map, band: &BandRegion, n: Node) -> bool {
        band.allows(self.position(n)) && self.is_free(map, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use config::scenario::{BuildingSpec, MapSpec};

    #[test]
    fn lattice_nodes_sit_on_whole_metres_and_alley_centre_is_free() {
        let wall = |x0: f64, x1: f64| BuildingSpec {
            name: "w".into(),
            height_m: 8.0,
            footprint_m: Some(vec![[x0, 0.0], [x1, 0.0], [x1, 10.0], [x0, 10.0]]),
            center_m: None,
            size_m: None,
        };
        let map = Map::from_spec(&MapSpec {
            min_m: [-20.5, -20.0, 0.0],
            max_m: [40.0, 40.0, 20.0],
            buildings: vec![wall(0.0, 8.5), wall(13.5, 20.0)],
        });
        let mut lattice = FreeSpaceLattice::new(&map, 1.0, 1.7, 6.0);
        let n = lattice.nearest_node(Vector3::new(11.0, 5.0, 4.0));
        assert_eq!(lattice.position(n), Vector3::new(11.0, 5.0, 4.0));
        assert!(lattice.is_free(&map, n));
        let centre = lattice.clearance_m(&map, n).expect("the centre is free");
        assert!(
            (centre - 2.5).abs() < 0.02,
            "the centre line is 2.5 m from both walls: {centre}"
        );
        let open = lattice
            .clearance_m(&map, (n.0, n.1 - 15, n.2))
            .expect("open ground is free");
        assert_eq!(open, 6.0, "clearance is kept up to the cap");
        assert!(
            !lattice.is_free(&map, (n.0 - 1, n.1, n.2)),
            "1.5 m from the wall is too close"
        );
        assert!(!lattice.is_free(&map, (-1, 0, 0)));
        assert_eq!(lattice.tested_nodes(), 3);
    }
}
