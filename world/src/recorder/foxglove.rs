//! The Foxglove well-known message types the recording uses, JSON-encoded: their published JSON
//! Schemas, our own types' schemas, and typed forms for the messages sent every tick.
//! Foxglove recognises a channel by its schema's name (`foxglove.PoseInFrame`, …) and draws it
//! with no plug-in; any other JSON channel can still be plotted field by field.

use config::wire::TelemetrySample;
use serde::Serialize;
use serde::ser::{SerializeSeq, SerializeStruct};

/// A timestamp as Foxglove writes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds within the second.
    pub nsec: u32,
}

impl Time {
    /// Simulated time `time_s` (≥ 0).
    pub fn from_s(time_s: f64) -> Time {
        let ns = nanoseconds(time_s);
        Time {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// Simulated time `time_s` in whole nanoseconds (negative times count as 0).
pub fn nanoseconds(time_s: f64) -> u64 {
    (time_s.max(0.0) * 1e9).round() as u64
}

/// A vector (m, ENU), in single precision: millimetres over a 10 km map, and half the text
/// of a double in the JSON.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Vector3 {
    /// East.
    pub x: f32,
    /// North.
    pub y: f32,
    /// Up.
    pub z: f32,
}

impl From<[f64; 3]> for Vector3 {
    fn from(v: [f64; 3]) -> Vector3 {
        Vector3 {
            x: v[0] as f32,
            y: v[1] as f32,
            z: v[2] as f32,
        }
    }
}

/// A rotation (single precision).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
    /// w.
    pub w: f32,
}

impl Quaternion {
    /// The identity.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// From roll, pitch and yaw (rad; Z-Y-X, body to world).
    pub fn from_euler(attitude_rad: [f64; 3]) -> Quaternion {
        let [r, p, y] = attitude_rad.map(|a| a / 2.0);
        let (sr, cr) = r.sin_cos();
        let (sp, cp) = p.sin_cos();
        let (sy, cy) = y.sin_cos();
        Quaternion {
            x: (sr * cp * cy - cr * sp * sy) as f32,
            y: (cr * sp * cy + sr * cp * sy) as f32,
            z: (cr * cp * sy - sr * sp * cy) as f32,
            w: (cr * cp * cy + sr * sp * sy) as f32,
        }
    }
}

/// A position and orientation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    /// Position (m).
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `foxglove.PoseInFrame`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseInFrame<'a> {
    /// When.
    pub timestamp: Time,
    /// The frame the pose is in.
    pub frame_id: &'a str,
    /// The pose.
    pub pose: Pose,
}

/// One transform of `foxglove.FrameTransforms`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameTransform<'a> {
    /// When.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: &'a str,
    /// Child frame.
    pub child_frame_id: &'a str,
    /// Child's origin in the parent (m).
    pub translation: Vector3,
    /// Child's orientation in the parent.
    pub rotation: Quaternion,
}

/// `foxglove.FrameTransforms` of one tick: each sampled vehicle's frame under the world, its
/// origin at the vehicle's position and rotated by its attitude (serialised as it goes, with no
/// list built).
#[derive(Debug, Clone, Copy)]
pub struct VehicleTransforms<'a> {
    /// When.
    pub timestamp: Time,
    /// The world frame.
    pub parent_frame_id: &'a str,
    /// The tick's samples.
    pub samples: &'a [TelemetrySample],
    /// Each vehicle's frame, by id.
    pub frames: &'a [String],
}

impl Serialize for VehicleTransforms<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        struct List<'b>(&'b VehicleTransforms<'b>);
        impl Serialize for List<'_> {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                let t = self.0;
                let mut seq = serializer.serialize_seq(None)?;
                for s in t.samples {
                    let Some(frame) = t.frames.get(s.id as usize) else {
                        continue;
                    };
                    seq.serialize_element(&FrameTransform {
                        timestamp: t.timestamp,
                        parent_frame_id: t.parent_frame_id,
                        child_frame_id: frame,
                        translation: s.position_m.into(),
                        rotation: Quaternion::from_euler(s.attitude_rad),
                    })?;
                }
                seq.end()
            }
        }
        let mut m = serializer.serialize_struct("FrameTransforms", 1)?;
        m.serialize_field("transforms", &List(self))?;
        m.end()
    }
}

/// `foxglove.Log`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Log<'a> {
    /// When.
    pub timestamp: Time,
    /// 1 debug, 2 info, 3 warning, 4 error, 5 fatal.
    pub level: u8,
    /// The text.
    pub message: &'a str,
    /// Who logged it.
    pub name: &'a str,
    /// Source file (empty).
    pub file: &'a str,
    /// Source line (0).
    pub line: u32,
}

/// Log levels of `foxglove.Log`.
pub const LOG_INFO: u8 = 2;
/// Log levels of `foxglove.Log`.
pub const LOG_WARNING: u8 = 3;
/// Log levels of `foxglove.Log`.
pub const LOG_ERROR: u8 = 4;

/// The published schemas of the Foxglove types we record, as `@foxglove/schemas` ships them
/// (world/schemas/foxglove/README.md): Foxglove recognises a channel by the schema's name and
/// builds its message definitions from the schema, so ours must be theirs.
pub mod published {
    /// `foxglove.SceneUpdate`.
    pub const SCENE_UPDATE: &str = include_str!("../../schemas/foxglove/SceneUpdate.json");
    /// `foxglove.FrameTransforms`.
    pub const FRAME_TRANSFORMS: &str = include_str!("../../schemas/foxglove/FrameTransforms.json");
    /// `foxglove.PoseInFrame`.
    pub const POSE_IN_FRAME: &str = include_str!("../../schemas/foxglove/PoseInFrame.json");
    /// `foxglove.Log`.
    pub const LOG: &str = include_str!("../../schemas/foxglove/Log.json");
}

const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#;
const VECTOR3: &str =
    r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;

/// The JSON Schema of our per-vehicle sample (`urban_swarm.VehicleSample`), for plots.
pub fn vehicle_sample_schema() -> String {
    format!(
        r#"{{"title":"urban_swarm.VehicleSample","type":"object","properties":{{"timestamp":{TIME},"id":{{"type":"integer"}},"velocity_mps":{VECTOR3},"speed_mps":{{"type":"number"}},"attitude_rad":{VECTOR3},"reference_m":{VECTOR3},"tracking_error_m":{{"type":"number"}},"mode":{{"type":"string"}}}}}}"#
    )
}

/// The JSON Schema of one replanner solve (`urban_swarm.Solve`), for plots.
pub fn solve_schema() -> String {
    format!(
        r#"{{"title":"urban_swarm.Solve","type":"object","properties":{{"timestamp":{TIME},"id":{{"type":"integer"}},"solve_time_ms":{{"type":"number"}},"iterations":{{"type":"integer"}},"exit":{{"type":"string"}},"neighbours":{{"type":"integer"}}}}}}"#
    )
}

/// One replanner solve for plots (`urban_swarm.Solve`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Solve<'a> {
    /// When.
    pub timestamp: Time,
    /// Vehicle id.
    pub id: u32,
    /// Wall time of the solve (ms).
    pub solve_time_ms: f64,
    /// Solver iterations.
    pub iterations: u32,
    /// Why it stopped.
    pub exit: &'a str,
    /// Neighbours in the problem.
    pub neighbours: u32,
}

/// The JSON Schema of one tick's smallest separation (`urban_swarm.Separation`), for plots.
pub fn separation_schema() -> String {
    format!(
        r#"{{"title":"urban_swarm.Separation","type":"object","properties":{{"timestamp":{TIME},"min_separation_m":{{"type":"number"}},"pair":{{"type":"array","items":{{"type":"integer"}}}}}}}}"#
    )
}

/// The smallest centre distance between two vehicles at one tick (`urban_swarm.Separation`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Separation {
    /// When.
    pub timestamp: Time,
    /// The smallest distance (m).
    pub min_separation_m: f32,
    /// The two vehicles.
    pub pair: [u32; 2],
}

/// One vehicle's sample for plots (`urban_swarm.VehicleSample`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VehicleSample<'a> {
    /// When.
    pub timestamp: Time,
    /// Vehicle id.
    pub id: u32,
    /// Velocity (m/s).
    pub velocity_mps: Vector3,
    /// Horizontal speed (m/s).
    pub speed_mps: f32,
    /// Roll, pitch, yaw as x, y, z (rad).
    pub attitude_rad: Vector3,
    /// The reference path's position now (m).
    pub reference_m: Vector3,
    /// Distance from the reference (m).
    pub tracking_error_m: f32,
    /// Flight mode.
    pub mode: &'a str,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_json_with_its_title() {
        for (title, schema) in [
            ("foxglove.PoseInFrame", published::POSE_IN_FRAME.to_string()),
            (
                "foxglove.FrameTransforms",
                published::FRAME_TRANSFORMS.to_string(),
            ),
            ("foxglove.Log", published::LOG.to_string()),
            ("foxglove.SceneUpdate", published::SCENE_UPDATE.to_string()),
            ("urban_swarm.VehicleSample", vehicle_sample_schema()),
            ("urban_swarm.Solve", solve_schema()),
            ("urban_swarm.Separation", separation_schema()),
        ] {
            let v: serde_json::Value = serde_json::from_str(&schema).expect(title);
            assert_eq!(v["title"], title);
        }
    }

    #[test]
    fn a_yaw_of_a_quarter_turn_is_a_rotation_about_z() {
        let q = Quaternion::from_euler([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!((q.z - h).abs() < 1e-6 && (q.w - h).abs() < 1e-6 && q.x.abs() < 1e-6);
        assert_eq!(
            Time::from_s(1.25),
            Time {
                sec: 1,
                nsec: 250_000_000
            }
        );
    }
}
