//! The sweep's pictures: each figure of the finished runs gathered per level and broadcast
//! period, drawn by [`report::sweep_plot`].

use std::path::{Path, PathBuf};

use report::chart::ReferenceLine;
use report::sweep_plot::{Level, SpreadPoint, SweepPlot};

use super::grid::Grid;
use super::stats::{COLLISIONS, Figure, Group, spread};
use super::{SweepError, write_atomic};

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
        let svg = plot(spec, grid, groups, refs).render();
        let path = dir.join(spec.file);
        write_atomic(&path, svg.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

/// What one picture shows: the figure's spread per level and broadcast period, and its
/// reference lines.
fn plot(spec: &PlotSpec, grid: &Grid, groups: &[Group<'_>], refs: References) -> SweepPlot {
    let levels = (0..grid.level_count())
        .map(|level| Level {
            label: grid.level_values(level),
            points: groups
                .iter()
                .filter(|g| g.level == level)
                .filter_map(|g| {
                    spread(g, spec.figure).map(|s| SpreadPoint {
                        broadcast_ms: g.broadcast_ms,
                        mean: s.mean,
                        std: s.std,
                    })
                })
                .collect(),
        })
        .collect();
    let references = match spec.file {
        "plot_min_separation.svg" => vec![
            ReferenceLine {
                label: format!("σ_min = {:.1} m (conflict)", refs.sigma_min_m),
                y: refs.sigma_min_m,
                colour: "#e69f00".into(),
            },
            ReferenceLine {
                label: format!("2 × radius = {:.1} m (collision)", refs.collision_m),
                y: refs.collision_m,
                colour: "#b2182b".into(),
            },
        ],
        "plot_mission_time.svg" => vec![ReferenceLine {
            label: format!("time limit {:.0} s", refs.time_limit_s),
            y: refs.time_limit_s,
            colour: "#b2182b".into(),
        }],
        _ => Vec::new(),
    };
    SweepPlot {
        title: spec.title.to_string(),
        y_label: spec.y_label.to_string(),
        y_from_zero: spec.y_from_zero,
        seeds: grid.seeds,
        broadcast_ms: grid.broadcast_values(),
        level_axes: grid.level_axes(),
        levels,
        references,
    }
}
