//! Reading a scenario file: bytes → UTF-8 → TOML → schema → semantic checks, each failure a
//! one-line [`ScenarioError`] that names the file, the place and the reason.

use std::path::{Path, PathBuf};

use crate::scenario::Scenario;
use crate::validate;

/// Why a scenario file was refused. Its `Display` is one line meant for people.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read at all.
    #[error("{}: cannot read scenario file: {reason}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        reason: String,
    },
    /// The file is not TOML of the scenario schema.
    #[error("{}:{line}:{column}: {field}{reason}", path.display(), field = field_prefix(field))]
    Syntax {
        /// The file.
        path: PathBuf,
        /// Line of the error, from 1.
        line: usize,
        /// Column of the error, from 1.
        column: usize,
        /// Dotted key path at that place, when it can be told.
        field: Option<String>,
        /// What is wrong.
        reason: String,
    },
    /// The file parses but says something impossible.
    #[error("{}: {field}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Dotted path of the offending field, e.g. `teams[1].members[2]`.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

fn field_prefix(field: &Option<String>) -> String {
    field.as_ref().map(|f| format!("{f}: ")).unwrap_or_default()
}

/// Reads, parses and validates the scenario at `path`.
pub fn load_scenario(path: &Path) -> Result<Scenario, ScenarioError> {
    let read_error = |reason: String| ScenarioError::Read {
        path: path.to_path_buf(),
        reason,
    };
    if path.is_dir() {
        return Err(read_error("it is a directory, not a file".into()));
    }
    let bytes = std::fs::read(path).map_err(|e| read_error(e.to_string()))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        read_error(format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
    parse_scenario(&text, path)
}

/// Parses and validates scenario `text`; `path` only names the source in errors.
pub fn parse_scenario(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
    if text.trim().is_empty() {
        return Err(ScenarioError::Read {
            path: path.to_path_buf(),
            reason: "the file is empty".into(),
        });
    }
    let scenario: Scenario = toml::from_str(text).map_err(|e| {
        let offset = e.span().map(|s| s.start).unwrap_or(0);
        let (line, column) = line_column(text, offset);
        // toml's messages are one line already; fold anything else defensively.
        let reason = e.message().lines().map(str::trim).collect::<Vec<_>>().join(" ");
        ScenarioError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            field: key_path_at(text, offset),
            reason,
        }
    })?;
    validate::check(&scenario).map_err(|e| ScenarioError::Invalid {
        path: path.to_path_buf(),
        field: e.field,
        reason: e.reason,
    })?;
    Ok(scenario)
}

/// Re-checks a scenario changed after loading (command-line overrides); errors name `path`.
pub fn check_scenario(scenario: &Scenario, path: &Path) -> Result<(), ScenarioError> {
    validate::check(scenario).map_err(|e| ScenarioError::Invalid {
        path: path.to_path_buf(),
        field: e.field,
        reason: format!("{} (with the command-line overrides)", e.reason),
    })
}

/// 1-based line and column of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..text.floor_char_boundary(offset)];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The dotted key at byte `offset`: the nearest `[table]` header above it plus the key of the
/// line, so a type error names its field even though TOML reports only a position.
fn key_path_at(text: &str, offset: usize) -> Option<String> {
    let offset = text.floor_char_boundary(offset.min(text.len()));
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line = text[line_start..line_end].trim();
    let header_of = |l: &str| -> Option<String> {
        let l = l.trim();
        let inner = l
            .strip_prefix("[[")
            .and_then(|r| r.split("]]").next())
            .or_else(|| l.strip_prefix('[').and_then(|r| r.split(']').next()))?;
        Some(inner.trim().to_string())
    };
    if let Some(header) = header_of(line) {
        return Some(header);
    }
    let key = line
        .split_once('=')
        .map(|(k, _)| k.trim().to_string())
        .filter(|k| is_bare_key(k));
    let table = text[..line_start].lines().rev().find_map(header_of);
    match (table, key) {
        (Some(t), Some(k)) => Some(format!("{t}.{k}")),
        (None, Some(k)) => Some(k),
        (Some(t), None) => Some(t),
        (None, None) => None,
    }
}

fn is_bare_key(key: &str) -> bool {
    !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_path_names_table_and_key() {
        let text = "name = \"x\"\n[vehicles]\ncount = 3\nradius_m = \"big\"\n";
        let offset = text.find("\"big\"").unwrap();
        assert_eq!(key_path_at(text, offset).as_deref(), Some("vehicles.radius_m"));
        assert_eq!(line_column(text, offset), (4, 12));
    }

    #[test]
    fn key_path_of_array_table_header() {
        let text = "[[teams]]\nname = 1\n";
        assert_eq!(key_path_at(text, 0).as_deref(), Some("teams"));
        assert_eq!(
            key_path_at(text, text.find('1').unwrap()).as_deref(),
            Some("teams.name")
        );
    }
}
