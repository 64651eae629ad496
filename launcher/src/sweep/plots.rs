//! The sweep's pictures: each figure against the broadcast period (log-2 axis), one line
//! per level, mean over the seeds with ± one sample standard deviation as error bars.

use std::path::{Path, PathBuf};

use crate::chart::{LineChart, ReferenceLine, Series, XScale};

use super::grid::Grid;
use super::stats::{COLLISIONS, Figure, Group, spread};
use super::{SweepError, write_atomic};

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

/// Smallest top of the y axis of a count plot, so a plot of zeros reads as zeros.
const MIN_COUNT_AXIS: f64 = 1.0;

/// One picture: file name, title, y label, the figure and whether y starts at zero.
struct PlotSpec {
    file: &'static str,
    title: &'static str,
    y_label: &'static str,
    figure: Figure,
    y_from_zero: bool,
}

const PLOTS: [PlotSpec; 5] = [
    PlotSpec {
        file: "plot_min_separation.svg",
        title: "Smallest separation between two vehicles",
        y_label: "min separation (m)",
        figure: Figure::Key("/min_separation_m"),
        y_from_zero: true,
    },
    PlotSpec {
        file: "plot_conflicts.svg",
        title: "Conflicts (pairs closer than σ_min)",
        y_label: "conflicts",
        figure: Figure::Key("/conflicts"),
        y_from_zero: true,
    },
    PlotSpec {
        file: "plot_collisions.svg",
        title: "Collisions (vehicle–vehicle + vehicle–building)",
        y_label: "collisions",
        figure: COLLISIONS,
        y_from_zero: true,
    },
    PlotSpec {
        file: "plot_mission_time.svg",
        title: "Mission time (all live vehicles arrived, or the time limit)",
        y_label: "mission time (s)",
        figure: Figure::Key("/mission_time_s"),
        y_from_zero: true,
    },
    PlotSpec {
        file: "plot_tracking_error.svg",
        title: "Mean distance from the reference path",
        y_label: "tracking error mean (m)",
        figure: Figure::Key("/tracking_error_mean_m"),
        y_from_zero: true,
    },
];

/// The reference lines of the separation and mission-time plots, from the scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct References {
    /// σ_min of the replanner (m).
    pub sigma_min_m: f64,
    /// Collision distance, twice the vehicle radius (m).
    pub collision_m: f64,
    /// The mission's time limit (s).
    pub time_limit_s: f64,
}

impl References {
    /// The references of `scenario`.
    pub fn of(scenario: &config::Scenario) -> References {
        References {
            sigma_min_m: scenario.replanner.sigma_min_m,
            collision_m: 2.0 * scenario.vehicles.radius_m,
            time_limit_s: scenario.mission.time_limit_s,
        }
    }
}

/// Draws one chart per figure into `dir`; returns the files written.
pub fn write_plots(
    dir: &Path,
    grid: &Grid,
    groups: &[Group<'_>],
    refs: References,
) -> Result<Vec<PathBuf>, SweepError> {
    let mut written = Vec::with_capacity(PLOTS.len());
    for spec in &PLOTS {
        let svg = chart(spec, grid, groups, refs).render();
        let path = dir.join(spec.file);
        write_atomic(&path, svg.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

fn chart(spec: &PlotSpec, grid: &Grid, groups: &[Group<'_>], refs: References) -> LineChart {
    let seeds = grid.seeds;
    let title = if seeds > 1 {
        format!("{} — mean of {seeds} seeds ± 1 std", spec.title)
    } else {
        format!("{} — seed 1", spec.title)
    };
    let mut c = LineChart::new(&title, "broadcast period (ms, log scale)", spec.y_label);
    c.x_scale = XScale::Log2;
    c.x_ticks = Some(grid.broadcast_values());
    c.y_from_zero = spec.y_from_zero;
    let levels = grid.level_count();
    let header = grid.level_axes();
    if !header.is_empty() {
        // A text-only legend row naming the axes, so each line's label is just its values.
        let mut names = Series::line(&header, "none", Vec::new());
        names.stroke_width = 0.0;
        c.series.push(names);
    }
    for level in 0..levels {
        let step = DODGE_DOUBLINGS.min(DODGE_SPAN_DOUBLINGS / (levels.max(2) - 1) as f64);
        let offset = 2f64.powf((level as f64 - (levels as f64 - 1.0) / 2.0) * step);
        let (mut points, mut bars) = (Vec::new(), Vec::new());
        for g in groups.iter().filter(|g| g.level == level) {
            if let Some(s) = spread(g, spec.figure) {
                points.push((g.broadcast_ms * offset, s.mean));
                bars.push(s.std);
            }
        }
        let label = grid.level_values(level);
        let label = if label.is_empty() {
            "scenario's radio".to_string()
        } else {
            label
        };
        let mut series = Series::line(&label, COLOURS[level % COLOURS.len()], points);
        series.error_bars = bars;
        series.markers = true;
        series.stroke_width = 2.0;
        c.series.push(series);
    }
    c.series.push(frame_series(grid, &c.series, spec.y_from_zero));
    match spec.file {
        "plot_min_separation.svg" => {
            c.references.push(ReferenceLine {
                label: format!("σ_min = {:.1} m (conflict)", refs.sigma_min_m),
                y: refs.sigma_min_m,
                colour: "#e69f00".into(),
            });
            c.references.push(ReferenceLine {
                label: format!("2 × radius = {:.1} m (collision)", refs.collision_m),
                y: refs.collision_m,
                colour: "#b2182b".into(),
            });
        }
        "plot_mission_time.svg" => c.references.push(ReferenceLine {
            label: format!("time limit {:.0} s", refs.time_limit_s),
            y: refs.time_limit_s,
            colour: "#b2182b".into(),
        }),
        _ => {}
    }
    c
}

/// An invisible series (no line, no marker, no label) that widens the axes: a margin
/// around the broadcast periods so the end markers are not cut, and a y range from 0 up to at
/// least [`MIN_COUNT_AXIS`] (an all-zero count plot would otherwise span −0.5..0.5).
fn frame_series(grid: &Grid, series: &[Series], from_zero: bool) -> Series {
    let xs = grid.broadcast_values();
    let (x_lo, x_hi) = xs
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
    let (y_lo, y_hi) = if from_zero {
        (0.0, y_hi.max(MIN_COUNT_AXIS))
    } else {
        (y_lo, y_hi)
    };
    let margin = 2f64.powf(X_MARGIN_DOUBLINGS);
    let mut frame = Series::line("", "none", vec![(x_lo / margin, y_lo), (x_hi * margin, y_hi)]);
    frame.stroke_width = 0.0;
    frame
}
