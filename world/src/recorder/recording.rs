//! `flight.mcap`: the run as an MCAP recording for Foxglove (docs/VIEWING.md), written by the
//! world as the run goes, in simulated time. The map, the cells, the vehicles' bodies and their
//! planned references are a 3D scene at time 0; each tick adds every vehicle's frame transform,
//! pose and sample; every referee event is a log message. The scenario is attached at the
//! start, the summary at the end. Chunks are closed every simulated second, so a file cut off by
//! a hard kill still reads up to its last whole chunk.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use config::wire::TelemetrySample;
use config::{Map, ReferencePath, Scenario};
use serde_json::json;

use super::foxglove::{self, Log, Pose, PoseInFrame, Quaternion, Time, VehicleSample, VehicleTransforms};
use super::{RecorderError, RunSummary, mode_name};
use crate::events::{Event, EventKind};

/// The file's name in a run's output directory.
pub const MCAP_FILE: &str = "flight.mcap";

/// The world frame every entity and pose is in.
pub const WORLD_FRAME: &str = "world";

/// Topics of the recording.
pub mod topics {
    /// The map, cells and planned references (`foxglove.SceneUpdate`, at time 0).
    pub const MAP: &str = "/scene/map";
    /// Each vehicle's body, locked to its frame (`foxglove.SceneUpdate`, at time 0).
    pub const VEHICLES: &str = "/scene/vehicles";
    /// Every vehicle's frame, each tick (`foxglove.FrameTransforms`).
    pub const TF: &str = "/tf";
    /// The referee's and the world's events (`foxglove.Log`).
    pub const EVENTS: &str = "/events";
}

/// Vehicle `id`'s pose topic (`foxglove.PoseInFrame`, each tick).
pub fn pose_topic(id: u32) -> String {
    format!("/uav/{id}/pose")
}

/// Vehicle `id`'s sample topic (`urban_swarm.VehicleSample`, each tick).
pub fn sample_topic(id: u32) -> String {
    format!("/uav/{id}/state")
}

/// Vehicle `id`'s frame.
pub fn vehicle_frame(id: u32) -> String {
    format!("uav_{id}")
}

/// Team colours as RGB in 0..1 (the run pictures' palette).
const TEAM_RGB: [[f64; 3]; 6] = [
    [0.122, 0.467, 0.706],
    [1.0, 0.498, 0.055],
    [0.173, 0.627, 0.173],
    [0.580, 0.404, 0.741],
    [0.549, 0.337, 0.294],
    [0.890, 0.467, 0.761],
];

/// Closes a chunk at least this often (simulated seconds).
const CHUNK_EVERY_S: f64 = 1.0;

/// Writes `flight.mcap` through a run.
pub struct McapRecorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    tf: u16,
    events: u16,
    poses: Vec<u16>,
    samples: Vec<u16>,
    frames: Vec<String>,
    buffer: Vec<u8>,
    sequence: u32,
    last_chunk_s: f64,
}

/// The recording's channel ids.
struct Channels {
    map: u16,
    vehicles: u16,
    tf: u16,
    events: u16,
    poses: Vec<u16>,
    samples: Vec<u16>,
}

/// Adds every schema and channel of a recording of `n` vehicles.
fn open_channels(writer: &mut mcap::Writer<BufWriter<File>>, n: u32) -> Result<Channels, mcap::McapError> {
    let no_metadata = BTreeMap::new();
    let mut channel = |topic: &str, name: &str, schema: &str| {
        let id = writer.add_schema(name, "jsonschema", schema.as_bytes())?;
        writer.add_channel(id, topic, "json", &no_metadata)
    };
    let scene = foxglove::scene_update_schema();
    let map = channel(topics::MAP, "foxglove.SceneUpdate", &scene)?;
    let vehicles = channel(topics::VEHICLES, "foxglove.SceneUpdate", &scene)?;
    let tf = channel(
        topics::TF,
        "foxglove.FrameTransforms",
        &foxglove::frame_transforms_schema(),
    )?;
    let events = channel(topics::EVENTS, "foxglove.Log", &foxglove::log_schema())?;
    let (pose_schema, sample_schema) = (
        foxglove::pose_in_frame_schema(),
        foxglove::vehicle_sample_schema(),
    );
    let mut poses = Vec::with_capacity(n as usize);
    let mut samples = Vec::with_capacity(n as usize);
    for id in 0..n {
        poses.push(channel(&pose_topic(id), "foxglove.PoseInFrame", &pose_schema)?);
        samples.push(channel(
            &sample_topic(id),
            "urban_swarm.VehicleSample",
            &sample_schema,
        )?);
    }
    Ok(Channels {
        map,
        vehicles,
        tf,
        events,
        poses,
        samples,
    })
}

fn mcap_error(path: &Path, e: mcap::McapError) -> RecorderError {
    RecorderError::Mcap {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

impl McapRecorder {
    /// Creates `dir/flight.mcap` with its channels, the static scene of `scenario` on `map`
    /// with the planned `references` (by vehicle id), and the scenario attached.
    pub fn create(
        dir: &Path,
        scenario: &Scenario,
        map: &Map,
        references: &[Option<ReferencePath>],
    ) -> Result<McapRecorder, RecorderError> {
        let path = dir.join(MCAP_FILE);
        let file = File::create(&path).map_err(|source| RecorderError::Io {
            path: path.clone(),
            source,
        })?;
        let err = |e| mcap_error(&path, e);
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .profile("")
            .create(BufWriter::new(file))
            .map_err(err)?;
        let channels = open_channels(&mut writer, scenario.vehicles.count).map_err(err)?;
        let scenario_toml = toml::to_string(scenario).unwrap_or_default();
        writer
            .attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: "scenario.toml".into(),
                media_type: "application/toml".into(),
                data: scenario_toml.into_bytes().into(),
            })
            .map_err(err)?;
        let Channels {
            map: map_channel,
            vehicles: vehicles_channel,
            tf,
            events,
            poses,
            samples,
        } = channels;
        let mut recorder = McapRecorder {
            path: path.clone(),
            writer,
            tf,
            events,
            poses,
            samples,
            frames: (0..scenario.vehicles.count).map(vehicle_frame).collect(),
            buffer: Vec::with_capacity(4096),
            sequence: 0,
            last_chunk_s: 0.0,
        };
        let map_scene = map_scene(scenario, map, references);
        recorder.write_json(map_channel, 0.0, &map_scene)?;
        let bodies = vehicle_scene(scenario);
        recorder.write_json(vehicles_channel, 0.0, &bodies)?;
        Ok(recorder)
    }

    fn write_json(
        &mut self,
        channel: u16,
        time_s: f64,
        value: &impl serde::Serialize,
    ) -> Result<(), RecorderError> {
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, value)?;
        self.sequence = self.sequence.wrapping_add(1);
        let ns = foxglove::nanoseconds(time_s);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        let path = &self.path;
        self.writer
            .write_to_known_channel(&header, &self.buffer)
            .map_err(|e| mcap_error(path, e))
    }

    /// Records one tick: every vehicle's transform (one message), pose and sample.
    pub fn record_tick(&mut self, time_s: f64, samples: &[TelemetrySample]) -> Result<(), RecorderError> {
        if samples.is_empty() {
            return Ok(());
        }
        let timestamp = Time::from_s(time_s);
        for s in samples {
            let (Some(&pose_channel), Some(&sample_channel)) =
                (self.poses.get(s.id as usize), self.samples.get(s.id as usize))
            else {
                continue;
            };
            let pose = Pose {
                position: s.position_m.into(),
                orientation: Quaternion::from_euler(s.attitude_rad),
            };
            self.write_json(
                pose_channel,
                time_s,
                &PoseInFrame {
                    timestamp,
                    frame_id: WORLD_FRAME,
                    pose,
                },
            )?;
            let error_m = (0..3)
                .map(|k| (s.position_m[k] - s.reference_m[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            self.write_json(
                sample_channel,
                time_s,
                &VehicleSample {
                    timestamp,
                    id: s.id,
                    velocity_mps: s.velocity_mps.into(),
                    speed_mps: s.velocity_mps[0].hypot(s.velocity_mps[1]) as f32,
                    attitude_rad: s.attitude_rad.into(),
                    reference_m: s.reference_m.into(),
                    tracking_error_m: error_m as f32,
                    mode: mode_name(s.mode),
                },
            )?;
        }
        let frames = std::mem::take(&mut self.frames);
        let result = self.write_json(
            self.tf,
            time_s,
            &VehicleTransforms {
                timestamp,
                parent_frame_id: WORLD_FRAME,
                samples,
                frames: &frames,
            },
        );
        self.frames = frames;
        result?;
        if time_s - self.last_chunk_s >= CHUNK_EVERY_S {
            self.last_chunk_s = time_s;
            let path = &self.path;
            self.writer.flush().map_err(|e| mcap_error(path, e))?;
        }
        Ok(())
    }

    /// Records one event as a log message.
    pub fn record_event(&mut self, e: &Event) -> Result<(), RecorderError> {
        let level = match e.kind {
            EventKind::VehicleCollision
            | EventKind::BuildingCollision
            | EventKind::GroundCollision
            | EventKind::ObstacleCollision => foxglove::LOG_ERROR,
            EventKind::Conflict | EventKind::Lost | EventKind::Kill => foxglove::LOG_WARNING,
            _ => foxglove::LOG_INFO,
        };
        let mut message = format!("{} vehicle {}", e.kind.as_str(), e.vehicle);
        if let Some(o) = e.other {
            message.push_str(&format!(" other {o}"));
        }
        if let Some(v) = e.value_m {
            message.push_str(&format!(" value {v:.4} m"));
        }
        if !e.detail.is_empty() {
            message.push_str(": ");
            message.push_str(&e.detail);
        }
        let channel = self.events;
        self.write_json(
            channel,
            e.time_s,
            &Log {
                timestamp: Time::from_s(e.time_s),
                level,
                message: &message,
                name: e.kind.as_str(),
                file: "",
                line: 0,
            },
        )
    }

    /// Attaches the summary and writes the file's index and footer.
    pub fn finish(mut self, summary: &RunSummary) -> Result<PathBuf, RecorderError> {
        let text = serde_json::to_string_pretty(summary)?;
        let ns = foxglove::nanoseconds(summary.sim_s);
        let path = self.path.clone();
        let err = |e| mcap_error(&path, e);
        self.writer
            .attach(&mcap::Attachment {
                log_time: ns,
                create_time: ns,
                name: "summary.json".into(),
                media_type: "application/json".into(),
                data: text.into_bytes().into(),
            })
            .map_err(err)?;
        self.writer.finish().map_err(err)?;
        Ok(path)
    }
}

fn colour(rgb: [f64; 3], a: f64) -> serde_json::Value {
    json!({"r": rgb[0], "g": rgb[1], "b": rgb[2], "a": a})
}

fn point(x: f64, y: f64, z: f64) -> serde_json::Value {
    json!({"x": x, "y": y, "z": z})
}

fn identity_pose() -> serde_json::Value {
    json!({"position": point(0.0, 0.0, 0.0), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
}

fn entity(id: &str, frame: &str, locked: bool) -> serde_json::Value {
    json!({
        "timestamp": {"sec": 0, "nsec": 0}, "frame_id": frame, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": locked, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": []
    })
}

/// The buildings (walls as triangles, roof as a fan when the footprint is convex, its outline
/// always), the cells (outlines; a team's designated cells filled in its colour), the map's
/// bounds and each vehicle's planned reference.
fn map_scene(s: &Scenario, map: &Map, references: &[Option<ReferencePath>]) -> serde_json::Value {
    let mut entities = building_entities(map);
    let g = &s.cells;
    let mut cells = entity("cells", WORLD_FRAME, false);
    let mut outlines = Vec::new();
    for cell in 1..=g.count() {
        let Some(c) = g.center_m(cell) else { continue };
        let h = g.size_m / 2.0;
        let square: Vec<_> = [[-h, -h], [h, -h], [h, h], [-h, h]]
            .iter()
            .map(|d| point(c[0] + d[0], c[1] + d[1], 0.05))
            .collect();
        outlines.push(
            json!({"type": 1, "pose": identity_pose(), "thickness": 0.1, "scale_invariant": false,
            "points": square, "color": colour([0.5, 0.5, 0.5], 0.6)}),
        );
    }
    let mut designated = Vec::new();
    for (t, team) in s.teams.iter().enumerate() {
        for &cell in &team.cells {
            let Some(c) = g.center_m(cell) else { continue };
            designated.push(json!({"pose": {"position": point(c[0], c[1], 0.05), "orientation": Quaternion::IDENTITY},
                "size": point(g.size_m * 0.9, g.size_m * 0.9, 0.1), "color": colour(TEAM_RGB[t % TEAM_RGB.len()], 0.35)}));
        }
    }
    cells["lines"] = json!(outlines);
    cells["cubes"] = json!(designated);
    entities.push(cells);
    let (lo, hi) = (s.map.min_m, s.map.max_m);
    let mut bounds = entity("bounds", WORLD_FRAME, false);
    let corners: Vec<_> = [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]
        .iter()
        .map(|c| point(c[0], c[1], 0.0))
        .collect();
    bounds["lines"] = json!([{"type": 1, "pose": identity_pose(), "thickness": 0.3, "scale_invariant": false,
        "points": corners, "color": colour([0.0, 0.0, 0.0], 0.8)}]);
    entities.push(bounds);
    for (id, r) in references.iter().enumerate() {
        let Some(r) = r else { continue };
        let team = s.team_of(id as u32).map_or(0, |(t, _)| t);
        let mut e = entity(&format!("plan/{id}"), WORLD_FRAME, false);
        // A point every second keeps the strip light; the reference is smooth between them.
        let every = ((1.0 / r.step_s).round() as usize).max(1);
        let mut pts: Vec<_> = r
            .positions_m
            .iter()
            .step_by(every)
            .map(|p| point(p[0], p[1], p[2]))
            .collect();
        if let Some(last) = r.positions_m.last() {
            pts.push(point(last[0], last[1], last[2]));
        }
        e["lines"] = json!([{"type": 0, "pose": identity_pose(), "thickness": 0.2, "scale_invariant": false,
            "points": pts, "color": colour(TEAM_RGB[team % TEAM_RGB.len()], 0.5)}]);
        entities.push(e);
    }
    json!({"deletions": [], "entities": entities})
}

/// One entity per building: walls as triangles, the roof as a fan when the footprint is convex,
/// its outline always.
fn building_entities(map: &Map) -> Vec<serde_json::Value> {
    let grey = [0.62, 0.62, 0.66];
    let mut entities = Vec::with_capacity(map.buildings.len());
    for (k, b) in map.buildings.iter().enumerate() {
        let mut e = entity(&format!("building/{k}/{}", b.name), WORLD_FRAME, false);
        let fp = &b.footprint_m;
        let mut tris = Vec::new();
        for i in 0..fp.len() {
            let (a, c) = (fp[i], fp[(i + 1) % fp.len()]);
            for (p, up) in [(a, 0.0), (c, 0.0), (c, 1.0), (a, 0.0), (c, 1.0), (a, 1.0)] {
                tris.push(point(p[0], p[1], up * b.height_m));
            }
        }
        if convex(fp) {
            for i in 1..fp.len().saturating_sub(1) {
                for p in [fp[0], fp[i], fp[i + 1]] {
                    tris.push(point(p[0], p[1], b.height_m));
                }
            }
        }
        e["triangles"] = json!([{"pose": identity_pose(), "points": tris, "color": colour(grey, 0.9)}]);
        let outline: Vec<_> = fp.iter().map(|p| point(p[0], p[1], b.height_m)).collect();
        e["lines"] = json!([{"type": 1, "pose": identity_pose(), "thickness": 0.15, "scale_invariant": false,
            "points": outline, "color": colour([0.25, 0.25, 0.3], 1.0)}]);
        entities.push(e);
    }
    entities
}

/// Each vehicle as a sphere of its radius in its team's colour with its id above it, locked to
/// its frame so that `/tf` alone moves it.
fn vehicle_scene(s: &Scenario) -> serde_json::Value {
    let d = 2.0 * s.vehicles.radius_m;
    let entities: Vec<_> = (0..s.vehicles.count)
        .map(|id| {
            let team = s.team_of(id).map_or(0, |(t, _)| t);
            let mut e = entity(&format!("uav/{id}"), &vehicle_frame(id), true);
            e["spheres"] = json!([{"pose": identity_pose(), "size": point(d, d, d),
                "color": colour(TEAM_RGB[team % TEAM_RGB.len()], 0.9)}]);
            e["texts"] = json!([{"pose": {"position": point(0.0, 0.0, d), "orientation": Quaternion::IDENTITY},
                "billboard": true, "font_size": 14.0, "scale_invariant": true,
                "color": colour([0.0, 0.0, 0.0], 1.0), "text": id.to_string()}]);
            e
        })
        .collect();
    json!({"deletions": [], "entities": entities})
}

/// Whether a polygon's turns all go the same way.
fn convex(fp: &[[f64; 2]]) -> bool {
    let n = fp.len();
    let mut sign = 0.0_f64;
    for i in 0..n {
        let (a, b, c) = (fp[i], fp[(i + 1) % n], fp[(i + 2) % n]);
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cross.abs() < 1e-12 {
            continue;
        }
        if sign == 0.0 {
            sign = cross.signum();
        } else if cross.signum() != sign {
            return false;
        }
    }
    true
}
