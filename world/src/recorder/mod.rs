//! The flight recorder: `flight.csv` (one row per agent per telemetry sample), `events.csv`
//! and `summary.json` of a run, and `agents.csv` at its end ([`agents`]).
//!
//! The CSV files are written as the run goes, through buffers flushed every
//! [`FLUSH_EVERY_ROWS`] rows and at the end, so an interrupted run still leaves a readable
//! log. Floats are written with four decimals, so the same run gives the same bytes. The
//! summary is written to a temporary file and renamed, so a reader never sees half of it.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use config::Scenario;
use config::scenario::ClockMode;
use config::wire::{TelemetrySample, VehicleMode};
use serde::Serialize;
use thiserror::Error;

mod agents;
mod counts;
pub mod foxglove;
pub mod recording;
mod scene;

pub use agents::{AGENTS_HEADER, AgentRow, agent_table, per_thousand, write_agent_table};
pub use counts::{SafetyCauses, SolveExits};

use crate::events::Event;
use crate::referee::RefereeSummary;

/// Rows written between two flushes of a CSV buffer.
pub const FLUSH_EVERY_ROWS: usize = 256;

/// Header of `flight.csv`.
pub const FLIGHT_HEADER: &str = "time_s,id,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad,ref_x_m,ref_y_m,ref_z_m,mode,safety";

/// Header of `events.csv`.
pub const EVENTS_HEADER: &str = "time_s,kind,vehicle,other,value_m,detail";

/// A failure to write the run's files.
#[derive(Debug, Error)]
pub enum RecorderError {
    /// A file could not be created, written or renamed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The summary could not be serialised.
    #[error("summary.json: {0}")]
    Json(#[from] serde_json::Error),
    /// The live view could not start.
    #[error(transparent)]
    Live(#[from] crate::live::LiveError),
    /// The MCAP writer refused a record.
    #[error("{path}: {reason}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's reason.
        reason: String,
    },
}

/// Percentiles of the replanner's solve time (ms).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SolveTimes {
    /// Median (ms).
    pub p50: f64,
    /// 99th percentile (ms).
    pub p99: f64,
    /// Largest (ms).
    pub max: f64,
}

/// The replanner's iterations per solve, inner iterations of every outer one added up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SolveIterations {
    /// Median.
    pub p50: u32,
    /// 99th percentile.
    pub p99: u32,
    /// Largest.
    pub max: u32,
    /// Mean (0 without solves).
    pub mean: f64,
}

/// Radio message counts over all agents.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct MessageCounts {
    /// Broadcasts sent.
    pub sent: u64,
    /// Broadcasts accepted from neighbours in range.
    pub received: u64,
    /// Broadcasts heard on a subscribed radio cell from a sender beyond the sensing range
    /// (the cells are coarser than the range), so not delivered.
    pub out_of_range: u64,
    /// Broadcasts lost to the radio model's impairments or a full receive buffer.
    pub lost: u64,
    /// Broadcasts rejected as malformed, per reason.
    pub rejected: RejectedCounts,
}

/// How late wall-clock agents started their steps (ms); zero in lockstep.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LoopLateness {
    /// The worst agent's 99th percentile.
    pub p99: f64,
    /// The latest start of any agent.
    pub max: f64,
}

/// Received states refused by the agents' checks, in total and per reason
/// ([`config::wire::REJECTION_REASONS`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct RejectedCounts {
    /// Every refusal.
    pub total: u64,
    /// A value was NaN or infinite.
    pub not_finite: u64,
    /// The sender id was the receiver's own or no vehicle's.
    pub bad_id: u64,
    /// The position lay outside the map.
    pub outside_map: u64,
    /// The speed was beyond the vehicle's limits.
    pub too_fast: u64,
    /// The position was not in the radio cell of the service it came on.
    pub wrong_service: u64,
    /// An older or repeated broadcast of a sender already heard (sequence going backwards).
    pub replayed: u64,
    /// A tick from the future, or a time that does not match its tick.
    pub bad_time: u64,
}

impl RejectedCounts {
    /// Adds one agent's per-reason counts.
    pub fn add(&mut self, per_reason: &[u32; config::wire::REJECTION_KINDS]) {
        let [a, b, c, d, e, f, g] = per_reason.map(u64::from);
        self.not_finite += a;
        self.bad_id += b;
        self.outside_map += c;
        self.too_fast += d;
        self.wrong_service += e;
        self.replayed += f;
        self.bad_time += g;
        self.total += a + b + c + d + e + f + g;
    }
}

/// The contents of `summary.json` (DESIGN §7); figures that do not exist (no pair ever
/// seen, no building near) are `null`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// "lockstep" or "wall".
    pub clock: String,
    /// Broadcast period (ms).
    pub broadcast_ms: u32,
    /// Sensing range (m).
    pub sensing_m: f64,
    /// Vehicles in the run.
    pub agents: u32,
    /// Vehicles that reached their designated point.
    pub arrived: u32,
    /// Vehicles declared lost.
    pub lost: u32,
    /// Designated cells reached by their live holder.
    pub cells_covered: u32,
    /// Vehicle–vehicle collision encounters.
    pub vehicle_collisions: u32,
    /// Vehicle–building collision encounters.
    pub building_collisions: u32,
    /// Vehicle–ground collision encounters (centre lower than the radius).
    pub ground_collisions: u32,
    /// Lowest altitude of a vehicle centre (m).
    pub min_altitude_m: Option<f64>,
    /// Encounters closer than σ_min.
    pub conflicts: u32,
    /// Smallest centre distance between two vehicles (m).
    pub min_separation_m: Option<f64>,
    /// Smallest clearance from a building (m).
    pub min_building_clearance_m: Option<f64>,
    /// Vehicles that met an unmapped obstacle or entered a threat's keep-out.
    pub obstacle_collisions: u32,
    /// Smallest vehicle-surface distance to an unmapped obstacle or threat (m); null without any.
    pub min_threat_clearance_m: Option<f64>,
    /// Global replans around sensed obstacles.
    pub replans: u32,
    /// The mob at corridor mouths (docs/COORDINATION.md).
    pub mob: crate::mob::MobSummary,
    /// Time all surviving vehicles had arrived, or the end of the run (s).
    pub mission_time_s: f64,
    /// Mean distance from the reference (m).
    pub tracking_error_mean_m: f64,
    /// Largest distance from the reference (m).
    pub tracking_error_max_m: f64,
    /// Replanner solve times (wall clock: with 16 vehicles on 2 cores, mostly waiting).
    pub mpc_solve_ms: SolveTimes,
    /// Replanner solve times in CPU time of the vehicle's thread: what a solve costs.
    pub mpc_solve_cpu_ms: SolveTimes,
    /// Replanner iterations per solve.
    pub mpc_iterations: SolveIterations,
    /// Replanner solves by how they stopped.
    pub mpc_solves: SolveExits,
    /// Control steps at which a safety filter changed the commanded acceleration, all vehicles.
    pub safety_interventions: u64,
    /// Control steps flown, all vehicles.
    pub control_steps: u64,
    /// `safety_interventions` per 1 000 `control_steps`; null without steps.
    pub safety_interventions_per_1000_steps: Option<f64>,
    /// `safety_interventions` by what the command would have broken.
    pub safety_causes: SafetyCauses,
    /// Radio messages.
    pub messages: MessageCounts,
    /// Wall-clock steps that missed their deadline.
    pub deadline_misses: u64,
    /// Wall clock: how late the agents' steps started against their schedule (ms).
    pub loop_late_ms: LoopLateness,
    /// Simulated time (s).
    pub sim_s: f64,
    /// Lockstep: the windows of ticks the world issued (one per tick under the per-tick
    /// barrier; docs/ARCHITECTURE.md). Wall mode: the world's ticks.
    pub clock_windows: u64,
    /// Wall time from the world's start to every agent joined, planning included (s): the
    /// cost of starting the swarm, part of `wall_s`.
    pub join_s: f64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Whether the run was stopped before the mission ended.
    pub interrupted: bool,
}

impl RunSummary {
    /// The scenario's and the referee's figures; solve times, messages and times are zero
    /// for the caller to fill in.
    pub fn new(scenario: &Scenario, referee: &RefereeSummary, cells_covered: u32) -> RunSummary {
        let finite = |v: f64| v.is_finite().then_some(v);
        RunSummary {
            scenario: scenario.name.clone(),
            seed: scenario.seed,
            clock: match scenario.clock.mode {
                ClockMode::Lockstep => "lockstep".into(),
                ClockMode::Wall => "wall".into(),
            },
            broadcast_ms: scenario.radio.broadcast_period_ms,
            sensing_m: scenario.radio.sensing_range_m,
            agents: referee.agents,
            arrived: referee.arrived,
            lost: referee.lost,
            cells_covered,
            vehicle_collisions: referee.vehicle_collisions,
            building_collisions: referee.building_collisions,
            ground_collisions: referee.ground_collisions,
            min_altitude_m: finite(referee.min_altitude_m),
            conflicts: referee.conflicts,
            min_separation_m: finite(referee.min_separation_m),
            min_building_clearance_m: finite(referee.min_building_clearance_m),
            obstacle_collisions: referee.obstacle_collisions,
            min_threat_clearance_m: finite(referee.min_threat_clearance_m),
            replans: 0,
            mob: crate::mob::MobSummary::default(),
            mission_time_s: referee.mission_time_s,
            tracking_error_mean_m: referee.tracking_error_mean_m,
            tracking_error_max_m: referee.tracking_error_max_m,
            mpc_solve_ms: SolveTimes::default(),
            mpc_solve_cpu_ms: SolveTimes::default(),
            mpc_iterations: SolveIterations::default(),
            mpc_solves: SolveExits::default(),
            safety_interventions: 0,
            control_steps: 0,
            safety_interventions_per_1000_steps: None,
            safety_causes: SafetyCauses::default(),
            messages: MessageCounts::default(),
            deadline_misses: 0,
            loop_late_ms: LoopLateness::default(),
            sim_s: 0.0,
            clock_windows: 0,
            join_s: 0.0,
            wall_s: 0.0,
            interrupted: false,
        }
    }
}

/// Name of a vehicle mode in `flight.csv`.
pub fn mode_name(mode: u32) -> &'static str {
    match VehicleMode::from_wire(mode) {
        Some(VehicleMode::Cruise) => "cruise",
        Some(VehicleMode::Arrived) => "arrived",
        Some(VehicleMode::Holding) => "holding",
        None => "unknown",
    }
}

/// Bytes buffered per CSV file between flushes.
const BUFFER_BYTES: usize = 1 << 20;

struct CsvFile {
    path: PathBuf,
    out: BufWriter<File>,
    pending_rows: usize,
}

impl CsvFile {
    fn create(path: PathBuf, header: &str) -> Result<CsvFile, RecorderError> {
        let file = File::create(&path).map_err(|source| RecorderError::Io {
            path: path.clone(),
            source,
        })?;
        let mut csv = CsvFile {
            path,
            // Far larger than FLUSH_EVERY_ROWS rows, so the buffer never spills on its own in
            // the middle of a row: the file only ever grows by whole rows, and a process killed
            // at any moment leaves a log whose every line is complete.
            out: BufWriter::with_capacity(BUFFER_BYTES, file),
            pending_rows: 0,
        };
        csv.io(|out| writeln!(out, "{header}"))?;
        csv.flush()?;
        Ok(csv)
    }

    fn io(
        &mut self,
        f: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
    ) -> Result<(), RecorderError> {
        f(&mut self.out).map_err(|source| RecorderError::Io {
            path: self.path.clone(),
            source,
        })
    }

    fn row_done(&mut self) -> Result<(), RecorderError> {
        self.pending_rows += 1;
        if self.pending_rows >= FLUSH_EVERY_ROWS {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), RecorderError> {
        self.pending_rows = 0;
        self.io(|out| out.flush())
    }
}

/// Writes a run's `flight.csv`, `events.csv` and `summary.json` into one directory.
pub struct FlightRecorder {
    dir: PathBuf,
    flight: CsvFile,
    events: CsvFile,
    flight_rows: u64,
    event_rows: u64,
}

impl FlightRecorder {
    /// Creates `dir` if needed and starts both CSV files with their headers.
    pub fn create(dir: &Path) -> Result<FlightRecorder, RecorderError> {
        std::fs::create_dir_all(dir).map_err(|source| RecorderError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(FlightRecorder {
            dir: dir.to_path_buf(),
            flight: CsvFile::create(dir.join("flight.csv"), FLIGHT_HEADER)?,
            events: CsvFile::create(dir.join("events.csv"), EVENTS_HEADER)?,
            flight_rows: 0,
            event_rows: 0,
        })
    }

    /// Appends one telemetry sample to `flight.csv`.
    pub fn record_sample(&mut self, s: &TelemetrySample) -> Result<(), RecorderError> {
        let (p, v, a, r) = (s.position_m, s.velocity_mps, s.attitude_rad, s.reference_m);
        self.flight.io(|out| {
            writeln!(
                out,
                "{:.4},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{},{}",
                s.time_s,
                s.id,
                p[0],
                p[1],
                p[2],
                v[0],
                v[1],
                v[2],
                a[0],
                a[1],
                a[2],
                r[0],
                r[1],
                r[2],
                mode_name(s.mode),
                s.safety
            )
        })?;
        self.flight_rows += 1;
        self.flight.row_done()
    }

    /// Appends one event to `events.csv`.
    pub fn record_event(&mut self, e: &Event) -> Result<(), RecorderError> {
        self.events.io(|out| {
            write!(out, "{:.4},{},{},", e.time_s, e.kind.as_str(), e.vehicle)?;
            if let Some(o) = e.other {
                write!(out, "{o}")?;
            }
            out.write_all(b",")?;
            if let Some(v) = e.value_m {
                write!(out, "{v:.4}")?;
            }
            out.write_all(b",")?;
            write_csv_text(out, &e.detail)?;
            out.write_all(b"\n")
        })?;
        self.event_rows += 1;
        self.events.row_done()
    }

    /// Rows written to `flight.csv` and `events.csv` so far.
    pub fn rows(&self) -> (u64, u64) {
        (self.flight_rows, self.event_rows)
    }

    /// Flushes both CSV files.
    pub fn flush(&mut self) -> Result<(), RecorderError> {
        self.flight.flush()?;
        self.events.flush()
    }

    /// Flushes the logs and writes `summary.json`; returns its path.
    pub fn finish(mut self, summary: &RunSummary) -> Result<PathBuf, RecorderError> {
        self.flush()?;
        write_summary(&self.dir, summary)
    }
}

/// Writes `dir/summary.json` through a temporary file and a rename; returns its path.
pub fn write_summary(dir: &Path, summary: &RunSummary) -> Result<PathBuf, RecorderError> {
    let path = dir.join("summary.json");
    let mut text = serde_json::to_string_pretty(summary)?;
    text.push('\n');
    plumbing::files::write_atomic(&path, text).map_err(|source| RecorderError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

/// Writes `dir/plan.json`, the plan the vehicles were briefed with; returns its path.
pub fn write_plan(dir: &Path, plan: &config::plan::PlanFile) -> Result<PathBuf, RecorderError> {
    let path = dir.join(config::plan::PLAN_FILE);
    plumbing::files::write_atomic(&path, plan.to_json()).map_err(|source| RecorderError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

/// Writes a CSV field, quoted when it holds a comma, a quote or a line break.
fn write_csv_text(out: &mut impl Write, text: &str) -> std::io::Result<()> {
    if text.contains([',', '"', '\n', '\r']) {
        write!(out, "\"{}\"", text.replace('"', "\"\""))
    } else {
        out.write_all(text.as_bytes())
    }
}
