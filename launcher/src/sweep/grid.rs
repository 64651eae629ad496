//! The sweep's grid: every combination of the swept values with the seeds, in a fixed
//! order, each with a stable key.

use super::SweepError;
use super::axes::{AXES, Axis, AxisSpec, BROADCAST, bad, parse_axis};

/// One run of the sweep: an index into every axis' values, and a seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Cell {
    /// `values[k]` indexes `grid.axes[k].values`.
    pub values: Vec<usize>,
    /// Seed of the run (1..=seeds).
    pub seed: u64,
}

/// The axes and the seed count; its cells are the cartesian product, seed fastest.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The axes given, in [`AXES`] order; the first is always the broadcast period.
    pub axes: Vec<Axis>,
    /// Seeds 1..=seeds per combination.
    pub seeds: u64,
}

impl Grid {
    /// A grid from the raw values of each flag (`None`: not swept); the broadcast period is
    /// required, `seeds` must be at least 1.
    pub fn from_raw(raw: &[(&'static AxisSpec, Option<&[String]>)], seeds: u64) -> Result<Grid, SweepError> {
        if seeds == 0 {
            return Err(bad("seeds", "must be at least 1".into()));
        }
        let mut axes = Vec::with_capacity(AXES.len());
        for spec in &AXES {
            let given = raw.iter().find(|(s, _)| *s == spec).and_then(|(_, v)| *v);
            match given {
                Some(values) => axes.push(parse_axis(spec, values)?),
                None if *spec == BROADCAST => {
                    return Err(bad(spec.flag, "is required (e.g. 20,40,80,160)".into()));
                }
                None => {}
            }
        }
        Ok(Grid { axes, seeds })
    }

    /// Every run, in grid order: the first axis slowest, the seed fastest.
    pub fn cells(&self) -> Vec<Cell> {
        let lens: Vec<usize> = self.axes.iter().map(|a| a.values.len()).collect();
        let combinations: usize = lens.iter().product();
        let mut cells = Vec::with_capacity(combinations * self.seeds as usize);
        for mut n in 0..combinations {
            let mut values = vec![0; lens.len()];
            for k in (0..lens.len()).rev() {
                values[k] = n % lens[k];
                n /= lens[k];
            }
            for seed in 1..=self.seeds {
                cells.push(Cell {
                    values: values.clone(),
                    seed,
                });
            }
        }
        cells
    }

    /// The run's directory name: every swept value and the seed (`b40-l20-p0.1-cv-s1`).
    pub fn key(&self, cell: &Cell) -> String {
        let mut parts: Vec<String> = self
            .axes
            .iter()
            .zip(&cell.values)
            .map(|(a, &v)| format!("{}{}", a.spec.key_prefix, a.values[v].text))
            .collect();
        parts.push(format!("s{}", cell.seed));
        parts.join("-")
    }

    /// The swept flags of the run, as `swarm run` arguments (`--broadcast-ms 40 … --seed 1`).
    pub fn run_args(&self, cell: &Cell) -> Vec<String> {
        let mut args = Vec::with_capacity(2 * self.axes.len() + 2);
        for (a, &v) in self.axes.iter().zip(&cell.values) {
            args.push(format!("--{}", a.spec.flag));
            args.push(a.values[v].text.clone());
        }
        args.push("--seed".into());
        args.push(cell.seed.to_string());
        args
    }

    /// The cell's broadcast period (ms).
    pub fn broadcast_ms(&self, cell: &Cell) -> f64 {
        self.axes[0].values[cell.values[0]].number.unwrap_or(f64::NAN)
    }

    /// Number of levels: combinations of every axis but the broadcast period.
    pub fn level_count(&self) -> usize {
        self.axes[1..].iter().map(|a| a.values.len()).product()
    }

    /// Index of the cell's level (its values on every axis but the broadcast period).
    pub fn level(&self, cell: &Cell) -> usize {
        self.axes[1..]
            .iter()
            .zip(&cell.values[1..])
            .fold(0, |acc, (a, &v)| acc * a.values.len() + v)
    }

    /// Text of a level with the axes named (`latency 20 ms · loss 0.1`), or "" when only
    /// the broadcast period is swept.
    pub fn level_label(&self, level: usize) -> String {
        self.level_text(level, true)
    }

    /// Text of a level, values only (`20 ms · 0.1`), for a legend under [`Grid::level_axes`].
    pub fn level_values(&self, level: usize) -> String {
        self.level_text(level, false)
    }

    /// Names of the level axes (`latency · loss`), "" when only the broadcast period is swept.
    pub fn level_axes(&self) -> String {
        let names: Vec<&str> = self.axes[1..].iter().map(|a| a.spec.label).collect();
        names.join(" · ")
    }

    fn level_text(&self, level: usize, named: bool) -> String {
        let mut rest = level;
        let mut parts = Vec::with_capacity(self.axes.len());
        for a in self.axes[1..].iter().rev() {
            let v = &a.values[rest % a.values.len()];
            rest /= a.values.len();
            parts.push(if named {
                format!("{} {}{}", a.spec.label, v.text, a.spec.unit)
            } else {
                format!("{}{}", v.text, a.spec.unit)
            });
        }
        parts.reverse();
        parts.join(" · ")
    }

    /// The broadcast periods in the order given.
    pub fn broadcast_values(&self) -> Vec<f64> {
        self.axes[0]
            .values
            .iter()
            .map(|v| v.number.unwrap_or(f64::NAN))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    fn grid(b: &[&str], l: Option<&[&str]>, p: Option<&[&str]>, seeds: u64) -> Result<Grid, SweepError> {
        let (b, l, p) = (strings(b), l.map(strings), p.map(strings));
        Grid::from_raw(
            &[
                (&AXES[0], Some(&b)),
                (&AXES[1], l.as_deref()),
                (&AXES[3], p.as_deref()),
            ],
            seeds,
        )
    }

    #[test]
    fn grid_expands_first_axis_slowest_and_seed_fastest_with_stable_keys() {
        let g = grid(&["20", "40"], Some(&["0", "60"]), Some(&["0.10"]), 2).expect("grid");
        let keys: Vec<String> = g.cells().iter().map(|c| g.key(c)).collect();
        assert_eq!(
            keys,
            [
                "b20-l0-p0.1-s1",
                "b20-l0-p0.1-s2",
                "b20-l60-p0.1-s1",
                "b20-l60-p0.1-s2",
                "b40-l0-p0.1-s1",
                "b40-l0-p0.1-s2",
                "b40-l60-p0.1-s1",
                "b40-l60-p0.1-s2",
            ]
        );
        let cells = g.cells();
        assert_eq!(
            g.run_args(&cells[3]),
            [
                "--broadcast-ms",
                "20",
                "--latency-ms",
                "60",
                "--loss",
                "0.1",
                "--seed",
                "2"
            ]
        );
        assert_eq!(g.level_count(), 2);
        assert_eq!(g.level(&cells[3]), 1);
        assert_eq!(g.level_label(1), "latency 60 ms · loss 0.1");
        assert_eq!(g.level_values(1), "60 ms · 0.1");
        assert_eq!(g.level_axes(), "latency · loss");
        assert_eq!(g.broadcast_ms(&cells[5]), 40.0);
    }

    #[test]
    fn axes_follow_the_fixed_order_whatever_order_the_flags_come_in() {
        let (b, r, x) = (strings(&["40"]), strings(&["30"]), strings(&["kalman", "cv"]));
        let g = Grid::from_raw(
            &[(&AXES[6], Some(&x)), (&AXES[5], Some(&r)), (&AXES[0], Some(&b))],
            1,
        )
        .expect("grid");
        let keys: Vec<String> = g.cells().iter().map(|c| g.key(c)).collect();
        assert_eq!(keys, ["b40-r30-kalman-s1", "b40-r30-cv-s1"]);
    }

    #[test]
    fn bad_lists_are_refused_with_the_flag_named() {
        let message = |r: Result<Grid, SweepError>| r.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(message(grid(&["20", "x"], None, None, 1)).contains("--broadcast-ms: 'x' is not"));
        assert!(message(grid(&["40", "040"], None, None, 1)).contains("given twice"));
        assert!(message(grid(&["0"], None, None, 1)).contains("greater than zero"));
        assert!(message(grid(&["20", ""], None, None, 1)).contains("empty value"));
        assert!(message(grid(&["20"], None, Some(&["1.5"]), 1)).contains("between 0 and 1"));
        assert!(message(grid(&["20"], None, Some(&["0.1", "0.10"]), 1)).contains("twice"));
        assert!(message(grid(&["20"], Some(&["-20"]), None, 1)).contains("--latency-ms"));
        assert!(message(grid(&["20"], None, None, 0)).contains("--seeds"));
        assert!(message(grid(&[], None, None, 1)).contains("at least one value"));
        let burst = parse_axis(&AXES[4], &strings(&["0.5"]));
        assert!(burst.is_err());
        assert!(parse_axis(&AXES[6], &strings(&["linear"])).is_err());
    }
}
