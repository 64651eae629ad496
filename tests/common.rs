//! Helpers shared by the end-to-end tests in this folder (each includes this file).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// A directory of this test process under the temp dir, removed on drop.
pub struct OutDir(pub PathBuf);

impl OutDir {
    /// A fresh, empty directory named by `tag` and this process's id.
    pub fn new(tag: &str) -> OutDir {
        let dir = std::env::temp_dir().join(format!("urban-swarm-test-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        OutDir(dir)
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The run's `summary.json`.
pub fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary.json"))
        .expect("summary parses")
}
