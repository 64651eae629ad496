//! The world as an OS process: plan, brief the agents over iceoryx2, run the clock, referee the
//! ground truth, record the flight, end the mission and stop every agent.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::scenario::ClockMode;
use config::transport::{
    BlobPub, Listen, Notify, Pub, Sub, Transport, TransportError, send_blob, wait_for_event,
};
use config::wire::{
    Assignment, ClockCommand, ClockTick, ObstacleReport, PredictionSample, ReplanRequest, StepReport,
    TelemetrySample,
};
use config::{Map, ReferencePath, Scenario};
use iceoryx2::port::update_connections::UpdateConnections;

use crate::events::{EventKind, EventLog};
use crate::mission::{Mission, SurvivorState};
use crate::mob::{MobEvent, MobMeter, MobSettings, log_mob_event};
use crate::obstacles::{Detection, ObstacleTracker, ReplanCause, parked_solid};
use crate::planner::{LegRequest, MissionPlan, PlanError, Planner, PlannerSettings, plan_leg, plan_scenario};
use crate::recorder::recording::McapRecorder;
use crate::recorder::{
    AgentRow, FlightRecorder, MessageCounts, RecorderError, RunSummary, SolveTimes, write_agent_table,
};
use crate::referee::{Referee, RefereeSettings};

pub use args::WorldArgs;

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

struct Ports {
    brief: BlobPub,
    plans: Vec<BlobPub>,
    /// One per vehicle, by id.
    assignments: Vec<Pub<Assignment>>,
    clock: Pub<ClockTick>,
    clock_event: Notify,
    reports: Sub<StepReport>,
    telemetry: Sub<TelemetrySample>,
    /// The vehicles' solves, for the recording; drained every tick.
    predictions: Sub<PredictionSample>,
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
            .map_err(|e| TransportError::connect("brief", e))?;
        for p in &self.plans {
            p.update_connections()
                .map_err(|e| TransportError::connect("plan", e))?;
        }
        for a in &self.assignments {
            a.update_connections()
                .map_err(|e| TransportError::connect("assignment", e))?;
        }
        Ok(())
    }

    fn tick(&self, tick: u64, time_s: f64, command: ClockCommand) -> Result<(), TransportError> {
        self.clock
            .send_copy(ClockTick {
                tick,
                time_s,
                command: command as u32,
                reserved: 0,
            })
            .map_err(|e| TransportError::send("clock tick", e))?;
        self.clock_event
            .notify()
            .map_err(|e| TransportError::notify("clock event", e))?;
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
    /// `flight.mcap`, unless the run was started with `--no-mcap`.
    mcap: Option<McapRecorder>,
    referee: Referee,
    /// Every event of the run, the referee's judgments and the world's actions, in order.
    events: EventLog,
    /// The mob at corridor mouths (docs/COORDINATION.md), and its events of the tick.
    mob: MobMeter,
    mob_events: Vec<MobEvent>,
    /// The buildings, for finding corridors on new plans.
    map: &'a Map,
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
    let map = Map::from_spec(&s.map);
    let mut world = World::start(args, &map, stop)?;
    let tick_s = s.clock.tick_ms as f64 / 1000.0;
    let max_ticks = (s.mission.time_limit_s / tick_s).ceil() as u64;
    let mut faults = FaultSchedule::new(args);
    let mut tick_samples: Vec<TelemetrySample> = Vec::with_capacity(world.agents.len());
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
        world.apply_faults(&mut faults, start_s, &mut request, stop)?;
        world.pace(&run_start, start_s);
        world.sense(tick, start_s)?;
        world.ports.tick(tick, time_s, ClockCommand::Step)?;
        match s.clock.mode {
            ClockMode::Lockstep => world.collect_lockstep(tick, start_s, stop)?,
            ClockMode::Wall => world.collect_wall(tick, start_s, time_s, &run_start, stop)?,
        }
        world.take_obstacle_reports(time_s)?;
        let summary = world.judge_and_record(time_s, &mut tick_samples)?;
        sim_s = time_s;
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

/// The scheduled kills and restarts, each in time order with how far the run has got.
struct FaultSchedule {
    kills: DueOrders,
    restarts: DueOrders,
}

impl FaultSchedule {
    fn new(args: &WorldArgs) -> FaultSchedule {
        FaultSchedule {
            kills: DueOrders::new(&args.kills),
            restarts: DueOrders::new(&args.restarts),
        }
    }
}

/// Orders sorted by time, taken one by one as they fall due.
struct DueOrders {
    orders: Vec<AgentOrder>,
    next: usize,
}

impl DueOrders {
    fn new(orders: &[AgentOrder]) -> DueOrders {
        let mut orders = orders.to_vec();
        orders.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        DueOrders { orders, next: 0 }
    }

    /// The next order due at or before `time_s`, if any.
    fn due(&mut self, time_s: f64) -> Option<AgentOrder> {
        let order = *self.orders.get(self.next).filter(|o| o.at_s <= time_s + 1e-9)?;
        self.next += 1;
        Some(order)
    }
}

impl<'a> World<'a> {
    /// Plans the mission on `map`, opens the ports, waits until every agent has joined and
    /// starts the silence clocks.
    fn start(args: &'a WorldArgs, map: &'a Map, stop: &AtomicBool) -> Result<World<'a>, WorldError> {
        let s = &args.scenario;
        let n = s.vehicles.count as usize;
        let plan = plan_scenario(s, map)?;
        let limits = config::ipc::RunLimits::for_run(n, s.radio_cell_capacity() as usize);
        let transport = Transport::join_with(&args.run, &args.root, limits, "world")?;
        let ports = open_ports(&transport, s, &plan)?;
        let mut plans = vec![None; n];
        let mut mob = MobMeter::new(n, MobSettings::default());
        for v in &plan.vehicles {
            if let Some(slot) = plans.get_mut(v.id as usize) {
                *slot = Some(v.reference.clone());
            }
            mob.set_reference(v.id, &v.reference, 0.0, map);
        }
        let mut world = World {
            args,
            transport,
            ports,
            mission: Mission::new(s),
            planner: Planner::new(s, map, PlannerSettings::default()),
            recorder: FlightRecorder::create(&args.out_dir)?,
            mcap: if args.mcap {
                let live = args.live.as_deref();
                Some(McapRecorder::create(&args.out_dir, s, map, &plans, live)?)
            } else {
                None
            },
            referee: Referee::new(s, map, RefereeSettings::default()),
            events: EventLog::new(),
            mob,
            mob_events: Vec::with_capacity(n),
            map,
            agents: vec![AgentStatus::default(); n],
            last_sample: vec![None; n],
            samples: vec![None; n],
            solve_ms: Vec::with_capacity(n * 2048),
            obstacles: ObstacleTracker::new(s),
            detections: Vec::with_capacity(n * s.obstacles.len()),
            reports_in: Vec::with_capacity(n),
            plans,
        };
        wait_for_agents(args, &world.ports, &mut world.agents, stop)?;
        // Silence counts from the start of the clock, not from each agent's join: starting
        // hundreds of processes on two cores takes longer than the silence timeout.
        let clock_start = Instant::now();
        for a in &mut world.agents {
            a.last_heard = Some(clock_start);
        }
        Ok(world)
    }
}

impl World<'_> {
    /// Kills and restarts due at or before `start_s` happen now, and the tick waits until each
    /// is done (the loss detected, the replacement joined), so a lockstep run with faults stays
    /// deterministic.
    fn apply_faults(
        &mut self,
        faults: &mut FaultSchedule,
        start_s: f64,
        request: &mut impl FnMut(WorldLine),
        stop: &AtomicBool,
    ) -> Result<(), WorldError> {
        while let Some(order) = faults.kills.due(start_s) {
            self.kill(order.id, start_s, request)?;
        }
        while let Some(order) = faults.restarts.due(start_s) {
            self.restart(order.id, start_s, request, stop)?;
        }
        Ok(())
    }

    /// With `--speed X`, sleeps until `start_s` / X of wall time has passed since `run_start`.
    fn pace(&self, run_start: &Instant, start_s: f64) {
        if let Some(speed) = self.args.speed {
            let due = *run_start + Duration::from_secs_f64(start_s / speed);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
    }

    /// Judges the tick's telemetry (it becomes each vehicle's last sample), records it and the
    /// new events, and records arrivals in the mission; the referee's summary so far.
    fn judge_and_record(
        &mut self,
        time_s: f64,
        tick_samples: &mut Vec<TelemetrySample>,
    ) -> Result<crate::referee::RefereeSummary, WorldError> {
        tick_samples.clear();
        for (slot, last) in self.samples.iter_mut().zip(self.last_sample.iter_mut()) {
            if let Some(sample) = slot.take() {
                *last = Some(sample);
                tick_samples.push(sample);
            }
        }
        self.referee.observe_tick(tick_samples);
        self.referee.observe_obstacles(self.obstacles.truth(time_s));
        self.events.extend(self.referee.new_events());
        self.mob_events.clear();
        let mob_events = &mut self.mob_events;
        self.mob.observe_tick(tick_samples, |e| mob_events.push(e));
        for &e in &self.mob_events {
            log_mob_event(&mut self.events, self.mob.mouths(), time_s, e);
        }
        self.record_tick(time_s, tick_samples)?;
        Ok(self.referee.summary())
    }
}
impl World<'_> {
    /// Takes every step report that has arrived.
    pub(super) fn drain_reports(&mut self) -> Result<(), WorldError> {
        while let Some(r) = self
            .ports
            .reports
            .receive()
            .map_err(|e| TransportError::receive("step reports", e))?
        {
            take_report(&r, &mut self.agents, &mut self.solve_ms);
        }
        Ok(())
    }

    /// Waits until every live agent reported `tick`; dead or silent agents are lost.
    pub(super) fn collect_lockstep(
        &mut self,
        tick: u64,
        start_s: f64,
        stop: &AtomicBool,
    ) -> Result<(), WorldError> {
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
    pub(super) fn collect_wall(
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
}

mod args;
mod faults;
mod ports;
mod record;
mod replans;

use ports::{erased, open_ports, take_report, take_telemetry, wait_for_agents};
