//! Files in, pictures out: the SVG writer ([`svg`]), line charts ([`chart`]), map plots of a
//! scenario and its plan ([`map_plot`]), the run report drawn from a run's output directory
//! ([`run`]) and the sweep's plots ([`sweep_plot`]). No processes, no IPC: the launcher calls
//! these with what it read or measured.

pub mod chart;
pub mod map_plot;
pub mod run;
pub mod svg;
pub mod sweep_plot;

pub use run::{ReportError, ReportFiles, render_report, summary_table};
