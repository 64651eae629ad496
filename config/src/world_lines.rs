//! The lines the world process writes on its standard output for the launcher, which owns the
//! processes: progress for the display, and kill and restart requests it acts on at once.
//!
//! One type for both ends, so the world's `Display` and the launcher's `FromStr` cannot drift
//! apart: `progress T LIMIT ARRIVED LOST MIN_SEP`, `kill ID`, `restart ID`.

use std::fmt;
use std::str::FromStr;

use thiserror::Error;

/// What the world reports while it runs, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Simulated time (s).
    pub time_s: f64,
    /// Mission time limit (s).
    pub time_limit_s: f64,
    /// Vehicles arrived.
    pub arrived: u32,
    /// Vehicles lost.
    pub lost: u32,
    /// Smallest separation so far (m), infinite before any pair.
    pub min_separation_m: f64,
}

/// One line from the world to the launcher.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WorldLine {
    /// Where the mission stands (times to the millisecond, separation to 0.1 mm).
    Progress(Progress),
    /// Kill agent `id` (SIGKILL): a scheduled fault.
    Kill {
        /// Vehicle id.
        id: u32,
    },
    /// Launch a replacement for lost agent `id`.
    Restart {
        /// Vehicle id.
        id: u32,
    },
}

/// A line that is not a [`WorldLine`] (the world also logs free text on standard output).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("not a world line: {line:?}")]
pub struct NotAWorldLine {
    /// The line as read.
    pub line: String,
}

impl fmt::Display for WorldLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WorldLine::Progress(p) => write!(
                f,
                "progress {:.3} {:.3} {} {} {:.4}",
                p.time_s, p.time_limit_s, p.arrived, p.lost, p.min_separation_m
            ),
            WorldLine::Kill { id } => write!(f, "kill {id}"),
            WorldLine::Restart { id } => write!(f, "restart {id}"),
        }
    }
}

impl FromStr for WorldLine {
    type Err = NotAWorldLine;

    fn from_str(line: &str) -> Result<WorldLine, NotAWorldLine> {
        let bad = || NotAWorldLine {
            line: line.to_string(),
        };
        let fields: Vec<&str> = line.split_whitespace().collect();
        let id = |k: usize| fields.get(k).and_then(|f| f.parse::<u32>().ok()).ok_or_else(bad);
        let num = |k: usize| fields.get(k).and_then(|f| f.parse::<f64>().ok()).ok_or_else(bad);
        match fields.first().copied() {
            Some("kill") if fields.len() == 2 => Ok(WorldLine::Kill { id: id(1)? }),
            Some("restart") if fields.len() == 2 => Ok(WorldLine::Restart { id: id(1)? }),
            Some("progress") if fields.len() == 6 => Ok(WorldLine::Progress(Progress {
                time_s: num(1)?,
                time_limit_s: num(2)?,
                arrived: id(3)?,
                lost: id(4)?,
                min_separation_m: num(5)?,
            })),
            _ => Err(bad()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_line_reads_back_as_written() {
        for line in [
            WorldLine::Kill { id: 7 },
            WorldLine::Restart { id: 255 },
            WorldLine::Progress(Progress {
                time_s: 12.34,
                time_limit_s: 150.0,
                arrived: 3,
                lost: 1,
                min_separation_m: 5.1234,
            }),
            WorldLine::Progress(Progress {
                time_s: 0.02,
                time_limit_s: 150.0,
                arrived: 0,
                lost: 0,
                min_separation_m: f64::INFINITY,
            }),
        ] {
            let text = line.to_string();
            assert_eq!(text.parse::<WorldLine>(), Ok(line), "{text}");
        }
        assert_eq!(WorldLine::Kill { id: 3 }.to_string(), "kill 3");
    }

    #[test]
    fn anything_else_is_not_a_world_line() {
        for text in [
            "",
            "kill",
            "kill x",
            "kill 3 4",
            "restart -1",
            "progress 1 2 3",
            "run r1: 17 processes",
        ] {
            assert!(text.parse::<WorldLine>().is_err(), "{text:?}");
        }
    }
}
