//! The run report: pictures drawn from a run's output directory (`plan.json`, `flight.csv`,
//! `events.csv`)
//! and a terminal table of its `summary.json`.
//!
//! - `top_view.svg`: the map with planned and flown paths, start and end positions, designated
//!   cells, collisions and conflicts, and a zoom on the town (the paper's Fig. 5 from above);
//! - `separation.svg`: the smallest distance between any two vehicles over time, against σ_min
//!   and the collision distance;
//! - `snapshots.svg`: six snapshots (a)–(f) of the run, the paper's Fig. 5, with the mob marked.

pub mod log;
pub mod mob_marks;
pub mod separation;
pub mod snapshots;
pub mod summary;
pub mod top_view;
mod top_view_layout;

use std::path::{Path, PathBuf};

use config::Scenario;
use config::plan::{PLAN_FILE, PlanFile};
use thiserror::Error;

pub use log::{EventRow, FlightLog, Tick, parse_events, read_events};
pub use separation::{SeparationCurve, closest_approach, separation_curve, separation_svg};
pub use summary::summary_table;
pub use top_view::top_view_svg;

/// Name of the top-view picture in the output directory.
pub const TOP_VIEW_FILE: &str = "top_view.svg";
/// Name of the separation picture in the output directory.
pub const SEPARATION_FILE: &str = "separation.svg";

/// A failure to read a run's files or write its pictures.
#[derive(Debug, Error)]
pub enum ReportError {
    /// A file could not be read, written or renamed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A CSV line could not be understood.
    #[error("{path}:{line}: {reason}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// Line number, from 1 (the header).
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// `plan.json` is missing or not a plan.
    #[error(transparent)]
    Plan(#[from] config::plan::PlanFileError),
}

impl ReportError {
    fn csv(path: &Path, line: usize, reason: String) -> ReportError {
        ReportError::Csv {
            path: path.to_path_buf(),
            line,
            reason,
        }
    }
}

/// The pictures [`render_report`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReportFiles {
    /// `top_view.svg`.
    pub top_view: PathBuf,
    /// `separation.svg`.
    pub separation: PathBuf,
    /// `snapshots.svg`.
    pub snapshots: PathBuf,
}

/// Reads `plan.json`, `flight.csv` and `events.csv` from `out_dir` and writes `top_view.svg`,
/// `separation.svg` and `snapshots.svg` beside them.
pub fn render_report(out_dir: &Path, scenario: &Scenario) -> Result<ReportFiles, ReportError> {
    let plan = &PlanFile::read(&out_dir.join(PLAN_FILE))?;
    let log = FlightLog::read(&out_dir.join("flight.csv"))?;
    let events = read_events(&out_dir.join("events.csv"))?;
    let map = config::Map::from_spec(&scenario.map);
    let files = ReportFiles {
        top_view: out_dir.join(TOP_VIEW_FILE),
        separation: out_dir.join(SEPARATION_FILE),
        snapshots: out_dir.join(snapshots::SNAPSHOTS_FILE),
    };
    write_atomic(
        &files.top_view,
        &top_view_svg(scenario, &map, plan, &log, &events),
    )?;
    let curve = separation_curve(&log, scenario);
    write_atomic(&files.separation, &separation_svg(&curve, scenario, &events))?;
    write_atomic(
        &files.snapshots,
        &snapshots::snapshots_svg(scenario, &map, plan, &log, &events),
    )?;
    Ok(files)
}

/// Writes `text` to `path` through a temporary file and a rename, so a reader never sees
/// half a picture.
fn write_atomic(path: &Path, text: &str) -> Result<(), ReportError> {
    plumbing::files::write_atomic(path, text).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}
