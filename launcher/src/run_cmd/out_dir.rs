//! The run's output directory: refusing to overwrite a run, the default name, and what the
//! launcher reads back from it.

use std::io::Write as _;
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use crate::outcome::{CliError, EXIT_BAD_INPUT};

/// Creates `out`, refusing one that already holds a run unless `force`, and proves it writable.
pub(super) fn prepare_out_dir(out: &Path, force: bool) -> Result<(), CliError> {
    let bad = |message: String| CliError {
        message,
        code: EXIT_BAD_INPUT,
    };
    if out.join("summary.json").exists() && !force {
        return Err(bad(format!(
            "{}: already holds a run (summary.json); pass --force to overwrite",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| {
        bad(format!(
            "{}: cannot create the output directory: {e}",
            out.display()
        ))
    })?;
    let probe = out.join(".write-probe");
    std::fs::File::create(&probe)
        .and_then(|mut f| f.write_all(b"ok"))
        .map_err(|e| {
            bad(format!(
                "{}: output directory is not writable: {e}",
                out.display()
            ))
        })?;
    let _ = std::fs::remove_file(probe);
    // With --force, the old run's results go first, so nothing of it is mistaken for this run's.
    for file in RESULT_FILES {
        let _ = std::fs::remove_file(out.join(file));
    }
    Ok(())
}

/// Every file a run writes into its output directory.
const RESULT_FILES: [&str; 9] = [
    "summary.json",
    "flight.csv",
    "flight.mcap",
    "events.csv",
    "agents.csv",
    "processes.csv",
    "top_view.svg",
    "separation.svg",
    "snapshots.svg",
];

/// `YYYYMMDD-HHMMSS` in UTC, for the default output directory.
pub(super) fn utc_timestamp() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// `id:misses` for every agent, from `agents.csv`.
pub(super) fn per_agent_deadline_misses(out: &Path) -> String {
    let text = std::fs::read_to_string(out.join("agents.csv")).unwrap_or_default();
    let mut lines = text.lines();
    let Some(column) = lines
        .next()
        .and_then(|h| h.split(',').position(|c| c == "deadline_misses"))
    else {
        return "-".into();
    };
    let cells: Vec<String> = lines
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some(format!("{}:{}", f.first()?, f.get(column)?))
        })
        .collect();
    if cells.is_empty() {
        "-".into()
    } else {
        cells.join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_existing_run_is_refused_without_force() {
        let dir = std::env::temp_dir().join(format!("urban-swarm-outdir-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        std::fs::write(dir.join("summary.json"), "{}").expect("summary");
        assert!(prepare_out_dir(&dir, false).is_err());
        assert!(prepare_out_dir(&dir, true).is_ok());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
