//! `sweep.json`: the scenario and the grid a sweep directory was made with, so a resume
//! with another scenario or other swept flags is refused instead of mixing runs.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::grid::Grid;
use super::{SweepError, write_atomic};

/// File name of the manifest in the sweep directory.
pub const MANIFEST_FILE: &str = "sweep.json";

/// One swept flag and its values, as given.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AxisRecord {
    /// The flag without dashes.
    pub flag: String,
    /// Canonical values.
    pub values: Vec<String>,
}

/// The contents of `sweep.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// The scenario file as given.
    pub scenario: String,
    /// FNV-1a (64 bit) of the scenario file's bytes, in hex.
    pub scenario_fnv1a64: String,
    /// The swept flags in grid order.
    pub axes: Vec<AxisRecord>,
    /// Seeds 1..=seeds.
    pub seeds: u64,
    /// Flags every run gets besides the swept ones.
    pub fixed_args: Vec<String>,
}

/// FNV-1a, 64 bit: a stable fingerprint of the scenario's bytes (not a security hash).
pub fn fnv1a64(bytes: &[u8]) -> String {
    let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("{hash:016x}")
}

impl Manifest {
    /// The manifest of a sweep of `grid` on the scenario at `scenario` with these bytes.
    pub fn new(scenario: &Path, scenario_bytes: &[u8], grid: &Grid, fixed_args: &[String]) -> Manifest {
        Manifest {
            scenario: scenario.display().to_string(),
            scenario_fnv1a64: fnv1a64(scenario_bytes),
            axes: grid
                .axes
                .iter()
                .map(|a| AxisRecord {
                    flag: a.spec.flag.to_string(),
                    values: a.values.iter().map(|v| v.text.clone()).collect(),
                })
                .collect(),
            seeds: grid.seeds,
            fixed_args: fixed_args.to_vec(),
        }
    }

    /// Checks that `self` may resume the sweep in `dir` (same scenario bytes, same flags
    /// swept; values and seeds may differ, shared runs are kept), then writes it there.
    pub fn check_and_write(&self, dir: &Path) -> Result<(), SweepError> {
        let path = dir.join(MANIFEST_FILE);
        if let Ok(bytes) = std::fs::read(&path) {
            let old: Manifest = serde_json::from_slice(&bytes).map_err(|e| SweepError::GridChanged {
                dir: dir.to_path_buf(),
                reason: format!("its {MANIFEST_FILE} cannot be read ({e})"),
            })?;
            let flags = |m: &Manifest| {
                m.axes
                    .iter()
                    .map(|a| format!("--{}", a.flag))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            if old.scenario_fnv1a64 != self.scenario_fnv1a64 {
                return Err(SweepError::GridChanged {
                    dir: dir.to_path_buf(),
                    reason: format!(
                        "it was swept on another scenario ({}, fingerprint {}; now {}, {})",
                        old.scenario, old.scenario_fnv1a64, self.scenario, self.scenario_fnv1a64
                    ),
                });
            }
            if flags(&old) != flags(self) {
                return Err(SweepError::GridChanged {
                    dir: dir.to_path_buf(),
                    reason: format!("it sweeps {} (now {})", flags(&old), flags(self)),
                });
            }
        }
        let mut text = serde_json::to_string_pretty(self).map_err(|e| SweepError::GridChanged {
            dir: dir.to_path_buf(),
            reason: format!("cannot write {MANIFEST_FILE}: {e}"),
        })?;
        text.push('\n');
        write_atomic(&path, text.as_bytes())
    }
}
