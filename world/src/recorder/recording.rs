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

use config::wire::{PredictionSample, TelemetrySample};
use config::{Map, ReferencePath, Scenario};

use super::foxglove::{
    self, Log, Pose, PoseInFrame, Quaternion, Separation, Solve, Time, VehicleSample, VehicleTransforms,
};
use super::scene::{map_scene, obstacle_entity, prediction_scene, vehicle_scene};
use super::{RecorderError, RunSummary, mode_name};
use crate::events::{Event, EventKind};
use crate::live::{LiveChannel, LiveServer};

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
    /// Each vehicle's predicted trajectory at its latest solve (`foxglove.SceneUpdate`).
    pub const PREDICTIONS: &str = "/scene/predictions";
    /// The unmapped obstacles where they are, at 10 Hz (`foxglove.SceneUpdate`).
    pub const OBSTACLES: &str = "/scene/obstacles";
    /// The smallest separation between any two vehicles, each tick (`urban_swarm.Separation`).
    pub const SEPARATION: &str = "/referee/separation";
}

/// Vehicle `id`'s pose topic (`foxglove.PoseInFrame`, each tick).
pub fn pose_topic(id: u32) -> String {
    format!("/uav/{id}/pose")
}

/// Vehicle `id`'s sample topic (`urban_swarm.VehicleSample`, each tick).
pub fn sample_topic(id: u32) -> String {
    format!("/uav/{id}/state")
}

/// Vehicle `id`'s solve topic (`urban_swarm.Solve`, each solve).
pub fn solve_topic(id: u32) -> String {
    format!("/uav/{id}/solve")
}

/// Vehicle `id`'s frame.
pub fn vehicle_frame(id: u32) -> String {
    format!("uav_{id}")
}

/// Writes each vehicle's `/uav/<id>/state` sample every this many ticks (10 Hz at 20 ms ticks):
/// enough for plots, and the pose every tick carries the motion.
pub const SAMPLE_EVERY_TICKS: u64 = 5;

/// Closes a chunk at least this often (simulated seconds).
const CHUNK_EVERY_S: f64 = 1.0;

/// Writes `flight.mcap` through a run.
pub struct McapRecorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: Channels,
    /// Each vehicle's team, for its colour.
    teams: Vec<usize>,
    frames: Vec<String>,
    buffer: Vec<u8>,
    sequence: u32,
    last_chunk_s: f64,
    /// The live view (`--live`), fed every message the file gets.
    live: Option<LiveServer>,
}

/// The recording's channel ids.
struct Channels {
    map: u16,
    vehicles: u16,
    tf: u16,
    events: u16,
    poses: Vec<u16>,
    samples: Vec<u16>,
    predictions: u16,
    obstacles: u16,
    separation: u16,
    solves: Vec<u16>,
}

/// Adds every schema and channel of a recording of `n` vehicles.
/// Returns their ids and every channel as the live view advertises it.
fn open_channels(
    writer: &mut mcap::Writer<BufWriter<File>>,
    n: u32,
) -> Result<(Channels, Vec<LiveChannel>), mcap::McapError> {
    let no_metadata = BTreeMap::new();
    let mut advertised = Vec::new();
    let mut channel = |topic: &str, name: &str, schema: &str| {
        let schema_id = writer.add_schema(name, "jsonschema", schema.as_bytes())?;
        let id = writer.add_channel(schema_id, topic, "json", &no_metadata)?;
        advertised.push(LiveChannel {
            id: u32::from(id),
            topic: topic.to_string(),
            schema_name: name.to_string(),
            schema: schema.to_string(),
            latched: topic.starts_with("/scene/"),
        });
        Ok::<u16, mcap::McapError>(id)
    };
    use foxglove::published;
    let scene = published::SCENE_UPDATE;
    let map = channel(topics::MAP, "foxglove.SceneUpdate", scene)?;
    let vehicles = channel(topics::VEHICLES, "foxglove.SceneUpdate", scene)?;
    let tf = channel(
        topics::TF,
        "foxglove.FrameTransforms",
        published::FRAME_TRANSFORMS,
    )?;
    let events = channel(topics::EVENTS, "foxglove.Log", published::LOG)?;
    let (pose_schema, sample_schema) = (published::POSE_IN_FRAME, foxglove::vehicle_sample_schema());
    let predictions = channel(topics::PREDICTIONS, "foxglove.SceneUpdate", scene)?;
    let obstacles = channel(topics::OBSTACLES, "foxglove.SceneUpdate", scene)?;
    let separation = channel(
        topics::SEPARATION,
        "urban_swarm.Separation",
        &foxglove::separation_schema(),
    )?;
    let solve_schema = foxglove::solve_schema();
    let mut poses = Vec::with_capacity(n as usize);
    let mut samples = Vec::with_capacity(n as usize);
    let mut solves = Vec::with_capacity(n as usize);
    for id in 0..n {
        poses.push(channel(&pose_topic(id), "foxglove.PoseInFrame", pose_schema)?);
        samples.push(channel(
            &sample_topic(id),
            "urban_swarm.VehicleSample",
            &sample_schema,
        )?);
        solves.push(channel(&solve_topic(id), "urban_swarm.Solve", &solve_schema)?);
    }
    let channels = Channels {
        map,
        vehicles,
        tf,
        events,
        poses,
        samples,
        predictions,
        obstacles,
        separation,
        solves,
    };
    Ok((channels, advertised))
}

fn mcap_error(path: &Path, e: mcap::McapError) -> RecorderError {
    RecorderError::Mcap {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

impl McapRecorder {
    /// Creates `dir/flight.mcap` with its channels, the static scene of `scenario` on `map`
    /// with the planned `references` (by vehicle id), and the scenario attached; with `live`,
    /// also serves every channel to Foxglove on that address.
    pub fn create(
        dir: &Path,
        scenario: &Scenario,
        map: &Map,
        references: &[Option<ReferencePath>],
        live: Option<&str>,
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
        let (channels, advertised) = open_channels(&mut writer, scenario.vehicles.count).map_err(err)?;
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
        let live = match live {
            Some(address) => Some(LiveServer::start(address, advertised)?),
            None => None,
        };
        let (map_channel, vehicles_channel) = (channels.map, channels.vehicles);
        let mut recorder = McapRecorder {
            path: path.clone(),
            writer,
            channels,
            teams: (0..scenario.vehicles.count)
                .map(|id| scenario.team_of(id).map_or(0, |(t, _)| t))
                .collect(),
            frames: (0..scenario.vehicles.count).map(vehicle_frame).collect(),
            buffer: Vec::with_capacity(4096),
            sequence: 0,
            last_chunk_s: 0.0,
            live,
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
            .map_err(|e| mcap_error(path, e))?;
        if let Some(live) = &self.live {
            live.publish(u32::from(channel), ns, &self.buffer);
        }
        Ok(())
    }

    /// The live view's address, if it serves one.
    pub fn live_address(&self) -> Option<std::net::SocketAddr> {
        self.live.as_ref().map(LiveServer::address)
    }

    /// Records one tick: every vehicle's transform (one message), pose and sample, and the
    /// tick's smallest `separation` (m, and the pair) as the referee judged it.
    pub fn record_tick(
        &mut self,
        time_s: f64,
        samples: &[TelemetrySample],
        separation: Option<(f64, [u32; 2])>,
    ) -> Result<(), RecorderError> {
        if samples.is_empty() {
            return Ok(());
        }
        let timestamp = Time::from_s(time_s);
        for s in samples {
            let (Some(&pose_channel), Some(&sample_channel)) = (
                self.channels.poses.get(s.id as usize),
                self.channels.samples.get(s.id as usize),
            ) else {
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
            if !s.tick.is_multiple_of(SAMPLE_EVERY_TICKS) {
                continue;
            }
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
        if let Some((min_separation_m, pair)) = separation {
            let channel = self.channels.separation;
            self.write_json(
                channel,
                time_s,
                &Separation {
                    timestamp,
                    min_separation_m: min_separation_m as f32,
                    pair,
                },
            )?;
        }
        let frames = std::mem::take(&mut self.frames);
        let result = self.write_json(
            self.channels.tf,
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

    /// Records one solve: the predicted trajectory as a scene entity (replacing the vehicle's
    /// previous one) and the solve's figures.
    pub fn record_prediction(&mut self, p: &PredictionSample) -> Result<(), RecorderError> {
        let (Some(&solve_channel), Some(&team)) = (
            self.channels.solves.get(p.id as usize),
            self.teams.get(p.id as usize),
        ) else {
            return Ok(());
        };
        let update = prediction_scene(p, team);
        let channel = self.channels.predictions;
        self.write_json(channel, p.time_s, &update)?;
        let exit = config::wire::SOLVE_EXITS
            .get(p.exit as usize)
            .copied()
            .unwrap_or("unknown");
        self.write_json(
            solve_channel,
            p.time_s,
            &Solve {
                timestamp: Time::from_s(p.time_s),
                id: p.id,
                solve_time_ms: p.solve_time_ns as f64 / 1e6,
                iterations: p.iterations,
                exit,
                neighbours: p.neighbours,
            },
        )
    }

    /// Records where the unmapped obstacles are at tick `tick` (every
    /// [`SAMPLE_EVERY_TICKS`]th tick, when there are any): each lives 0.25 s unless renewed, so
    /// one that has gone vanishes from the view.
    pub fn record_obstacles<'a>(
        &mut self,
        tick: u64,
        time_s: f64,
        solids: impl Iterator<Item = (u32, config::obstacles::Solid, &'a str)>,
    ) -> Result<(), RecorderError> {
        if !tick.is_multiple_of(SAMPLE_EVERY_TICKS) {
            return Ok(());
        }
        let entities: Vec<_> = solids
            .map(|(k, solid, name)| obstacle_entity(k, &solid, name, time_s))
            .collect();
        if entities.is_empty() {
            return Ok(());
        }
        let channel = self.channels.obstacles;
        self.write_json(
            channel,
            time_s,
            &serde_json::json!({"deletions": [], "entities": entities}),
        )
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
        let channel = self.channels.events;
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
        if let Some(live) = &self.live {
            // A figure for the user, not a result: the flight never depends on the viewers.
            eprintln!(
                "live view on {}: {} viewer(s), {} message(s) dropped for slow viewers",
                live.address(),
                live.viewers(),
                live.dropped()
            );
        }
        Ok(path)
    }
}
