//! The messages that cross process boundaries: fixed-size `repr(C)` types sent zero-copy.
//!
//! Field order puts 8-byte fields first so no type has hidden padding; a test pins every
//! size and alignment. Every type name carries a version so a mismatched peer cannot open
//! the service. Enumerations travel as `u32` so a malformed value is a checkable number,
//! never an invalid Rust enum.

use iceoryx2::prelude::ZeroCopySend;

/// What a vehicle is doing, as carried in [`VehicleState::mode`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum VehicleMode {
    /// Flying its reference path.
    Cruise = 0,
    /// Within the arrival radius of its designated point, holding there.
    Arrived = 1,
    /// Holding position because the world is gone.
    Holding = 2,
}

impl VehicleMode {
    /// Decodes a wire value; `None` for a value no peer should send.
    pub fn from_wire(value: u32) -> Option<VehicleMode> {
        match value {
            0 => Some(VehicleMode::Cruise),
            1 => Some(VehicleMode::Arrived),
            2 => Some(VehicleMode::Holding),
            _ => None,
        }
    }
}

/// Points of a vehicle's shared intent: its replanner's predicted positions ahead.
pub const INTENT_POINTS: usize = 4;

/// No corridor mouth ahead (`mouth_plan_s` < 0).
pub const NO_MOUTH: ([f32; 3], f32) = ([0.0; 3], -1.0);

/// An intent that says nothing (`intent_step_ms` = 0).
pub const NO_INTENT: [[f32; 3]; INTENT_POINTS] = [[0.0; 3]; INTENT_POINTS];

/// One vehicle's broadcast state on the radio (paper §III: position shared every 40 ms), with
/// its intent (paper §II-C, Fig. 2: "future intentions"): where its current plan puts it at
/// [`INTENT_POINTS`] instants `intent_step_ms` apart after `time_s`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::VehicleState@3")]
pub struct VehicleState {
    /// Broadcast sequence number of this sender, from 0.
    pub sequence: u64,
    /// Simulation tick at which the state was measured.
    pub tick: u64,
    /// Simulated time of the measurement (s).
    pub time_s: f64,
    /// Position (m, ENU).
    pub position_m: [f64; 3],
    /// Velocity (m/s, ENU).
    pub velocity_mps: [f64; 3],
    /// Sender's vehicle id.
    pub id: u32,
    /// A [`VehicleMode`] value.
    pub mode: u32,
    /// Planned positions at `time_s` + (k + 1) × `intent_step_ms` (m, ENU; single precision:
    /// millimetres over a 10 km map).
    pub intent_m: [[f32; 3]; INTENT_POINTS],
    /// Time between the intent's points (ms); 0: no intent (no plan yet, or not shared).
    pub intent_step_ms: u32,
    /// When the sender's plan from the world reaches its goal (s, simulated time; unchanged by
    /// pacing); negative: none (arrived, or no plan). Corridor coordination ranks by it.
    pub goal_plan_s: f32,
    /// The next corridor mouth on the sender's plan (m), if `mouth_plan_s` ≥ 0.
    pub mouth_m: [f32; 3],
    /// When the sender's reference enters that mouth: the plan from the world's time, delayed
    /// by the sender's pacing so far (s, simulated time); negative: no mouth ahead.
    pub mouth_plan_s: f32,
}

impl VehicleState {
    /// Vehicle `id`'s state at `tick` (`time_s`) that shares nothing beyond where it is and
    /// how it moves: no intent, no plan, no corridor mouth ahead; sequence 0, mode 0.
    pub fn plain(
        id: u32,
        tick: u64,
        time_s: f64,
        position_m: [f64; 3],
        velocity_mps: [f64; 3],
    ) -> VehicleState {
        VehicleState {
            sequence: 0,
            tick,
            time_s,
            position_m,
            velocity_mps,
            id,
            mode: 0,
            intent_m: NO_INTENT,
            intent_step_ms: 0,
            goal_plan_s: -1.0,
            mouth_m: NO_MOUTH.0,
            mouth_plan_s: NO_MOUTH.1,
        }
    }
}

/// Points of a [`PredictionSample`]: the replanner's predicted positions over its horizon.
pub const PREDICTION_POINTS: usize = 16;

/// One solve of a vehicle's replanner, for the recording (docs/VIEWING.md): its predicted
/// trajectory and how the solve went. Sent at each solve (the replan period), never per tick;
/// nothing in the flight depends on it.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::PredictionSample@1")]
pub struct PredictionSample {
    /// Simulation tick of the solve.
    pub tick: u64,
    /// Simulated time of the plan's first state (s).
    pub time_s: f64,
    /// Wall time of the solve (ns).
    pub solve_time_ns: u64,
    /// Time between the points (s).
    pub step_s: f64,
    /// Predicted positions at `time_s` + k × `step_s`, k = 0..`count` (m, ENU).
    pub points_m: [[f32; 3]; PREDICTION_POINTS],
    /// Sender's vehicle id.
    pub id: u32,
    /// Points used.
    pub count: u32,
    /// Solver iterations.
    pub iterations: u32,
    /// Why the solve stopped: an index of [`SOLVE_EXITS`].
    pub exit: u32,
    /// Neighbours in the solve's problem.
    pub neighbours: u32,
    /// Explicit padding, always zero.
    pub reserved: u32,
}

/// Ground truth of one vehicle for the referee and the flight log; never impaired.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::TelemetrySample@2")]
pub struct TelemetrySample {
    /// Simulation tick of the sample.
    pub tick: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// True position (m, ENU).
    pub position_m: [f64; 3],
    /// True velocity (m/s, ENU).
    pub velocity_mps: [f64; 3],
    /// Roll, pitch, yaw (rad).
    pub attitude_rad: [f64; 3],
    /// The reference path's position at this time (m).
    pub reference_m: [f64; 3],
    /// Vehicle id.
    pub id: u32,
    /// A [`VehicleMode`] value.
    pub mode: u32,
    /// 1 when the safety filter changed the commanded acceleration at this step, else 0.
    pub safety: u32,
    /// Explicit padding, always zero.
    pub reserved: u32,
}

/// What the world's clock tells the agents, as carried in [`ClockTick::command`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ClockCommand {
    /// Step once to this tick.
    Step = 0,
    /// The mission is over: exit.
    Stop = 1,
}

/// One lockstep clock tick from the world: step ticks `tick` to `until`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::ClockTick@2")]
pub struct ClockTick {
    /// Tick number, from 0: the first tick of the window.
    pub tick: u64,
    /// The last tick of the window: an agent steps `tick` to `until` without waiting, stopping
    /// early only after asking the world for something ([`STEP_ASKED`]). Equal to `tick` under
    /// the per-tick barrier and in wall mode.
    pub until: u64,
    /// Simulated time at the end of tick `tick` (s).
    pub time_s: f64,
    /// A [`ClockCommand`] value.
    pub command: u32,
    /// Explicit padding, always zero.
    pub reserved: u32,
}

/// Why a received state was refused, in the order of [`StepReport::messages_rejected`] and
/// as the keys of `summary.json`'s `messages.rejected`.
pub const REJECTION_REASONS: [&str; REJECTION_KINDS] = [
    "not_finite",
    "bad_id",
    "outside_map",
    "too_fast",
    "wrong_service",
    "replayed",
    "bad_time",
];

/// How many reasons a received state can be refused for.
pub const REJECTION_KINDS: usize = 7;

/// Why a replanner solve stopped, in the order of [`StepReport::solve_exits`] and as the keys
/// of `summary.json`'s `mpc_solves`.
pub const SOLVE_EXITS: [&str; SOLVE_EXIT_KINDS] = ["converged", "iteration_cap", "time_budget", "stalled"];

/// How many reasons a solve can stop for.
pub const SOLVE_EXIT_KINDS: usize = 4;

/// An agent's report after one step: the lockstep barrier and the run's statistics.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::StepReport@7")]
pub struct StepReport {
    /// The tick this step completed.
    pub tick: u64,
    /// Wall time of the last replanner solve (ns); 0 when no solve ran this step.
    pub solve_time_ns: u64,
    /// CPU time the vehicle's thread spent in that solve (ns): its cost apart from waiting
    /// for a core; 0 when no solve ran this step.
    pub solve_cpu_ns: u64,
    /// Reporting vehicle id.
    pub id: u32,
    /// Solver iterations of the last solve.
    pub iterations: u32,
    /// Radio messages sent so far.
    pub messages_sent: u32,
    /// Radio messages accepted from neighbours in range so far.
    pub messages_received: u32,
    /// Radio messages discarded as out of range so far.
    pub messages_out_of_range: u32,
    /// Wall-mode steps that missed their deadline so far.
    pub deadline_misses: u32,
    /// Radio messages lost to the radio model's impairments or a full receive buffer so far.
    pub messages_lost: u32,
    /// Radio messages rejected as malformed so far, per [`REJECTION_REASONS`].
    pub messages_rejected: [u32; REJECTION_KINDS],
    /// Wall mode: the 99th percentile of how late steps started so far (µs); 0 in lockstep.
    pub loop_late_p99_us: u32,
    /// Wall mode: the latest step start so far (µs); 0 in lockstep.
    pub loop_late_max_us: u32,
    /// Replanner solves so far, per [`SOLVE_EXITS`].
    pub solve_exits: [u32; SOLVE_EXIT_KINDS],
    /// Control steps so far at which the safety filter changed the commanded acceleration.
    pub safety_interventions: u32,
    /// Those interventions by what the command would have broken, per
    /// [`crate::summary::SAFETY_CAUSES`]; one intervention counts under every kind it broke.
    pub safety_causes: [u32; crate::summary::SAFETY_CAUSE_KINDS],
    /// Explicit padding, always zero.
    pub reserved: u32,
    /// What the world must know of this step before it lets the clock run ahead: a bit set of
    /// [`STEP_HOLDS_OBSTACLES`] and [`STEP_ASKED`].
    pub flags: u32,
}

/// [`StepReport::flags`]: the vehicle ends the step knowing an obstacle (sensed, heard or
/// held to hear), so it may share one or ask for a plan around one at any later tick.
pub const STEP_HOLDS_OBSTACLES: u32 = 1;

/// [`StepReport::flags`]: the vehicle asked the world for something this step (a plan, or an
/// obstacle share); it steps on only when the world's clock says so.
pub const STEP_ASKED: u32 = 2;

/// The longest lockstep window, in ticks: how far ahead of the slowest vehicle any vehicle may
/// step, and so how far ahead of its own tick a vehicle accepts a neighbour's broadcast.
pub const LOCKSTEP_WINDOW_MAX_TICKS: u64 = 8;

/// The world's assignment of a vehicle to a designated cell.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
#[type_name("urban_swarm::Assignment@1")]
pub struct Assignment {
    /// Increases with every new assignment of this vehicle.
    pub version: u64,
    /// Designated point in the cell (m).
    pub target_m: [f64; 3],
    /// Vehicle id.
    pub id: u32,
    /// Designated cell number.
    pub cell: u32,
    /// Index of the team in the scenario.
    pub team: u32,
    /// Explicit padding, always zero.
    pub reserved: u32,
}

/// One obstacle as a sensor saw it: the world's detection for one vehicle's sensor, or what a
/// vehicle shares with its neighbours and the world (cooperative map, paper §II-C).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::ObstacleReport@1")]
pub struct ObstacleReport {
    /// Tick of the detection.
    pub tick: u64,
    /// Simulated time of the detection (s).
    pub time_s: f64,
    /// Centre of the footprint (m).
    pub center_m: [f64; 2],
    /// Horizontal velocity (m/s); zero for a fixed obstacle.
    pub velocity_mps: [f64; 2],
    /// Half the size of a box, or a cylinder's radius twice (m).
    pub half_size_m: [f64; 2],
    /// Bottom of the solid (m).
    pub base_m: f64,
    /// Top of the solid (m).
    pub top_m: f64,
    /// Distance from the observer to the nearest point of the solid (m).
    pub range_m: f64,
    /// Where the observer was (m).
    pub observer_m: [f64; 3],
    /// The sensor's track number of this obstacle.
    pub track: u32,
    /// 0 a box, 1 a cylinder.
    pub shape: u32,
    /// 0 static, 1 pop-up threat, 2 moving.
    pub kind: u32,
    /// The observing vehicle's id.
    pub observer: u32,
    /// 1 when the observer asks the world for a new plan around this obstacle.
    pub blocks_path: u32,
    /// Explicit padding, always zero.
    pub reserved: u32,
}

/// A vehicle's request for a new global plan from where it is, naming no obstacle: it has stayed
/// behind its reference without moving on (the MPC caught in a local minimum, a cul-de-sac of
/// §II-C). A plan around a blocking obstacle is asked with that obstacle's [`ObstacleReport`].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::ReplanRequest@1")]
pub struct ReplanRequest {
    /// Tick of the request.
    pub tick: u64,
    /// Simulated time of the request (s).
    pub time_s: f64,
    /// Where the vehicle is (m).
    pub position_m: [f64; 3],
    /// The asking vehicle's id.
    pub vehicle: u32,
    /// Explicit padding, always zero.
    pub reserved: u32,
}

/// What an [`Uplink`] message carries, as its `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum UplinkKind {
    /// A step: its report and the vehicle's ground truth at its end.
    Step = 0,
    /// The report of tick 0 ("ready"): no ground truth yet.
    Ready = 1,
    /// A solve's predicted trajectory, for the recording.
    Prediction = 2,
    /// An obstacle the vehicle shares, or a plan around it that it asks for.
    Obstacle = 3,
    /// A plan asked from where the vehicle is stuck.
    Replan = 4,
}

impl UplinkKind {
    /// Decodes a wire value; `None` for a value no peer should send.
    pub fn from_wire(value: u32) -> Option<UplinkKind> {
        match value {
            0 => Some(UplinkKind::Step),
            1 => Some(UplinkKind::Ready),
            2 => Some(UplinkKind::Prediction),
            3 => Some(UplinkKind::Obstacle),
            4 => Some(UplinkKind::Replan),
            _ => None,
        }
    }
}

/// Anything a vehicle sends the world, on the run's one uplink service: `kind` says which
/// payload is filled, and the others are zero.
///
/// One service rather than one per payload, because the world holds two open files for every
/// vehicle on every service it reads from: with five services that alone came to ten files a
/// vehicle, and a thousand vehicles then needed more than this machine allows
/// (docs/PERFORMANCE.md, "Open files").
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::Uplink@4")]
pub struct Uplink {
    /// A [`UplinkKind`] value.
    pub kind: u32,
    /// Explicit padding, always zero.
    pub reserved: u32,
    /// [`UplinkKind::Step`] and [`UplinkKind::Ready`]: the step's report.
    pub report: StepReport,
    /// [`UplinkKind::Step`]: the ground truth at the end of the step.
    pub telemetry: TelemetrySample,
    /// [`UplinkKind::Prediction`].
    pub prediction: PredictionSample,
    /// [`UplinkKind::Obstacle`].
    pub obstacle: ObstacleReport,
    /// [`UplinkKind::Replan`].
    pub replan: ReplanRequest,
}

impl Uplink {
    /// A step's report and its ground truth.
    pub fn step(report: StepReport, telemetry: TelemetrySample) -> Uplink {
        Uplink {
            kind: UplinkKind::Step as u32,
            report,
            telemetry,
            ..Uplink::default()
        }
    }

    /// The report of tick 0: the vehicle has joined.
    pub fn ready(report: StepReport) -> Uplink {
        Uplink {
            kind: UplinkKind::Ready as u32,
            report,
            ..Uplink::default()
        }
    }

    /// A solve's prediction.
    pub fn prediction(prediction: PredictionSample) -> Uplink {
        Uplink {
            kind: UplinkKind::Prediction as u32,
            prediction,
            ..Uplink::default()
        }
    }

    /// An obstacle shared or a plan asked around it.
    pub fn obstacle(obstacle: ObstacleReport) -> Uplink {
        Uplink {
            kind: UplinkKind::Obstacle as u32,
            obstacle,
            ..Uplink::default()
        }
    }

    /// A plan asked from where the vehicle is stuck.
    pub fn replan(replan: ReplanRequest) -> Uplink {
        Uplink {
            kind: UplinkKind::Replan as u32,
            replan,
            ..Uplink::default()
        }
    }

    /// The vehicle that sent it, read from the payload its kind fills; `None` for a kind no
    /// peer should send.
    pub fn sender(&self) -> Option<u32> {
        Some(match UplinkKind::from_wire(self.kind)? {
            UplinkKind::Step | UplinkKind::Ready => self.report.id,
            UplinkKind::Prediction => self.prediction.id,
            UplinkKind::Obstacle => self.obstacle.observer,
            UplinkKind::Replan => self.replan.vehicle,
        })
    }
}

/// Why a vehicle of another host left the run, as [`Departure::reason`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum DepartureReason {
    /// Its process ended (killed, crashed or stopped): the host saw it go.
    ProcessEnded = 0,
    /// Its host left the run or its link was cut: nothing more will come from it.
    HostLost = 1,
}

impl DepartureReason {
    /// Decodes a wire value; `None` for a value no peer should send.
    pub fn from_wire(value: u32) -> Option<DepartureReason> {
        match value {
            0 => Some(DepartureReason::ProcessEnded),
            1 => Some(DepartureReason::HostLost),
            _ => None,
        }
    }
}

/// A vehicle on another host is gone: what the world's relay tells the world when that
/// vehicle's Zenoh liveliness token goes (docs/SCALING.md). The world reads it where it reads
/// iceoryx2's dead nodes for the vehicles of its own host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm::Departure@1")]
pub struct Departure {
    /// The vehicle.
    pub id: u32,
    /// A [`DepartureReason`] value.
    pub reason: u32,
}
