//! Writing a file whole or not at all, so a reader (a viewer, a sweep resuming, a person
//! opening the run's folder mid-run) never sees half of one.

use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` through `path.tmp` and a rename; on failure the temporary file is
/// removed and `path` keeps what it held before.
pub fn write_atomic(path: &Path, bytes: impl AsRef<[u8]>) -> std::io::Result<()> {
    let tmp = temporary_path(path);
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
}

/// `path` with `.tmp` appended to its whole name (`summary.json` → `summary.json.tmp`).
fn temporary_path(path: &Path) -> PathBuf {
    let mut tmp = path.as_os_str().to_os_string();
    tmp.push(".tmp");
    PathBuf::from(tmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("plumbing-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("summary.json");
        write_atomic(&path, "old").expect("first write");
        write_atomic(&path, b"new").expect("second write");
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "new");
        assert!(!dir.join("summary.json.tmp").exists());
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn a_failed_write_keeps_what_was_there() {
        let dir = std::env::temp_dir().join(format!("plumbing-files-fail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("agents.csv");
        write_atomic(&path, "kept").expect("write");
        // A directory where the temporary file must go makes the write fail.
        std::fs::create_dir_all(dir.join("agents.csv.tmp")).expect("blocker");
        assert!(write_atomic(&path, "lost").is_err());
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "kept");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
