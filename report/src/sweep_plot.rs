//! A sweep's picture: one figure against the broadcast period (log-2 axis), one line per
//! level, the mean over the seeds with ± one sample standard deviation as error bars.

use crate::chart::{LineChart, ReferenceLine, Series, XScale};

/// Line colours, one per level, cycled (Tableau 10).
const COLOURS: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
    "#17becf",
];

/// Horizontal offset between the levels' points, in doublings, so error bars do not overlap.
const DODGE_DOUBLINGS: f64 = 0.04;

/// Largest spread of one broadcast period's points over all levels, in doublings.
const DODGE_SPAN_DOUBLINGS: f64 = 0.2;

/// Room left of the first and right of the last broadcast period, in doublings.
const X_MARGIN_DOUBLINGS: f64 = 0.25;

/// Smallest top of the y axis of a plot from zero, so a plot of zeros reads as zeros.
const MIN_COUNT_AXIS: f64 = 1.0;

/// One point of a level's line: the figure's mean and spread over the seeds at one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpreadPoint {
    /// Broadcast period (ms).
    pub broadcast_ms: f64,
    /// Mean over the seeds.
    pub mean: f64,
    /// Sample standard deviation over the seeds (0 for one seed).
    pub std: f64,
}

/// One level of the sweep (a combination of the other axes' values) and its points.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// The level's values as the legend shows them (empty: the scenario's radio).
    pub label: String,
    /// Its points, in broadcast-period order.
    pub points: Vec<SpreadPoint>,
}

/// Everything one sweep picture shows.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlot {
    /// What the figure is (the title says how many seeds).
    pub title: String,
    /// The y axis' label.
    pub y_label: String,
    /// Whether the y axis starts at zero.
    pub y_from_zero: bool,
    /// Seeds per point.
    pub seeds: u64,
    /// The broadcast periods of the grid (ms): the x ticks.
    pub broadcast_ms: Vec<f64>,
    /// The names of the axes the levels vary (a text-only legend row; empty for none).
    pub level_axes: String,
    /// The lines.
    pub levels: Vec<Level>,
    /// Horizontal reference lines (σ_min, the collision distance, the time limit).
    pub references: Vec<ReferenceLine>,
}

impl SweepPlot {
    /// The chart of this plot.
    pub fn chart(&self) -> LineChart {
        let title = if self.seeds > 1 {
            format!("{} — mean of {} seeds ± 1 std", self.title, self.seeds)
        } else {
            format!("{} — seed 1", self.title)
        };
        let mut c = LineChart::new(&title, "broadcast period (ms, log scale)", &self.y_label);
        c.x_scale = XScale::Log2;
        c.x_ticks = Some(self.broadcast_ms.clone());
        c.y_from_zero = self.y_from_zero;
        if !self.level_axes.is_empty() {
            // A text-only legend row naming the axes, so each line's label is just its values.
            let mut names = Series::line(&self.level_axes, "none", Vec::new());
            names.stroke_width = 0.0;
            c.series.push(names);
        }
        let levels = self.levels.len();
        for (k, level) in self.levels.iter().enumerate() {
            let step = DODGE_DOUBLINGS.min(DODGE_SPAN_DOUBLINGS / (levels.max(2) - 1) as f64);
            let offset = 2f64.powf((k as f64 - (levels as f64 - 1.0) / 2.0) * step);
            let points = level
                .points
                .iter()
                .map(|p| (p.broadcast_ms * offset, p.mean))
                .collect();
            let label = if level.label.is_empty() {
                "scenario's radio"
            } else {
                &level.label
            };
            let mut series = Series::line(label, COLOURS[k % COLOURS.len()], points);
            series.error_bars = level.points.iter().map(|p| p.std).collect();
            series.markers = true;
            series.stroke_width = 2.0;
            c.series.push(series);
        }
        c.series.push(self.frame_series(&c.series));
        c.references.extend(self.references.iter().cloned());
        c
    }

    /// The plot as an SVG document.
    pub fn render(&self) -> String {
        self.chart().render()
    }

    /// An invisible series (no line, no marker, no label) that widens the axes: a margin
    /// around the broadcast periods so the end markers are not cut, and a y range from 0 up to
    /// at least [`MIN_COUNT_AXIS`] (an all-zero count plot would otherwise span −0.5..0.5).
    fn frame_series(&self, series: &[Series]) -> Series {
        let (x_lo, x_hi) = self
            .broadcast_ms
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        let ys = series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
        let (y_lo, y_hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        });
        let (y_lo, y_hi) = if y_lo.is_finite() {
            (y_lo, y_hi)
        } else {
            (0.0, 0.0)
        };
        let (y_lo, y_hi) = if self.y_from_zero {
            (0.0, y_hi.max(MIN_COUNT_AXIS))
        } else {
            (y_lo, y_hi)
        };
        let margin = 2f64.powf(X_MARGIN_DOUBLINGS);
        let mut frame = Series::line("", "none", vec![(x_lo / margin, y_lo), (x_hi * margin, y_hi)]);
        frame.stroke_width = 0.0;
        frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plot_of_zeros_spans_zero_to_one_and_names_its_seeds() {
        let plot = SweepPlot {
            title: "Collisions".into(),
            y_label: "collisions".into(),
            y_from_zero: true,
            seeds: 3,
            broadcast_ms: vec![40.0, 160.0],
            level_axes: String::new(),
            levels: vec![Level {
                label: String::new(),
                points: vec![
                    SpreadPoint {
                        broadcast_ms: 40.0,
                        mean: 0.0,
                        std: 0.0,
                    },
                    SpreadPoint {
                        broadcast_ms: 160.0,
                        mean: 0.0,
                        std: 0.0,
                    },
                ],
            }],
            references: Vec::new(),
        };
        let chart = plot.chart();
        let frame = chart.series.last().expect("frame series");
        assert_eq!((frame.points[0].1, frame.points[1].1), (0.0, MIN_COUNT_AXIS));
        let svg = plot.render();
        assert!(svg.contains("mean of 3 seeds"), "{svg}");
        assert!(svg.contains("scenario&apos;s radio") || svg.contains("scenario's radio"));
    }
}
