//! The graph search: A* over the free-space lattice, 18-connected (axis and face-diagonal
//! moves), with a budget on expanded nodes.
//!
//! A move costs its flight time at the reference's speed limit for the clearance of its two
//! nodes (`SpeedLimits::for_clearance`), in metres at cruise speed: a street's middle, where
//! the reference may fly at cruise speed, is cheaper than its kerb, where it must slow down.
//! Every move costs at least its length, so the octile distance stays a consistent heuristic.
//!
//! Why 18 and not 26 neighbours: with nodes `r` clear of every building, a straight move of
//! length `L` between two nodes keeps at least `sqrt(r² − L²/4)` all along (the distance to a
//! convex piece of building is convex along a line). With `r` = radius + margin + 0.2 m and
//! moves of at most √2 m, every edge keeps radius + margin; a cube diagonal (√3 m) would not.

use config::Map;
use nalgebra::Vector3;
use pathfinding::directed::astar::astar;

use super::lattice::{BandRegion, FreeSpaceLattice, Node};
use super::timing::SpeedLimits;

/// Cost of an axis move (mm).
const AXIS_COST: u32 = 1000;
/// Cost of a face-diagonal move (mm), √2 rounded down so the heuristic stays consistent.
const DIAGONAL_COST: u32 = 1414;

/// The 18 moves: every offset in {-1, 0, 1}³ except zero and the cube diagonals.
const MOVES: [(i32, i32, i32); 18] = moves();

const fn moves() -> [(i32, i32, i32); 18] {
    let mut out = [(0, 0, 0); 18];
    let mut k = 0;
    let mut dz = -1;
    while dz <= 1 {
        let mut dy = -1;
        while dy <= 1 {
            let mut dx = -1;
            while dx <= 1 {
                let nonzero = (dx != 0) as i32 + (dy != 0) as i32 + (dz != 0) as i32;
                if nonzero == 1 || nonzero == 2 {
                    out[k] = (dx, dy, dz);
                    k += 1;
                }
                dx += 1;
            }
            dy += 1;
        }
        dz += 1;
    }
    out
}

/// Why a search found no path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchFailure {
    /// Every node reachable from the start was expanded: the goal is cut off.
    Exhausted {
        /// Nodes expanded.
        expanded: usize,
    },
    /// The budget ran out before the goal was reached.
    Budget {
        /// Nodes expanded (the budget).
        expanded: usize,
    },
}

/// Nodes of the fastest lattice path from `from` to `to` and the number of nodes expanded.
pub fn lattice_path(
    lattice: &mut FreeSpaceLattice,
    map: &Map,
    band: &BandRegion,
    (from, to): (Node, Node),
    limits: &SpeedLimits,
    budget_nodes: usize,
) -> Result<(Vec<Node>, usize), SearchFailure> {
    let mut expanded = 0usize;
    let result = astar(
        &from,
        |&n| {
            expanded += 1;
            let mut next = Vec::with_capacity(MOVES.len());
            if expanded > budget_nodes {
                return next;
            }
            let slowdown_here = lattice.clearance_m(map, n).map_or(1.0, |c| limits.slowdown(c));
            for &(dx, dy, dz) in &MOVES {
                let m = (n.0 + dx, n.1 + dy, n.2 + dz);
                if !band.allows(lattice.position(m)) {
                    continue;
                }
                if let Some(c) = lattice.clearance_m(map, m) {
                    let diagonal = (dx != 0) as u8 + (dy != 0) as u8 + (dz != 0) as u8 == 2;
                    let length = if diagonal { DIAGONAL_COST } else { AXIS_COST };
                    let slowdown = (slowdown_here + limits.slowdown(c)) / 2.0;
                    next.push((m, (f64::from(length) * slowdown).ceil() as u32));
                }
            }
            next
        },
        |&n| octile_cost(n, to),
        |&n| n == to,
    );
    match result {
        Some((nodes, _cost)) => Ok((nodes, expanded)),
        None if expanded > budget_nodes => Err(SearchFailure::Budget {
            expanded: budget_nodes,
        }),
        None => Err(SearchFailure::Exhausted { expanded }),
    }
}

/// Cheapest cost from `a` to `b` on an empty 18-connected lattice: admissible and consistent.
fn octile_cost(a: Node, b: Node) -> u32 {
    let mut d = [
        (a.0 - b.0).unsigned_abs(),
        (a.1 - b.1).unsigned_abs(),
        (a.2 - b.2).unsigned_abs(),
    ];
    d.sort_unstable_by(|x, y| y.cmp(x));
    let (d1, d2, d3) = (d[0], d[1], d[2]);
    if d1 >= d2 + d3 {
        DIAGONAL_COST * (d2 + d3) + AXIS_COST * (d1 - d2 - d3)
    } else {
        let total = d1 + d2 + d3;
        DIAGONAL_COST * (total / 2) + AXIS_COST * (total % 2)
    }
}

/// Open nodes near `p`, nearest first (ties by node order), within `reach` nodes per axis.
pub fn open_nodes_near(
    lattice: &mut FreeSpaceLattice,
    map: &Map,
    band: &BandRegion,
    p: Vector3<f64>,
    reach: i32,
) -> Vec<Node> {
    let c = lattice.nearest_node(p);
    let mut found: Vec<(f64, Node)> = Vec::new();
    for dz in -reach..=reach {
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                let n = (c.0 + dx, c.1 + dy, c.2 + dz);
                if lattice.is_open(map, band, n) {
                    found.push(((lattice.position(n) - p).norm(), n));
                }
            }
        }
    }
    found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    found.into_iter().map(|(_, n)| n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_are_the_eighteen_axis_and_face_diagonal_steps() {
        assert_eq!(MOVES.len(), 18);
        assert!(MOVES.iter().all(|m| m.0 * m.1 * m.2 == 0 && *m != (0, 0, 0)));
    }

    #[test]
    fn octile_cost_matches_straight_and_diagonal_runs() {
        assert_eq!(octile_cost((0, 0, 0), (5, 0, 0)), 5000);
        assert_eq!(octile_cost((0, 0, 0), (3, 3, 0)), 3 * 1414);
        assert_eq!(octile_cost((0, 0, 0), (2, 2, 2)), 3 * 1414);
        assert_eq!(octile_cost((0, 0, 0), (10, 2, 1)), 3 * 1414 + 7000);
    }
}
