//! The world as an OS process: plan, brief the agents over iceoryx2, run the clock, referee the
//! ground truth, record the flight, end the mission and stop every agent.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::scenario::ClockMode;
use config::wire::{
    Assignment, ClockCommand, ClockTick, ObstacleReport, ReplanRequest, StepReport, TelemetrySample,
};
use config::{Map, OrdersRef, ReferencePath, Scenario};
use iceoryx2::port::update_connections::UpdateConnections;
use plumbing::transport::{
    BlobPub, Listen, Notify, Pub, Sub, Transport, TransportError, send_blob, wait_for_event,
};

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
    #[error("agents {missing:?} did not join: none joined for {seconds:.0} s")]
    JoinTimeout {
        /// Ids that never reported ready.
        missing: Vec<u32>,
        /// How long the world waited with no agent joining.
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
    /// Each vehicle's orders, by id.
    orders: Vec<BlobPub>,
    /// The assignment and reference version last sent to each vehicle, by id (the reference
    /// itself is the world's `plans`).
    orders_sent: Vec<(Assignment, u64)>,
    clock: Pub<ClockTick>,
    clock_event: Notify,
    report_event: Listen,
    /// Each vehicle's simulated obstacle sensor.
    sensors: Vec<Pub<ObstacleReport>>,
}

impl Ports {
    /// Delivers history (the brief, the orders) to agents that joined since the last call.
    fn welcome_late_joiners(&self) -> Result<(), TransportError> {
        self.brief
            .update_connections()
            .map_err(|e| TransportError::connect("brief", e))?;
        for p in &self.orders {
            p.update_connections()
                .map_err(|e| TransportError::connect("orders", e))?;
        }
        Ok(())
    }

    /// Changes vehicle `id`'s assignment or reference version with `change` and sends its
    /// orders, with `reference` as the path.
    fn send_orders(
        &mut self,
        id: u32,
        reference: &ReferencePath,
        change: impl FnOnce(&mut Assignment, &mut u64),
    ) -> Result<(), WorldError> {
        let (Some((assignment, plan_version)), Some(publisher)) = (
            self.orders_sent.get_mut(id as usize),
            self.orders.get(id as usize),
        ) else {
            return Ok(());
        };
        change(assignment, plan_version);
        let orders = OrdersRef {
            assignment,
            plan_version: *plan_version,
            reference,
        };
        let bytes = erased::Json::to_json(&orders).map_err(|reason| WorldError::Encode {
            what: "orders",
            reason,
        })?;
        send_blob(publisher, &bytes)?;
        Ok(())
    }

    /// Issues ticks `tick` to `until` (one tick when equal) and wakes the agents.
    fn tick(&self, tick: u64, until: u64, time_s: f64, command: ClockCommand) -> Result<(), TransportError> {
        self.clock
            .send_copy(ClockTick {
                tick,
                until,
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
    /// The report of the latest tick the world has reached (later ones wait in the inbox).
    last_report: Option<StepReport>,
    /// The latest tick reported, reached or not.
    reported_tick: u64,
    /// Telemetry samples recorded: the control steps it flew.
    control_steps: u64,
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
    /// A pidfd per local vehicle process, polled before anything reads the node list, and the
    /// departures of the vehicles of other hosts.
    watch: watch::VehicleWatch,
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
    /// What the vehicles sent, held until the world reaches its tick.
    inbox: Inbox,
    /// Windows of ticks issued so far.
    windows: u64,
    /// Wall time from the world's start to every agent joined (s).
    join_s: f64,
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

    let mut tick = 1;
    // The window already issued, when the world could issue it before judging the last one.
    let mut issued: Option<u64> = None;
    'run: while tick <= max_ticks {
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let until = match issued.take() {
            Some(until) => until,
            None => {
                let start_s = (tick - 1) as f64 * tick_s;
                world.apply_faults(&mut faults, start_s, &mut request, stop)?;
                world.issue_window(tick, max_ticks, &faults, &run_start)?
            }
        };
        for k in tick..=until {
            let time_s = k as f64 * tick_s;
            match s.clock.mode {
                ClockMode::Lockstep => world.collect_lockstep(k, time_s - tick_s, stop)?,
                ClockMode::Wall => world.collect_wall(k, time_s - tick_s, time_s, &run_start, stop)?,
            }
            world.take_obstacle_reports(k, time_s)?;
            world.promote_samples(&mut tick_samples);
            if k == until && world.may_issue_early(until + 1, max_ticks, &faults) {
                // The agents step the next window while the world judges and records this one.
                issued = Some(world.issue_window(until + 1, max_ticks, &faults, &run_start)?);
            }
            let summary = world.judge_and_record(k, time_s, &tick_samples)?;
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
                break 'run;
            }
            world.resume_askers(k, until, tick_s)?;
        }
        tick = until + 1;
    }
    world.ports.tick(u64::MAX, u64::MAX, sim_s, ClockCommand::Stop)?;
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
        let started = Instant::now();
        let s = &args.scenario;
        let n = s.vehicles.count as usize;
        let limits = config::ipc::RunLimits::for_world(n, s.radio_cell_capacity() as usize, s.clock.mode);
        let transport = Transport::join_with(&args.run, &args.root, limits, "world")?;
        // From here until the first tick the agents wait on the world: it beats all along.
        let mut heartbeat = Heartbeat::open(&transport)?;
        let plan = plan_with_heartbeat(&mut heartbeat, s, map)?;
        let (ports, uplink) = open_ports(&transport, s, &plan, &mut heartbeat)?;
        let watch = watch::VehicleWatch::open(&transport, s.vehicles.count as usize, &args.remote_agents)?;
        let mut plans = vec![None; n];
        let mut mob = MobMeter::new(n, MobSettings::default());
        for v in &plan.vehicles {
            if let Some(slot) = plans.get_mut(v.id as usize) {
                *slot = Some(v.reference.clone());
            }
            mob.set_reference(v.id, &v.reference, 0.0, map);
        }
        heartbeat.beat()?;
        let recorder = FlightRecorder::create(&args.out_dir)?;
        let mouths = mob.mouths().to_vec();
        crate::recorder::write_plan(&args.out_dir, &config::plan::PlanFile { plan, mouths })?;
        let mcap = if args.mcap {
            let live = args.live.as_deref();
            heartbeat.beat()?;
            Some(McapRecorder::create(&args.out_dir, s, map, &plans, live)?)
        } else {
            None
        };
        heartbeat.beat()?;
        let mut world = World {
            args,
            transport,
            ports,
            mission: Mission::new(s),
            planner: Planner::new(s, map, PlannerSettings::default()),
            recorder,
            mcap,
            referee: Referee::new(s, map, RefereeSettings::default()),
            events: EventLog::new(),
            mob,
            mob_events: Vec::with_capacity(n),
            map,
            agents: vec![AgentStatus::default(); n],
            watch,
            last_sample: vec![None; n],
            samples: vec![None; n],
            solve_ms: Vec::with_capacity(n * 2048),
            obstacles: ObstacleTracker::new(s),
            detections: Vec::with_capacity(n * s.obstacles.len()),
            reports_in: Vec::with_capacity(n),
            inbox: Inbox::new(uplink, n),
            windows: 0,
            join_s: 0.0,
            plans,
        };
        heartbeat.beat()?;
        wait_for_agents(
            args,
            &world.ports,
            &mut world.inbox,
            &mut world.agents,
            &mut heartbeat,
            stop,
        )?;
        world.join_s = started.elapsed().as_secs_f64();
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

    /// The tick's telemetry becomes each vehicle's last sample, and `tick_samples`.
    fn promote_samples(&mut self, tick_samples: &mut Vec<TelemetrySample>) {
        tick_samples.clear();
        for (slot, last) in self.samples.iter_mut().zip(self.last_sample.iter_mut()) {
            if let Some(sample) = slot.take() {
                *last = Some(sample);
                tick_samples.push(sample);
            }
        }
    }

    /// Judges the tick's telemetry, records it and the new events, and records arrivals in
    /// the mission; the referee's summary so far.
    fn judge_and_record(
        &mut self,
        tick: u64,
        time_s: f64,
        tick_samples: &[TelemetrySample],
    ) -> Result<crate::referee::RefereeSummary, WorldError> {
        self.referee.observe_tick(tick_samples);
        self.referee.observe_obstacles(self.obstacles.truth(time_s));
        self.events.extend(self.referee.new_events());
        self.mob_events.clear();
        let mob_events = &mut self.mob_events;
        self.mob.observe_tick(tick_samples, |e| mob_events.push(e));
        for &e in &self.mob_events {
            log_mob_event(&mut self.events, self.mob.mouths(), time_s, e);
        }
        self.record_tick(tick, time_s, tick_samples)?;
        Ok(self.referee.summary())
    }
}

mod args;
mod collect;
mod faults;
mod inbox;
mod ports;
mod record;
mod replans;
mod watch;
mod window;

use inbox::Inbox;
use ports::{
    Heartbeat, erased, open_ports, plan_with_heartbeat, take_report, take_telemetry, wait_for_agents,
};
