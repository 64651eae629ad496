//! The plan of a run, as the world writes it to `plan.json` beside `flight.csv`: the mission
//! plan it briefed the vehicles with and the corridor mouths on it. The pictures of a run are
//! drawn from this file, so nothing after the run has to plan the mission again.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::ReferencePath;

/// The file name of the plan in a run's folder.
pub const PLAN_FILE: &str = "plan.json";

/// A team's common reference: from the formation centroid to the split point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeamPlan {
    /// Index of the team in the scenario.
    pub team: usize,
    /// Team name.
    pub name: String,
    /// The common reference, from time 0.
    pub common: ReferencePath,
    /// Corner points of the common path (m).
    pub waypoints_m: Vec<[f64; 3]>,
    /// Time the team reaches its split point (s).
    pub split_time_s: f64,
    /// Speed at the split point (m/s).
    pub split_speed_mps: f64,
}

/// One vehicle's plan: its team's common part and its own leg, continuous in time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VehiclePlan {
    /// Vehicle id.
    pub id: u32,
    /// Index of its team.
    pub team: usize,
    /// Designated cell.
    pub cell: u32,
    /// Designated point (m).
    pub target_m: [f64; 3],
    /// The whole reference, common part and leg.
    pub reference: ReferencePath,
    /// Corner points of the leg, from its start to the designated point (m).
    pub leg_waypoints_m: Vec<[f64; 3]>,
    /// Time the leg starts (s): the split time, or the request's start time.
    pub leg_start_s: f64,
    /// Length of the whole reference (m).
    pub length_m: f64,
    /// Duration of the whole reference (s).
    pub duration_s: f64,
    /// Smallest clearance from any building along the reference (m); infinite when none
    /// lies within 30 m (`null` in the file).
    #[serde(with = "infinite_as_null")]
    pub min_clearance_m: f64,
    /// A* nodes expanded for the leg.
    pub expanded_nodes: usize,
}

/// The plan of a whole mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionPlan {
    /// One per scenario team, in scenario order.
    pub teams: Vec<TeamPlan>,
    /// One per vehicle, by id.
    pub vehicles: Vec<VehiclePlan>,
    /// A* nodes expanded over all searches.
    pub expanded_nodes: usize,
    /// Lattice nodes whose freeness was computed.
    pub tested_nodes: usize,
}

/// One corridor mouth of the planned references (docs/COORDINATION.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mouth {
    /// Where the first reference that enters it does (m).
    pub at_m: [f64; 3],
    /// The corridor's width there (m).
    pub width_m: f64,
}

/// What `plan.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanFile {
    /// The mission plan the vehicles were briefed with, before any replan.
    pub plan: MissionPlan,
    /// The corridor mouths of that plan.
    pub mouths: Vec<Mouth>,
}

/// Why `plan.json` could not be read; one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum PlanFileError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is not a plan.
    #[error("{path}: not a plan file: {source}")]
    Parse {
        /// The file.
        path: String,
        /// Where and why the JSON did not fit.
        source: serde_json::Error,
    },
}

impl PlanFile {
    /// The file as compact JSON.
    pub fn to_json(&self) -> Vec<u8> {
        // Plain data with string keys: serialising it cannot fail.
        serde_json::to_vec(self).unwrap_or_default()
    }

    /// Reads `path`.
    pub fn read(path: &Path) -> Result<PlanFile, PlanFileError> {
        let shown = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| PlanFileError::Io {
            path: shown.clone(),
            source,
        })?;
        serde_json::from_slice(&bytes).map_err(|source| PlanFileError::Parse { path: shown, source })
    }
}

/// JSON has no infinity: an infinite figure is written as `null` and read back as infinite.
mod infinite_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(value: &f64, s: S) -> Result<S::Ok, S::Error> {
        if value.is_finite() {
            s.serialize_f64(*value)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> PlanFile {
        let reference = ReferencePath {
            start_time_s: 0.0,
            step_s: 0.1,
            positions_m: vec![[0.1, -2.5, 4.0], [0.6, -2.5, 4.0]],
            velocities_mps: vec![[5.0, 0.0, 0.0], [5.0, 0.0, 0.0]],
        };
        PlanFile {
            plan: MissionPlan {
                teams: vec![TeamPlan {
                    team: 0,
                    name: "A".into(),
                    common: reference.clone(),
                    waypoints_m: vec![[0.1, -2.5, 4.0]],
                    split_time_s: 0.1,
                    split_speed_mps: 5.0,
                }],
                vehicles: vec![VehiclePlan {
                    id: 0,
                    team: 0,
                    cell: 3,
                    target_m: [0.6, -2.5, 4.0],
                    reference,
                    leg_waypoints_m: vec![[0.6, -2.5, 4.0]],
                    leg_start_s: 0.1,
                    length_m: 0.5,
                    duration_s: 0.1,
                    min_clearance_m: f64::INFINITY,
                    expanded_nodes: 7,
                }],
                expanded_nodes: 7,
                tested_nodes: 9,
            },
            mouths: vec![Mouth {
                at_m: [1.0 / 3.0, 2.0, 4.0],
                width_m: 8.0,
            }],
        }
    }

    #[test]
    fn a_plan_reads_back_as_written_to_the_bit() {
        let plan = sample();
        let dir = std::env::temp_dir().join(format!("config-plan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join(PLAN_FILE);
        std::fs::write(&path, plan.to_json()).expect("write");
        // The infinite clearance (no building within reach) is written as null.
        assert!(String::from_utf8_lossy(&plan.to_json()).contains("\"min_clearance_m\":null"));
        assert_eq!(PlanFile::read(&path).expect("read"), plan);
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn a_file_that_is_not_a_plan_names_the_file() {
        let dir = std::env::temp_dir().join(format!("config-plan-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join(PLAN_FILE);
        std::fs::write(&path, "{\"teams\": 3}").expect("write");
        let e = PlanFile::read(&path).expect_err("refused").to_string();
        assert!(
            e.starts_with(&format!("{}: not a plan file", path.display())),
            "{e}"
        );
        assert!(!e.contains('\n'));
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
