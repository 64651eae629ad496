//! Figures of finished runs gathered per (level, broadcast period) over the seeds.

use serde_json::Value;

use super::grid::{Cell, Grid};
use super::runner::RunRecord;

/// The complete summaries of one (level, broadcast period), one per finished seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Group<'a> {
    /// Level index (see [`Grid::level`]).
    pub level: usize,
    /// Broadcast period (ms).
    pub broadcast_ms: f64,
    /// Seeds in the grid for this group.
    pub seeds_planned: usize,
    /// The complete summaries, in seed order.
    pub summaries: Vec<&'a Value>,
}

/// Every (level, broadcast period) of the grid, broadcast period outer, level inner, in the
/// order given on the command line.
pub fn groups<'a>(grid: &Grid, cells: &[Cell], records: &'a [RunRecord]) -> Vec<Group<'a>> {
    let levels = grid.level_count();
    let mut out: Vec<Group<'a>> = grid
        .broadcast_values()
        .into_iter()
        .flat_map(|b| {
            (0..levels).map(move |level| Group {
                level,
                broadcast_ms: b,
                seeds_planned: 0,
                summaries: Vec::new(),
            })
        })
        .collect();
    for (cell, record) in cells.iter().zip(records) {
        let g = &mut out[cell.values[0] * levels + grid.level(cell)];
        g.seeds_planned += 1;
        if let Some(s) = &record.summary {
            g.summaries.push(s);
        }
    }
    out
}

/// A figure of a summary: a JSON pointer's number, or the sum of several.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figure {
    /// One key (`/min_separation_m`).
    Key(&'static str),
    /// The sum of two keys (`vehicle_collisions` + `building_collisions`).
    Sum(&'static str, &'static str),
}

impl Figure {
    /// The figure's value in `summary`, if it has one.
    pub fn of(self, summary: &Value) -> Option<f64> {
        let get = |p: &str| summary.pointer(p).and_then(Value::as_f64);
        match self {
            Figure::Key(p) => get(p),
            Figure::Sum(a, b) => Some(get(a)? + get(b)?),
        }
    }
}

/// Vehicle–vehicle plus vehicle–building collisions.
pub const COLLISIONS: Figure = Figure::Sum("/vehicle_collisions", "/building_collisions");

/// Mean, sample standard deviation (0 for one value), smallest and largest of `values`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1), 0 for a single value.
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Sum of the values.
    pub total: f64,
}

/// The spread of `figure` over the group's seeds, `None` when no seed has it.
pub fn spread(group: &Group<'_>, figure: Figure) -> Option<Spread> {
    let values: Vec<f64> = group.summaries.iter().filter_map(|s| figure.of(s)).collect();
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let total: f64 = values.iter().sum();
    let mean = total / n;
    let std = if values.len() > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Some(Spread {
        mean,
        std,
        min: values.iter().copied().fold(f64::INFINITY, f64::min),
        max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_gives_sample_std_and_extremes() {
        let a =
            serde_json::json!({"min_separation_m": 2.0, "vehicle_collisions": 1, "building_collisions": 2});
        let b =
            serde_json::json!({"min_separation_m": 4.0, "vehicle_collisions": 0, "building_collisions": 0});
        let g = Group {
            level: 0,
            broadcast_ms: 40.0,
            seeds_planned: 2,
            summaries: vec![&a, &b],
        };
        let s = spread(&g, Figure::Key("/min_separation_m")).expect("spread");
        assert_eq!((s.mean, s.min, s.max), (3.0, 2.0, 4.0));
        assert!((s.std - 2f64.sqrt()).abs() < 1e-12);
        let c = spread(&g, COLLISIONS).expect("collisions");
        assert_eq!((c.total, c.max), (3.0, 3.0));
    }
}
