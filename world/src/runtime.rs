//! The world as an OS process: plan, brief the agents over iceoryx2, run the clock, referee the
//! ground truth, record the flight, end the mission and stop every agent.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::scenario::ClockMode;
use config::transport::{
    BlobPub, Listen, Notify, Pub, ServiceKind, Sub, Transport, TransportError, send_blob, wait_for_event,
};
use config::wire::{
    Assignment, ClockCommand, ClockTick, ObstacleReport, ReplanRequest, StepReport, TelemetrySample,
};
use config::{Map, ReferencePath, Scenario};
use iceoryx2::port::update_connections::UpdateConnections;

use crate::events::EventKind;
use crate::mission::{Mission, SurvivorState};
use crate::obstacles::{Detection, ObstacleTracker, ReplanCause, parked_solid};
use crate::planner::{LegRequest, MissionPlan, PlanError, Planner, PlannerSettings, plan_leg, plan_scenario};
use crate::recorder::{FlightRecorder, MessageCounts, RecorderError, RunSummary, SolveTimes};
use crate::referee::{Referee, RefereeSettings};

/// How the launcher started the world.
#[derive(Debug, Clone)]
pub struct WorldArgs {
    /// The run's effective scenario (file plus command-line overrides), already validated.
    pub scenario: Scenario,
    /// Run id.
    pub run: String,
    /// iceoryx2 root directory of the run.
    pub root: String,
    /// Where the flight log and summary go.
    pub out_dir: PathBuf,
    /// Lockstep pacing: at most this many simulated seconds per wall second.
    pub speed: Option<f64>,
    /// How long to wait for every agent to join.
    pub join_timeout: Duration,
    /// How long a live agent may stay silent before it is declared lost.
    pub silence_timeout: Duration,
    /// Scheduled kills.
    pub kills: Vec<AgentOrder>,
    /// Scheduled restarts: a replacement vehicle from the start area.
    pub restarts: Vec<AgentOrder>,
}

pub use config::world_lines::Progress;
use config::world_lines::WorldLine;

/// How the mission ended.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldOutcome {
    /// The summary written to `summary.json`.
    pub summary: RunSummary,
    /// Every live vehicle arrived and nothing collided.
    pub success: bool,
}

/// Why the world could not run the mission.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The scenario cannot be planned (an unreachable cell): bad input.
    #[error("planning failed: {0}")]
    Plan(#[from] PlanError),
    /// An iceoryx2 port or node failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Writing the flight log or summary failed.
    #[error(transparent)]
    Recorder(#[from] RecorderError),
    /// Agents never joined.
    #[error("agents {missing:?} did not join within {seconds:.0} s")]
    JoinTimeout {
        /// Ids that never reported ready.
        missing: Vec<u32>,
        /// How long the world waited.
        seconds: f64,
    },
    /// A blob could not be encoded.
    #[error("cannot encode the {what}: {reason}")]
    Encode {
        /// Which blob.
        what: &'static str,
        /// The encoder's message.
        reason: String,
    },
}

fn transport_error(what: &str, e: impl std::fmt::Debug) -> TransportError {
    TransportError {
        what: what.into(),
        reason: format!("{e:?}"),
    }
}

struct Ports {
    brief: BlobPub,
    plans: Vec<BlobPub>,
    assignments: Pub<Assignment>,
    clock: Pub<ClockTick>,
    clock_event: Notify,
    reports: Sub<StepReport>,
    telemetry: Sub<TelemetrySample>,
    report_event: Listen,
    /// Each vehicle's simulated obstacle sensor.
    sensors: Vec<Pub<ObstacleReport>>,
    /// What the vehicles share and the replans around obstacles they ask for.
    obstacle_reports: Sub<ObstacleReport>,
    /// Replans the vehicles ask for from where they are stuck.
    replan_requests: Sub<ReplanRequest>,
}

impl Ports {
    /// Delivers history (brief, plans, assignments) to agents that joined since the last call.
    fn welcome_late_joiners(&self) -> Result<(), TransportError> {
        self.brief
            .update_connections()
            .map_err(|e| transport_error("brief", e))?;
        for p in &self.plans {
            p.update_connections().map_err(|e| transport_error("plan", e))?;
        }
        self.assignments
            .update_connections()
            .map_err(|e| transport_error("assignments", e))
    }

    fn tick(&self, tick: u64, time_s: f64, command: ClockCommand) -> Result<(), TransportError> {
        self.clock
            .send_copy(ClockTick {
                tick,
                time_s,
                command: command as u32,
                reserved: 0,
            })
            .map_err(|e| transport_error("clock send", e))?;
        self.clock_event
            .notify()
            .map_err(|e| transport_error("clock event", e))?;
        Ok(())
    }
}

/// Per-agent bookkeeping from step reports.
#[derive(Debug, Clone, Copy, Default)]
struct AgentStatus {
    joined: bool,
    lost: bool,
    last_report: Option<StepReport>,
    last_heard: Option<Instant>,
}

/// What the vehicles sent the world in one tick: obstacles (shared, or blocking a reference)
/// and replans asked from where a vehicle is stuck.
#[derive(Debug, Clone, Copy)]
enum Intake {
    Obstacle(ObstacleReport),
    Stuck(ReplanRequest),
}

impl Intake {
    /// The order the world takes them in: by tick and vehicle, a vehicle's stuck request after
    /// its obstacle reports of the same tick.
    fn order(&self) -> (u64, u32, bool, u32, u32) {
        match self {
            Intake::Obstacle(r) => (r.tick, r.observer, false, r.track, r.blocks_path),
            Intake::Stuck(q) => (q.tick, q.vehicle, true, 0, 0),
        }
    }
}

/// A scheduled fault for agent `id` at simulated time `at_s`: a kill (SIGKILL) or a restart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentOrder {
    /// Vehicle id.
    pub id: u32,
    /// Simulated time of the kill (s).
    pub at_s: f64,
}

/// The world in flight: everything one tick reads and writes.
struct World<'a> {
    args: &'a WorldArgs,
    transport: Transport,
    ports: Ports,
    mission: Mission,
    planner: Planner<'a>,
    recorder: FlightRecorder,
    referee: Referee,
    agents: Vec<AgentStatus>,
    /// The latest ground truth of each vehicle (for replanning survivors from where they are).
    last_sample: Vec<Option<TelemetrySample>>,
    samples: Vec<Option<TelemetrySample>>,
    solve_ms: Vec<f64>,
    /// Unmapped obstacles: ground truth, sensors, cooperative map.
    obstacles: ObstacleTracker,
    /// Each vehicle's current reference path, as last sent.
    plans: Vec<Option<ReferencePath>>,
    /// This tick's detections (a buffer reused every tick).
    detections: Vec<Detection>,
    /// This tick's obstacle reports and replan requests (a buffer reused every tick).
    reports_in: Vec<Intake>,
}

/// Runs the mission to its end; `progress` is called about twice a second of wall time, and
/// `request` with lines for the launcher (`kill <id>`), which owns the processes.
pub fn run_world(
    args: &WorldArgs,
    stop: &AtomicBool,
    mut progress: impl FnMut(&Progress),
    mut request: impl FnMut(WorldLine),
) -> Result<WorldOutcome, WorldError> {
    let wall_start = Instant::now();
    let s = &args.scenario;
    let n = s.vehicles.count as usize;
    let map = Map::from_spec(&s.map);
    let plan = plan_scenario(s, &map)?;
    let transport = Transport::join(&args.run, &args.root, n, "world")?;
    let ports = open_ports(&transport, s, &plan)?;
    let mut world = World {
        args,
        transport,
        ports,
        mission: Mission::new(s),
        planner: Planner::new(s, &map, PlannerSettings::default()),
        recorder: FlightRecorder::create(&args.out_dir)?,
        referee: Referee::new(s, &map, RefereeSettings::default()),
        agents: vec![AgentStatus::default(); n],
        last_sample: vec![None; n],
        samples: vec![None; n],
        solve_ms: Vec::with_capacity(n * 2048),
        obstacles: ObstacleTracker::new(s),
        detections: Vec::with_capacity(n * s.obstacles.len()),
        reports_in: Vec::with_capacity(n),
        plans: {
            let mut plans = vec![None; n];
            for v in &plan.vehicles {
                if let Some(slot) = plans.get_mut(v.id as usize) {
                    *slot = Some(v.reference.clone());
                }
            }
            plans
        },
    };
    wait_for_agents(args, &world.ports, &mut world.agents, stop)?;
    // Silence counts from the start of the clock, not from each agent's join: starting hundreds
    // of processes on two cores takes longer than the silence timeout.
    let clock_start = Instant::now();
    for a in &mut world.agents {
        a.last_heard = Some(clock_start);
    }

    let tick_s = s.clock.tick_ms as f64 / 1000.0;
    let max_ticks = (s.mission.time_limit_s / tick_s).ceil() as u64;
    let mut kills = args.kills.clone();
    kills.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let mut next_kill = 0;
    let mut restarts = args.restarts.clone();
    restarts.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let mut next_restart = 0;
    let mut tick_samples: Vec<TelemetrySample> = Vec::with_capacity(n);
    let mut last_progress = Instant::now();
    let mut interrupted = false;
    let mut sim_s = 0.0;
    let run_start = Instant::now();

    for tick in 1..=max_ticks {
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let time_s = tick as f64 * tick_s;
        let start_s = time_s - tick_s;
        // Kills due before this tick's step happen now, and the tick waits until the loss is
        // detected, so a lockstep run with kills stays deterministic.
        while next_kill < kills.len() && kills[next_kill].at_s <= start_s + 1e-9 {
            let order = kills[next_kill];
            next_kill += 1;
            world.kill(order.id, start_s, &mut request)?;
        }
        while next_restart < restarts.len() && restarts[next_restart].at_s <= start_s + 1e-9 {
            let order = restarts[next_restart];
            next_restart += 1;
            world.restart(order.id, start_s, &mut request, stop)?;
        }
        if let Some(speed) = args.speed {
            let due = run_start + Duration::from_secs_f64(start_s / speed);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        world.sense(tick, start_s)?;
        world.ports.tick(tick, time_s, ClockCommand::Step)?;
        match s.clock.mode {
            ClockMode::Lockstep => world.collect_lockstep(tick, start_s, stop)?,
            ClockMode::Wall => world.collect_wall(tick, start_s, time_s, &run_start, stop)?,
        }
        world.take_obstacle_reports(time_s)?;
        tick_samples.clear();
        for (slot, last) in world.samples.iter_mut().zip(world.last_sample.iter_mut()) {
            if let Some(sample) = slot.take() {
                *last = Some(sample);
                tick_samples.push(sample);
            }
        }
        world.referee.observe_tick(&tick_samples);
        world.referee.observe_obstacles(world.obstacles.truth(time_s));
        for sample in &tick_samples {
            world.recorder.record_sample(sample)?;
        }
        for event in world.referee.new_events() {
            world.recorder.record_event(event)?;
            if event.kind == EventKind::Arrival {
                world.mission.record_arrival(event.vehicle);
            }
        }
        sim_s = time_s;
        let summary = world.referee.summary();
        if last_progress.elapsed() > Duration::from_millis(500) {
            last_progress = Instant::now();
            progress(&Progress {
                time_s,
                time_limit_s: s.mission.time_limit_s,
                arrived: summary.arrived,
                lost: summary.lost,
                min_separation_m: summary.min_separation_m,
            });
        }
        if summary.all_arrived || world.agents.iter().all(|a| a.lost) {
            break;
        }
    }
    world.ports.tick(u64::MAX, sim_s, ClockCommand::Stop)?;
    world.finish(wall_start, sim_s, interrupted, &mut progress)
}

impl World<'_> {
    /// Runs every live vehicle's sensor on the ground truth at `time_s` (the start of tick
    /// `tick`) and sends each its detections; a vehicle's first detection of an obstacle is an
    /// event.
    fn sense(&mut self, tick: u64, time_s: f64) -> Result<(), WorldError> {
        if self.obstacles.is_empty() {
            return Ok(());
        }
        let agents = &self.agents;
        // A buffer kept across ticks: detections are sent every tick, allocations are not.
        let mut found = std::mem::take(&mut self.detections);
        self.obstacles.detect(
            tick,
            time_s,
            &self.last_sample,
            |v| !agents[v].lost,
            |d| found.push(d),
        );
        for (v, report, first) in found.drain(..) {
            if let Some(sensor) = self.ports.sensors.get(v as usize) {
                sensor
                    .send_copy(report)
                    .map_err(|e| transport_error("sensor send", e))?;
            }
            if first {
                let what = config::obstacles::kind_of(report.kind).map_or("?", kind_name);
                let detail = format!("sensed {} ({what})", self.obstacles.name(report.track));
                self.referee.note_distance(
                    time_s,
                    EventKind::Detection,
                    v,
                    Some(report.track),
                    report.range_m,
                    &detail,
                );
            }
        }
        self.detections = found;
        Ok(())
    }

    /// Takes what the vehicles reported this tick: shared obstacles enter the map, every
    /// vehicle blocked by one gets a new global plan around it, and a stuck vehicle one from
    /// where it is.
    fn take_obstacle_reports(&mut self, time_s: f64) -> Result<(), WorldError> {
        let s = &self.args.scenario;
        let clearance_m = s.vehicles.radius_m + config::layout::PATH_BLOCK_MARGIN_M;
        let mut reports = std::mem::take(&mut self.reports_in);
        while let Some(r) = self
            .ports
            .obstacle_reports
            .receive()
            .map_err(|e| transport_error("obstacle reports", e))?
        {
            reports.push(Intake::Obstacle(*r));
        }
        while let Some(q) = self
            .ports
            .replan_requests
            .receive()
            .map_err(|e| transport_error("replan requests", e))?
        {
            reports.push(Intake::Stuck(*q));
        }
        // Agents step in any order; sorting makes the world's reaction deterministic.
        reports.sort_by_key(Intake::order);
        for intake in reports.drain(..) {
            let r = match intake {
                Intake::Stuck(q) => {
                    if !self.agents.get(q.vehicle as usize).is_none_or(|a| a.lost) {
                        self.replan_around(
                            q.vehicle,
                            None,
                            "from where it was stuck",
                            ReplanCause::Asked,
                            time_s,
                        )?;
                    }
                    continue;
                }
                Intake::Obstacle(r) => r,
            };
            let agents = &self.agents;
            let referee = &self.referee;
            let outcome = self.obstacles.take_report(
                &r,
                &self.plans,
                |v| !agents[v].lost && referee.arrival_time_s(v as u32).is_none(),
                time_s,
                clearance_m,
            );
            let name = self.obstacles.name(r.track).to_string();
            if outcome.newly_mapped {
                self.referee.note(
                    time_s,
                    EventKind::Shared,
                    r.observer,
                    Some(r.track),
                    &format!("{name} mapped from vehicle {}'s report", r.observer),
                );
            }
            for (v, cause) in outcome.replan {
                self.replan_around(v, Some(r.track), &format!("around {name}"), cause, time_s)?;
            }
        }
        self.reports_in = reports;
        Ok(())
    }

    /// Plans vehicle `v` anew from where it is to its cell, around the obstacles it may know;
    /// `track` is the obstacle that caused it, `name` says what for the event.
    fn replan_around(
        &mut self,
        v: u32,
        track: Option<u32>,
        name: &str,
        cause: ReplanCause,
        time_s: f64,
    ) -> Result<(), WorldError> {
        let s = &self.args.scenario;
        let (Some(sample), Some(cell)) = (
            self.last_sample.get(v as usize).copied().flatten(),
            self.mission.assignment(v).map(|a| a.cell),
        ) else {
            return Ok(());
        };
        if track.is_some() {
            self.obstacles.mark_replanned(v, track);
        }
        let why = match cause {
            ReplanCause::Asked => "asked by the vehicle".to_string(),
            ReplanCause::Shared { by } => format!("shared by vehicle {by}"),
        };
        let map = self.obstacles.planning_map(s, v);
        let request = LegRequest {
            vehicle: v,
            cell,
            from_m: sample.position_m,
            velocity_mps: sample.velocity_mps,
            start_time_s: time_s,
        };
        // A vehicle stuck behind a team-mate hovering at its cell in a narrow street would be
        // sent down the same street again: its new plan goes around the parked vehicles when
        // there is a way around, and through them (as before) when there is none.
        let around_parked = match (cause, track) {
            (ReplanCause::Asked, None) => {
                let parked = self.parked_vehicles(v);
                (!parked.is_empty())
                    .then(|| plan_leg(s, &self.obstacles.planning_map_with(s, v, &parked), &request).ok())
                    .flatten()
            }
            _ => None,
        };
        match around_parked.map_or_else(|| plan_leg(s, &map, &request), Ok) {
            Ok(plan) => {
                self.send_plan(v, plan.reference)?;
                self.obstacles.replans += 1;
                self.referee.note(
                    time_s,
                    EventKind::Replan,
                    v,
                    track,
                    &format!("new plan to cell {cell} {name} ({why})"),
                );
            }
            Err(e) => self.referee.note(
                time_s,
                EventKind::Replan,
                v,
                track,
                &format!("no plan {name} ({why}): {e}"),
            ),
        }
        Ok(())
    }

    /// Every vehicle but `v` that has arrived and still flies, as a solid the global planner
    /// keeps clear of: a square of its diameter from the ground to its top.
    fn parked_vehicles(&self, v: u32) -> Vec<config::scenario::BuildingSpec> {
        let r = self.args.scenario.vehicles.radius_m;
        (0..self.agents.len() as u32)
            .filter(|&u| u != v && !self.agents[u as usize].lost && self.referee.arrival_time_s(u).is_some())
            .filter_map(|u| self.last_sample[u as usize].map(|sample| (u, sample)))
            .map(|(u, sample)| parked_solid(u, sample.position_m, r))
            .collect()
    }

    /// Asks the launcher to kill agent `id` and waits until iceoryx2 sees its node dead.
    fn kill(&mut self, id: u32, time_s: f64, request: &mut impl FnMut(WorldLine)) -> Result<(), WorldError> {
        if self.agents.get(id as usize).is_none_or(|a| a.lost) {
            return Ok(());
        }
        self.referee
            .note(time_s, EventKind::Kill, id, None, "scheduled kill (SIGKILL)");
        let asked = Instant::now();
        request(WorldLine::Kill { id });
        let deadline = asked + self.args.silence_timeout;
        loop {
            let dead = self
                .transport
                .agent_nodes(true)?
                .iter()
                .any(|n| n.id == id && !n.alive);
            if dead || Instant::now() > deadline {
                let how = if dead {
                    "dead node detected"
                } else {
                    "silent past the timeout"
                };
                let detail = format!(
                    "{how} {:.0} ms (wall) after the kill; sim delay 0.00 s",
                    asked.elapsed().as_secs_f64() * 1e3
                );
                return self.lose(id, time_s, &detail);
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Launches a replacement for lost vehicle `id` from its start position: plans it to the
    /// team's highest-priority uncovered cell, asks the launcher for the process and waits
    /// until it has joined, so the run stays deterministic.
    fn restart(
        &mut self,
        id: u32,
        time_s: f64,
        request: &mut impl FnMut(WorldLine),
        stop: &AtomicBool,
    ) -> Result<(), WorldError> {
        let s = &self.args.scenario;
        if self.agents.get(id as usize).is_none_or(|a| !a.lost) {
            self.referee.note(
                time_s,
                EventKind::Restart,
                id,
                None,
                "not restarted: the vehicle is not lost",
            );
            return Ok(());
        }
        let start = s.start_state(id);
        let rejoined = self.mission.rejoin(
            s,
            &mut self.planner,
            id,
            start.position_m,
            start.velocity_mps,
            time_s,
        );
        let (assignment, plan) = match rejoined {
            Ok(Some(found)) => found,
            Ok(None) => {
                self.referee.note(
                    time_s,
                    EventKind::Restart,
                    id,
                    None,
                    "not restarted: its team has no uncovered cell",
                );
                return Ok(());
            }
            Err(e) => {
                self.referee.note(
                    time_s,
                    EventKind::Restart,
                    id,
                    None,
                    &format!("not restarted: {e}"),
                );
                return Ok(());
            }
        };
        self.send_plan(id, plan.reference)?;
        // A new mission leg: every obstacle may block it again.
        self.obstacles.mark_replanned(id, None);
        let a = assignment;
        self.ports
            .assignments
            .send_copy(Assignment {
                version: a.version,
                target_m: a.target_m,
                id,
                cell: a.cell,
                team: a.team as u32,
                reserved: 0,
            })
            .map_err(|e| transport_error("assignment send", e))?;
        request(WorldLine::Restart { id });
        let asked = Instant::now();
        self.agents[id as usize] = AgentStatus::default();
        while !self.agents[id as usize].joined {
            if stop.load(Ordering::Relaxed) || asked.elapsed() > self.args.join_timeout {
                self.agents[id as usize].lost = true;
                self.referee.note(
                    time_s,
                    EventKind::Restart,
                    id,
                    None,
                    "restart failed: the replacement never joined",
                );
                return Ok(());
            }
            self.ports.welcome_late_joiners()?;
            while let Some(r) = self
                .ports
                .reports
                .receive()
                .map_err(|e| transport_error("step reports", e))?
            {
                if r.id == id && r.tick == 0 {
                    self.agents[id as usize].joined = true;
                }
                take_report(&r, &mut self.agents, &mut self.solve_ms);
            }
            wait_for_event(&self.ports.report_event, Duration::from_millis(10))?;
        }
        let detail = format!(
            "replacement launched from the start area, joined after {:.0} ms (wall); flies to cell {}",
            asked.elapsed().as_secs_f64() * 1e3,
            a.cell
        );
        self.referee.revive(id, time_s, a.target_m, &detail);
        Ok(())
    }

    /// Declares `id` lost: the referee stops judging it, and its cell goes to a survivor of its
    /// team by cell priority, with a fresh plan from where that survivor is.
    fn lose(&mut self, id: u32, time_s: f64, detail: &str) -> Result<(), WorldError> {
        let Some(agent) = self.agents.get_mut(id as usize) else {
            return Ok(());
        };
        if agent.lost {
            return Ok(());
        }
        agent.lost = true;
        tracing::warn!(vehicle = id, "lost: {detail}");
        self.referee.mark_lost(id, time_s, detail);
        let survivors: Vec<SurvivorState> = self
            .last_sample
            .iter()
            .zip(&self.agents)
            .filter_map(|(s, a)| s.filter(|_| !a.lost))
            .map(|s| SurvivorState {
                id: s.id,
                position_m: s.position_m,
                velocity_mps: s.velocity_mps,
            })
            .collect();
        match self
            .mission
            .on_vehicle_lost(&mut self.planner, id, &survivors, time_s)
        {
            Ok(Some(r)) => {
                self.send_plan(r.vehicle, r.plan.reference)?;
                self.obstacles.mark_replanned(r.vehicle, None);
                let a = &r.assignment;
                let team = a.team as u32;
                self.ports
                    .assignments
                    .send_copy(Assignment {
                        version: a.version,
                        target_m: a.target_m,
                        id: r.vehicle,
                        cell: a.cell,
                        team,
                        reserved: 0,
                    })
                    .map_err(|e| transport_error("assignment send", e))?;
                self.referee.set_target(r.vehicle, a.target_m);
                let note = format!(
                    "takes over cell {} of lost vehicle {id}; leaves cell {}",
                    r.to_cell, r.from_cell
                );
                self.referee
                    .note(time_s, EventKind::Reassignment, r.vehicle, Some(id), &note);
            }
            Ok(None) => {}
            Err(e) => {
                tracing::warn!(vehicle = id, "no survivor could be replanned to its cell: {e}");
                self.referee.note(
                    time_s,
                    EventKind::Reassignment,
                    id,
                    None,
                    &format!("not reallocated: {e}"),
                );
            }
        }
        Ok(())
    }

    /// Declares lost every agent whose node iceoryx2 sees dead, or that is silent past the
    /// timeout, counted from its last report or from `asked_at`, the instant the world asked
    /// for the report it waits for, whichever is later.
    ///
    /// In lockstep an agent can report nothing before it has its tick: without `asked_at`, a
    /// world that spent longer than the timeout on a scheduled kill (8.6 s once, on a machine
    /// loaded with a 257-process run) declared every other agent silent at the next tick.
    fn check_liveness(&mut self, time_s: f64, asked_at: Option<Instant>) -> Result<(), WorldError> {
        let dead: Vec<u32> = self
            .transport
            .agent_nodes(true)?
            .iter()
            .filter(|n| !n.alive)
            .map(|n| n.id)
            .collect();
        let timeout = self.args.silence_timeout;
        for (i, a) in self.agents.clone().iter().enumerate() {
            if a.lost {
                continue;
            }
            let since = match (a.last_heard, asked_at) {
                (Some(t), Some(asked)) => Some(t.max(asked)),
                (t, _) => t,
            };
            let silent_ms = since.map_or(0.0, |t| t.elapsed().as_secs_f64() * 1e3);
            if dead.contains(&(i as u32)) {
                self.lose(
                    i as u32,
                    time_s,
                    &format!("dead node detected {silent_ms:.0} ms (wall) after its last report"),
                )?;
            } else if since.is_some_and(|t| t.elapsed() > timeout) {
                self.lose(
                    i as u32,
                    time_s,
                    &format!("silent for {silent_ms:.0} ms (wall), past the timeout"),
                )?;
            }
        }
        Ok(())
    }

    /// Sends vehicle `id` a new reference path and keeps it as the vehicle's current one.
    fn send_plan(&mut self, id: u32, reference: ReferencePath) -> Result<(), WorldError> {
        let bytes = erased::Json::to_json(&reference)
            .map_err(|reason| WorldError::Encode { what: "plan", reason })?;
        if let Some(publisher) = self.ports.plans.get(id as usize) {
            send_blob(publisher, &bytes)?;
        }
        if let Some(slot) = self.plans.get_mut(id as usize) {
            *slot = Some(reference);
        }
        Ok(())
    }

    /// Takes every step report that has arrived.
    fn drain_reports(&mut self) -> Result<(), WorldError> {
        while let Some(r) = self
            .ports
            .reports
            .receive()
            .map_err(|e| transport_error("step reports", e))?
        {
            take_report(&r, &mut self.agents, &mut self.solve_ms);
        }
        Ok(())
    }

    /// Waits until every live agent reported `tick`; dead or silent agents are lost.
    fn collect_lockstep(&mut self, tick: u64, start_s: f64, stop: &AtomicBool) -> Result<(), WorldError> {
        let waiting_since = Instant::now();
        let mut last_check = Instant::now();
        loop {
            self.drain_reports()?;
            let done = self
                .agents
                .iter()
                .all(|a| a.lost || a.last_report.is_some_and(|r| r.tick >= tick));
            if done || stop.load(Ordering::Relaxed) {
                break;
            }
            // A healthy tick takes well under a millisecond; only a slow one pays for a look at
            // the node list.
            if waiting_since.elapsed() > Duration::from_millis(20)
                && last_check.elapsed() > Duration::from_millis(20)
            {
                last_check = Instant::now();
                self.check_liveness(start_s, Some(waiting_since))?;
            }
            wait_for_event(&self.ports.report_event, Duration::from_millis(10))?;
        }
        // Each agent publishes its telemetry before its report, so all of this tick's is here.
        take_telemetry(&self.ports, tick, &mut self.samples)?;
        Ok(())
    }

    /// Wall mode: the world keeps its own pace and takes whatever telemetry has arrived.
    fn collect_wall(
        &mut self,
        tick: u64,
        start_s: f64,
        time_s: f64,
        run_start: &Instant,
        stop: &AtomicBool,
    ) -> Result<(), WorldError> {
        let due = *run_start + Duration::from_secs_f64(time_s);
        while Instant::now() < due && !stop.load(Ordering::Relaxed) {
            wait_for_event(
                &self.ports.report_event,
                due.saturating_duration_since(Instant::now())
                    .min(Duration::from_millis(5)),
            )?;
            self.drain_reports()?;
        }
        take_telemetry(&self.ports, tick, &mut self.samples)?;
        if tick.is_multiple_of(5) {
            self.check_liveness(start_s, None)?;
        }
        Ok(())
    }

    fn finish(
        mut self,
        wall_start: Instant,
        sim_s: f64,
        interrupted: bool,
        progress: &mut impl FnMut(&Progress),
    ) -> Result<WorldOutcome, WorldError> {
        let s = &self.args.scenario;
        let referee_summary = self.referee.summary();
        let cells_covered = self.mission.cells_covered().len() as u32;
        let mut summary = RunSummary::new(s, &referee_summary, cells_covered);
        summary.mpc_solve_ms = percentiles(&mut self.solve_ms);
        summary.messages = message_counts(&self.agents);
        summary.deadline_misses = self
            .agents
            .iter()
            .filter_map(|a| a.last_report)
            .map(|r| r.deadline_misses as u64)
            .sum();
        summary.sim_s = sim_s;
        summary.wall_s = wall_start.elapsed().as_secs_f64();
        summary.interrupted = interrupted;
        summary.replans = self.obstacles.replans;
        summary.loop_late_ms = loop_lateness(&self.agents);
        for r in self.agents.iter().filter_map(|a| a.last_report) {
            summary.mpc_solves.add(&r.solve_exits);
            summary.safety_interventions += u64::from(r.safety_interventions);
        }
        progress(&Progress {
            time_s: sim_s,
            time_limit_s: s.mission.time_limit_s,
            arrived: referee_summary.arrived,
            lost: referee_summary.lost,
            min_separation_m: referee_summary.min_separation_m,
        });
        for event in self.referee.new_events() {
            self.recorder.record_event(event)?;
        }
        write_agent_table(&self.args.out_dir, s, &self.agents, &self.referee, &self.mission)?;
        self.recorder.finish(&summary)?;
        // A mission in which every vehicle was lost has not succeeded, even though every
        // survivor (none) arrived.
        let success = !interrupted
            && referee_summary.arrived > 0
            && referee_summary.all_arrived
            && referee_summary.vehicle_collisions == 0
            && referee_summary.building_collisions == 0
            && referee_summary.ground_collisions == 0
            && referee_summary.obstacle_collisions == 0;
        Ok(WorldOutcome { summary, success })
    }
}

fn open_ports(transport: &Transport, s: &Scenario, plan: &MissionPlan) -> Result<Ports, WorldError> {
    let names = transport.names().clone();
    let encode = |what: &'static str, value: &dyn erased::Json| {
        value
            .to_json()
            .map_err(|reason| WorldError::Encode { what, reason })
    };
    // Listen before briefing: an agent may report ready as soon as it has the brief, and a
    // report sent before the world's subscriber exists would be lost.
    let reports = transport.subscriber(&names.step_reports(), ServiceKind::Report)?;
    let telemetry = transport.subscriber(&names.telemetry(), ServiceKind::Report)?;
    let report_event = transport.listener(&names.report_event())?;
    let clock = transport.publisher(&names.clock(), ServiceKind::Clock)?;
    let clock_event = transport.notifier(&names.clock_event())?;
    // The agents get the map, never the unmapped obstacles: those they must sense.
    let mut brief_scenario = s.clone();
    brief_scenario.obstacles.clear();
    let brief_bytes = encode("brief", &brief_scenario)?;
    let brief = transport.blob_publisher(&names.brief(), brief_bytes.len())?;
    send_blob(&brief, &brief_bytes)?;
    let mut plans = Vec::with_capacity(plan.vehicles.len());
    for v in &plan.vehicles {
        let bytes = encode("plan", &v.reference)?;
        let publisher = transport.blob_publisher(&names.plan(v.id), bytes.len())?;
        send_blob(&publisher, &bytes)?;
        plans.push(publisher);
    }
    let assignments = transport.publisher::<Assignment>(&names.assignments(), ServiceKind::Assignments)?;
    let mut sensors = Vec::with_capacity(plan.vehicles.len());
    for id in 0..s.vehicles.count {
        sensors.push(transport.publisher(&names.sensor(id), ServiceKind::Report)?);
    }
    let obstacle_reports = transport.subscriber(&names.obstacle_reports(), ServiceKind::Report)?;
    let replan_requests = transport.subscriber(&names.replan_requests(), ServiceKind::Report)?;
    for v in &plan.vehicles {
        let a = Assignment {
            version: 1,
            target_m: v.target_m,
            id: v.id,
            cell: v.cell,
            team: v.team as u32,
            reserved: 0,
        };
        assignments
            .send_copy(a)
            .map_err(|e| transport_error("assignment send", e))?;
    }
    Ok(Ports {
        brief,
        plans,
        assignments,
        clock,
        clock_event,
        reports,
        telemetry,
        report_event,
        sensors,
        obstacle_reports,
        replan_requests,
    })
}

/// JSON encoding behind a trait object, so one closure encodes both blob types.
mod erased {
    /// A value that encodes as JSON.
    pub trait Json {
        /// The JSON bytes, or the encoder's message.
        fn to_json(&self) -> Result<Vec<u8>, String>;
    }
    impl<T: serde::Serialize> Json for T {
        fn to_json(&self) -> Result<Vec<u8>, String> {
            serde_json::to_vec(self).map_err(|e| e.to_string())
        }
    }
}

fn wait_for_agents(
    args: &WorldArgs,
    ports: &Ports,
    agents: &mut [AgentStatus],
    stop: &AtomicBool,
) -> Result<(), WorldError> {
    let start = Instant::now();
    loop {
        ports.welcome_late_joiners()?;
        while let Some(r) = ports
            .reports
            .receive()
            .map_err(|e| transport_error("step reports", e))?
        {
            if let Some(a) = agents.get_mut(r.id as usize)
                && r.tick == 0
            {
                a.joined = true;
                a.last_heard = Some(Instant::now());
            }
        }
        if agents.iter().all(|a| a.joined) || stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        if start.elapsed() > args.join_timeout {
            let missing = agents
                .iter()
                .enumerate()
                .filter(|(_, a)| !a.joined)
                .map(|(i, _)| i as u32)
                .collect();
            return Err(WorldError::JoinTimeout {
                missing,
                seconds: args.join_timeout.as_secs_f64(),
            });
        }
        wait_for_event(&ports.report_event, Duration::from_millis(10))?;
    }
}

fn take_report(r: &StepReport, agents: &mut [AgentStatus], solve_ms: &mut Vec<f64>) {
    if let Some(a) = agents.get_mut(r.id as usize) {
        a.last_report = Some(*r);
        a.last_heard = Some(Instant::now());
        if r.solve_time_ns > 0 {
            solve_ms.push(r.solve_time_ns as f64 / 1e6);
        }
    }
}

fn take_telemetry(
    ports: &Ports,
    tick: u64,
    samples: &mut [Option<TelemetrySample>],
) -> Result<(), TransportError> {
    while let Some(t) = ports
        .telemetry
        .receive()
        .map_err(|e| transport_error("telemetry", e))?
    {
        if let Some(slot) = samples.get_mut(t.id as usize)
            && t.tick <= tick
            && slot.is_none_or(|old| t.tick >= old.tick)
        {
            *slot = Some(*t);
        }
    }
    Ok(())
}

fn write_agent_table(
    dir: &std::path::Path,
    s: &Scenario,
    agents: &[AgentStatus],
    referee: &Referee,
    mission: &Mission,
) -> Result<(), WorldError> {
    let mut text = String::from(
        "id,team,cell,arrival_s,lost,messages_sent,messages_received,messages_out_of_range,messages_lost,messages_rejected,deadline_misses,loop_late_p99_ms,loop_late_max_ms,min_separation_m,min_building_clearance_m,mpc_converged,mpc_iteration_cap,mpc_time_budget,mpc_stalled,safety_interventions\n",
    );
    for (i, a) in agents.iter().enumerate() {
        let id = i as u32;
        let (team, first_cell) = s.team_of(id).map_or((String::new(), 0), |(t, k)| {
            (s.teams[t].name.clone(), s.teams[t].cells[k])
        });
        // The cell it holds now (after reallocations), or the one it first held when lost.
        let cell = mission.assignment(id).map_or(first_cell, |a| a.cell);
        // An empty cell where nothing was measured.
        let cell_of =
            |v: Option<f64>, decimals: usize| v.map_or(String::new(), |x| format!("{x:.decimals$}"));
        let arrival = cell_of(referee.arrival_time_s(id), 2);
        let separation = cell_of(referee.vehicle_min_separation_m(id), 3);
        let clearance = cell_of(referee.vehicle_min_building_clearance_m(id), 3);
        let r = a.last_report.unwrap_or(StepReport {
            tick: 0,
            solve_time_ns: 0,
            id,
            iterations: 0,
            messages_sent: 0,
            messages_received: 0,
            messages_out_of_range: 0,
            deadline_misses: 0,
            messages_lost: 0,
            messages_rejected: [0; config::wire::REJECTION_KINDS],
            loop_late_p99_us: 0,
            loop_late_max_us: 0,
            solve_exits: [0; config::wire::SOLVE_EXIT_KINDS],
            safety_interventions: 0,
            reserved: 0,
        });
        text.push_str(&format!(
            "{id},{team},{cell},{arrival},{},{},{},{},{},{},{},{:.2},{:.2},{},{},{},{},{},{},{}\n",
            a.lost,
            r.messages_sent,
            r.messages_received,
            r.messages_out_of_range,
            r.messages_lost,
            r.messages_rejected.iter().sum::<u32>(),
            r.deadline_misses,
            f64::from(r.loop_late_p99_us) / 1e3,
            f64::from(r.loop_late_max_us) / 1e3,
            separation,
            clearance,
            r.solve_exits[0],
            r.solve_exits[1],
            r.solve_exits[2],
            r.solve_exits[3],
            r.safety_interventions
        ));
    }
    let path = dir.join("agents.csv");
    let tmp = dir.join("agents.csv.tmp");
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|source| WorldError::Recorder(RecorderError::Io { path, source }))
}

fn percentiles(values: &mut [f64]) -> SolveTimes {
    if values.is_empty() {
        return SolveTimes::default();
    }
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    SolveTimes {
        p50: at(0.5),
        p99: at(0.99),
        max: values[values.len() - 1],
    }
}

fn message_counts(agents: &[AgentStatus]) -> MessageCounts {
    let mut m = MessageCounts::default();
    for r in agents.iter().filter_map(|a| a.last_report) {
        m.sent += r.messages_sent as u64;
        m.received += r.messages_received as u64;
        m.out_of_range += r.messages_out_of_range as u64;
        m.lost += r.messages_lost as u64;
        m.rejected.add(&r.messages_rejected);
    }
    m
}

fn kind_name(kind: config::scenario::ObstacleKind) -> &'static str {
    match kind {
        config::scenario::ObstacleKind::Static => "static",
        config::scenario::ObstacleKind::Popup => "pop-up threat",
        config::scenario::ObstacleKind::Moving => "moving",
    }
}

/// The worst agent's 99th-percentile and maximum step-start lateness (wall mode), in ms.
fn loop_lateness(agents: &[AgentStatus]) -> crate::recorder::LoopLateness {
    let reports = agents.iter().filter_map(|a| a.last_report);
    let mut l = crate::recorder::LoopLateness::default();
    for r in reports {
        l.p99 = l.p99.max(f64::from(r.loop_late_p99_us) / 1e3);
        l.max = l.max.max(f64::from(r.loop_late_max_us) / 1e3);
    }
    l
}
