//! `sweep.csv` (one row per run, every summary key) and the table printed at the end.

use std::fmt::Write as _;

use serde_json::Value;

use super::grid::{Cell, Grid};
use super::runner::RunRecord;
use super::stats::{COLLISIONS, Figure, Group, spread};

/// The summary's keys, flattened, in the order of a run's report (keys a summary has beyond
/// these, from a newer world, follow in alphabetical order), and those measured on the wall
/// clock, which come last.
pub use config::summary::{SUMMARY_KEYS as SUMMARY_COLUMNS, WALL_TIME_KEYS as WALL_TIME_COLUMNS};

/// `summary` as (column, value) pairs: nested objects joined with `_` (`messages_sent`).
pub fn flatten(summary: &Value) -> Vec<(String, Value)> {
    fn walk(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
        match v {
            Value::Object(map) => {
                for (k, child) in map {
                    let name = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}_{k}")
                    };
                    walk(&name, child, out);
                }
            }
            other => out.push((prefix.to_string(), other.clone())),
        }
    }
    let mut out = Vec::new();
    walk("", summary, &mut out);
    out
}

/// The header: `run`, the swept parameters, `exit_code`, then every summary key (known ones
/// in report order, others alphabetically, wall-time columns last); a key that is also a
/// parameter appears once, as the parameter.
pub fn columns(grid: &Grid, records: &[RunRecord]) -> Vec<String> {
    let mut cols: Vec<String> = vec!["run".into()];
    cols.extend(grid.axes.iter().map(|a| a.spec.column.to_string()));
    cols.push("seed".into());
    cols.push("exit_code".into());
    let present: std::collections::BTreeSet<String> = records
        .iter()
        .filter_map(|r| r.summary.as_ref())
        .flat_map(|s| flatten(s).into_iter().map(|(k, _)| k))
        .collect();
    let known = SUMMARY_COLUMNS
        .iter()
        .filter(|k| !WALL_TIME_COLUMNS.contains(k))
        .map(|s| s.to_string());
    let extra = present
        .iter()
        .filter(|k| !SUMMARY_COLUMNS.contains(&k.as_str()) && !WALL_TIME_COLUMNS.contains(&k.as_str()))
        .cloned();
    for c in known
        .chain(extra)
        .chain(WALL_TIME_COLUMNS.iter().map(|s| s.to_string()))
    {
        if !cols.contains(&c) {
            cols.push(c);
        }
    }
    cols
}

/// A value as a CSV field: integers as they are, other numbers with six decimals, null and
/// missing as empty, text quoted when needed.
pub fn field(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::Bool(b)) => b.to_string(),
        Some(Value::Number(n)) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (None, Some(i), _) => i.to_string(),
            (None, None, Some(f)) => format!("{f:.6}"),
            _ => n.to_string(),
        },
        Some(Value::String(s)) => quote(s),
        Some(other) => quote(&other.to_string()),
    }
}

fn quote(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The whole `sweep.csv`: one row per cell in grid order; a run without a complete summary
/// has only its parameters and exit code (empty when it never ran).
pub fn sweep_csv(grid: &Grid, cells: &[Cell], records: &[RunRecord]) -> String {
    let cols = columns(grid, records);
    let mut text = cols.join(",");
    text.push('\n');
    for (cell, record) in cells.iter().zip(records) {
        let flat: std::collections::BTreeMap<String, Value> = record
            .summary
            .as_ref()
            .map(flatten)
            .unwrap_or_default()
            .into_iter()
            .collect();
        let mut row: Vec<String> = vec![quote(&grid.key(cell))];
        row.extend(
            grid.axes
                .iter()
                .zip(&cell.values)
                .map(|(a, &v)| quote(&a.values[v].text)),
        );
        row.push(cell.seed.to_string());
        row.push(record.exit_code.map_or(String::new(), |c| c.to_string()));
        row.extend(cols[row.len()..].iter().map(|c| field(flat.get(c))));
        text.push_str(&row.join(","));
        text.push('\n');
    }
    text
}

/// The table printed at the end (per broadcast period and level: seeds done, smallest
/// separation, collisions, conflicts, mean mission time) and the answer line(s).
pub fn results_table(grid: &Grid, groups: &[Group<'_>]) -> String {
    let levels = grid.level_count();
    let header = match grid.level_axes() {
        h if h.is_empty() => "level".to_string(),
        h => h,
    };
    let width = (0..levels)
        .map(|l| grid.level_values(l).chars().count())
        .chain([header.chars().count()])
        .max()
        .unwrap_or(5);
    let pad = |text: &str| format!("{text}{}", " ".repeat(width.saturating_sub(text.chars().count())));
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>9}  {}  {:>5}  {:>11}  {:>10}  {:>9}  {:>11}",
        "broadcast",
        pad(&header),
        "seeds",
        "min sep (m)",
        "collisions",
        "conflicts",
        "mission (s)"
    );
    for g in groups {
        let level = grid.level_values(g.level);
        let f2 = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
        let f0 = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.0}"));
        let sep = spread(g, Figure::Key("/min_separation_m")).map(|s| s.min);
        let _ = writeln!(
            out,
            "{:>6} ms  {}  {:>2}/{:<2}  {:>11}  {:>10}  {:>9}  {:>11}",
            g.broadcast_ms,
            pad(if level.is_empty() { "-" } else { &level }),
            g.summaries.len(),
            g.seeds_planned,
            f2(sep),
            f0(spread(g, COLLISIONS).map(|s| s.total)),
            f0(spread(g, Figure::Key("/conflicts")).map(|s| s.total)),
            f2(spread(g, Figure::Key("/mission_time_s")).map(|s| s.mean)),
        );
    }
    for level in 0..levels {
        let mine: Vec<&Group<'_>> = groups.iter().filter(|g| g.level == level).collect();
        let label = grid.level_label(level);
        let label = if label.is_empty() {
            String::new()
        } else {
            format!(" ({label})")
        };
        let _ = writeln!(out, "{}", answer(&mine, &label));
    }
    out
}

/// Whether every planned seed of the group finished and none collided.
fn collision_free(g: &Group<'_>) -> bool {
    g.summaries.len() == g.seeds_planned && g.summaries.iter().all(|s| COLLISIONS.of(s) == Some(0.0))
}

/// "slowest broadcast period with no collision in any seed: N ms", and the faster periods
/// that did collide, if any (the answer is then not a threshold).
fn answer(groups: &[&Group<'_>], label: &str) -> String {
    let slowest = groups
        .iter()
        .filter(|g| collision_free(g))
        .map(|g| g.broadcast_ms)
        .fold(None, |m: Option<f64>, b| Some(m.map_or(b, |m| m.max(b))));
    match slowest {
        None => format!("no broadcast period without a collision in every seed{label}"),
        Some(b) => {
            let faster_bad: Vec<String> = groups
                .iter()
                .filter(|g| g.broadcast_ms < b && !collision_free(g))
                .map(|g| format!("{} ms", g.broadcast_ms))
                .collect();
            let note = if faster_bad.is_empty() {
                String::new()
            } else {
                format!(" (but {} collided or did not finish)", faster_bad.join(", "))
            };
            format!("slowest broadcast period with no collision in any seed{label}: {b} ms{note}")
        }
    }
}
