//! What every command shares: exit codes, the one-line error a person reads, atomic file
//! writes and scenario loading. Depends on no other module of the launcher, so commands and the
//! CLI both use it without an import circle.

use std::path::Path;

/// Exit code for bad input (a bad flag, a bad scenario file, an unwritable output).
pub const EXIT_BAD_INPUT: u8 = 2;

/// Exit code for a mission that ran but failed (a collision, or not every live vehicle arrived).
pub const EXIT_MISSION_FAILED: u8 = 3;

/// The default scenario, relative to the workspace root.
pub const DEFAULT_SCENARIO: &str = "config/scenarios/fort_benning.toml";

/// A failure a person should read: one line, and the exit code it maps to.
#[derive(Debug)]
pub struct CliError {
    /// The line to print after "error: ".
    pub message: String,
    /// Process exit code.
    pub code: u8,
}

impl CliError {
    /// A failure whose lines were already printed: only the exit code is left to give.
    pub fn exit(code: u8) -> CliError {
        CliError {
            message: String::new(),
            code,
        }
    }

    /// A bad-input error (exit code [`EXIT_BAD_INPUT`]).
    pub fn bad_input(message: impl Into<String>) -> CliError {
        CliError {
            message: message.into(),
            code: EXIT_BAD_INPUT,
        }
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename, so a reader never sees
/// half a file.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    plumbing::files::write_atomic(path, bytes)
        .map_err(|e| CliError::bad_input(format!("{}: cannot write: {e}", path.display())))
}

/// Loads and checks a scenario file; a bad one is a bad-input error.
pub fn load_scenario_file(path: &Path) -> Result<config::Scenario, CliError> {
    config::load_scenario(path).map_err(|e| CliError::bad_input(e.to_string()))
}

/// One line saying what a scenario holds.
pub fn describe(s: &config::Scenario) -> String {
    use report::svg::count;
    format!(
        "'{}', {}, {}, {} in {}",
        s.name,
        count(s.map.buildings.len(), "building"),
        count(s.cells.count() as usize, "cell"),
        count(s.vehicles.count as usize, "vehicle"),
        count(s.teams.len(), "team")
    )
}
