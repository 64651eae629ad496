//! One vehicle as an OS process: join the run, get the brief, the plan and the assignment from
//! the world over iceoryx2, then step plant and replanner on the world's clock (lockstep) or on
//! its own (wall), broadcasting on the radio and reporting ground truth on telemetry.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::scenario::ClockMode;
use config::transport::{
    BlobSub, Listen, Notify, Pub, ServiceKind, Sub, Transport, TransportError, receive_latest_blob,
    wait_for_event,
};
use config::wire::{
    Assignment, ClockCommand, ClockTick, ObstacleReport, ReplanRequest, StepReport, TelemetrySample,
    VehicleMode, VehicleState,
};
use config::{Map, ReferencePath, Scenario};
use nalgebra::Vector3;

use crate::obstacles::Learned;
use crate::pacer::ReferencePacer;
use crate::radio_link::{RadioLink, RadioLinkError};
use crate::stuck::StuckWatch;
use crate::vehicle::Vehicle;
use config::layout::{PATH_BLOCK_MARGIN_M, TOWN_MARGIN_M};

/// How far ahead on its reference a vehicle looks for a sensed obstacle that blocks it (s).
const BLOCK_LOOKAHEAD_S: f64 = 6.0;

/// Shared obstacle reports held until the tick after they were sent (lockstep determinism).
const SHARED_CAPACITY: usize = 64;

/// How often an agent repeats "ready" until the clock starts (the world may have missed it).
const READY_REPEAT: Duration = Duration::from_secs(1);

/// How the launcher started this agent.
#[derive(Debug, Clone)]
pub struct AgentArgs {
    /// Run id.
    pub run: String,
    /// iceoryx2 root directory of the run.
    pub root: String,
    /// Vehicle id.
    pub id: u32,
    /// Vehicles in the run (sizes every service's limits; must match the world's).
    pub agents: usize,
    /// How long to wait for the world's brief, plan and assignment.
    pub join_timeout: Duration,
    /// How long the world may stay silent before this agent holds and exits.
    pub world_timeout: Duration,
}

/// How an agent's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentExit {
    /// The world said stop.
    Stopped,
    /// The world went silent; the vehicle held position and exited.
    WorldLost,
    /// A termination signal arrived.
    Interrupted,
}

/// Why an agent could not run.
#[derive(Debug, thiserror::Error)]
pub enum AgentRunError {
    /// An iceoryx2 port or node failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The radio could not be opened.
    #[error(transparent)]
    Radio(#[from] RadioLinkError),
    /// The world never sent what the agent needs.
    #[error("agent {id}: no {what} from the world within {seconds:.0} s")]
    JoinTimeout {
        /// Vehicle id.
        id: u32,
        /// What was missing.
        what: &'static str,
        /// How long it waited.
        seconds: f64,
    },
    /// A blob from the world did not decode.
    #[error("agent {id}: the world's {what} does not decode: {reason}")]
    BadBlob {
        /// Vehicle id.
        id: u32,
        /// Which blob.
        what: &'static str,
        /// The decoder's message.
        reason: String,
    },
    /// The vehicle itself failed.
    #[error("agent {id}: {source}")]
    Vehicle {
        /// Vehicle id.
        id: u32,
        /// The vehicle's error.
        source: crate::AgentError,
    },
}

/// What the agent holds from the world.
struct Brief {
    scenario: Scenario,
    map: Map,
    plan: ReferencePath,
    assignment: Assignment,
}

/// The agent's ports apart from the radio.
struct Ports {
    brief: BlobSub,
    plan: BlobSub,
    assignments: Sub<Assignment>,
    clock: Sub<ClockTick>,
    clock_event: Listen,
    telemetry: Pub<TelemetrySample>,
    reports: Pub<StepReport>,
    report_event: Notify,
    /// This vehicle's obstacle sensor (the world's sensor model).
    sensor: Sub<ObstacleReport>,
    /// Obstacles shared by the swarm and replans asked of the world.
    obstacles_out: Pub<ObstacleReport>,
    obstacles_in: Sub<ObstacleReport>,
    /// Replans asked of the world from where the vehicle is stuck.
    replans_out: Pub<ReplanRequest>,
}

fn decode<T: serde::de::DeserializeOwned>(
    id: u32,
    what: &'static str,
    bytes: &[u8],
) -> Result<T, AgentRunError> {
    serde_json::from_slice(bytes).map_err(|e| AgentRunError::BadBlob {
        id,
        what,
        reason: e.to_string(),
    })
}

fn send<T: Copy + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    p: &Pub<T>,
    value: T,
    what: &str,
) -> Result<(), TransportError> {
    p.send_copy(value)
        .map(|_| ())
        .map_err(|e| TransportError::of(what, e))
}

/// Runs vehicle `args.id` until the world stops the run, the world is lost, or `stop` is set.
pub fn run_agent(args: &AgentArgs, stop: &AtomicBool) -> Result<AgentExit, AgentRunError> {
    let id = args.id;
    let transport = Transport::join(&args.run, &args.root, args.agents, &format!("agent-{id}"))?;
    let names = transport.names().clone();
    let ports = Ports {
        brief: transport.blob_subscriber(&names.brief())?,
        plan: transport.blob_subscriber(&names.plan(id))?,
        assignments: transport.subscriber(&names.assignments(), ServiceKind::Assignments)?,
        clock: transport.subscriber(&names.clock(), ServiceKind::Clock)?,
        clock_event: transport.listener(&names.clock_event())?,
        telemetry: transport.publisher(&names.telemetry(), ServiceKind::Report)?,
        reports: transport.publisher(&names.step_reports(), ServiceKind::Report)?,
        report_event: transport.notifier(&names.report_event())?,
        sensor: transport.subscriber(&names.sensor(id), ServiceKind::Report)?,
        obstacles_out: transport.publisher(&names.obstacle_reports(), ServiceKind::Report)?,
        obstacles_in: transport.subscriber(&names.obstacle_reports(), ServiceKind::Report)?,
        replans_out: transport.publisher(&names.replan_requests(), ServiceKind::Report)?,
    };
    let Some(brief) = wait_for_brief(args, &ports, stop)? else {
        return Ok(AgentExit::Interrupted);
    };
    let mut agent = FlyingAgent::new(args, &transport, brief)?;
    // Ready: the world starts the clock when every agent has reported tick 0.
    agent.report(&ports, 0, None)?;
    match agent.brief.scenario.clock.mode {
        ClockMode::Lockstep => agent.run_lockstep(args, &transport, &ports, stop),
        ClockMode::Wall => agent.run_wall(args, &transport, &ports, stop),
    }
}

fn wait_for_brief(
    args: &AgentArgs,
    ports: &Ports,
    stop: &AtomicBool,
) -> Result<Option<Brief>, AgentRunError> {
    let id = args.id;
    let start = Instant::now();
    let (mut scenario, mut plan, mut assignment) = (None, None, None);
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        if scenario.is_none()
            && let Some(bytes) = receive_latest_blob(&ports.brief)?
        {
            scenario = Some(decode::<Scenario>(id, "brief", &bytes)?);
        }
        if plan.is_none()
            && let Some(bytes) = receive_latest_blob(&ports.plan)?
        {
            plan = Some(decode::<ReferencePath>(id, "plan", &bytes)?);
        }
        while let Some(a) = ports
            .assignments
            .receive()
            .map_err(|e| TransportError::of("assignments", e))?
        {
            if a.id == id && assignment.is_none_or(|old: Assignment| a.version >= old.version) {
                assignment = Some(*a);
            }
        }
        if let (Some(s), Some(p), Some(a)) = (&scenario, &plan, &assignment) {
            let map = Map::from_spec(&s.map);
            return Ok(Some(Brief {
                scenario: s.clone(),
                map,
                plan: p.clone(),
                assignment: *a,
            }));
        }
        if start.elapsed() > args.join_timeout {
            let what = if scenario.is_none() {
                "brief"
            } else if plan.is_none() {
                "plan"
            } else {
                "assignment"
            };
            return Err(AgentRunError::JoinTimeout {
                id,
                what,
                seconds: args.join_timeout.as_secs_f64(),
            });
        }
        // Hundreds of agents may be waiting on two cores: poll gently.
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The vehicle in flight with everything it needs each tick.
struct FlyingAgent {
    id: u32,
    brief: Brief,
    vehicle: Vehicle,
    radio: RadioLink,
    tick_s: f64,
    broadcast_every: u64,
    band: Option<(f64, f64)>,
    town_min_m: [f64; 2],
    town_max_m: [f64; 2],
    deadline_misses: u32,
    /// Wall mode: how late each step started against its schedule.
    lateness: crate::lateness::LatenessHistogram,
    last_solve: Option<crate::SolveReport>,
    /// Solves so far per [`config::wire::SOLVE_EXITS`].
    solve_exits: [u32; config::wire::SOLVE_EXIT_KINDS],
    pacer: ReferencePacer,
    /// Shared reports of this tick, applied at the next one.
    shared: Vec<ObstacleReport>,
    /// Whether it is stuck behind its reference (asks the world for a plan once per plan).
    stuck: StuckWatch,
    /// Whether it joined a clock already running (a replacement), so missed the preflight.
    joined_late: bool,
}

impl FlyingAgent {
    fn new(args: &AgentArgs, transport: &Transport, brief: Brief) -> Result<FlyingAgent, AgentRunError> {
        let id = args.id;
        let s = &brief.scenario;
        let mut vehicle = Vehicle::new(s, id).map_err(|source| AgentRunError::Vehicle { id, source })?;
        if s.clock.mode == ClockMode::Lockstep {
            // A wall-time budget would make lockstep results depend on machine load; the
            // iteration cap alone bounds each solve there.
            vehicle.lift_time_budget();
        }
        let band = s
            .team_of(id)
            .map(|(t, _)| (s.teams[t].altitude_min_m, s.teams[t].altitude_max_m));
        let (lo, hi) = s.cells.extent_m();
        let radio = RadioLink::open(transport, id, s, vehicle.position_m())?;
        Ok(FlyingAgent {
            id,
            tick_s: s.clock.tick_ms as f64 / 1000.0,
            broadcast_every: (s.radio.broadcast_period_ms / s.clock.tick_ms).max(1) as u64,
            band,
            town_min_m: [lo[0] - TOWN_MARGIN_M, lo[1] - TOWN_MARGIN_M],
            town_max_m: [hi[0] + TOWN_MARGIN_M, hi[1] + TOWN_MARGIN_M],
            vehicle,
            radio,
            brief,
            deadline_misses: 0,
            lateness: Default::default(),
            last_solve: None,
            solve_exits: [0; config::wire::SOLVE_EXIT_KINDS],
            pacer: ReferencePacer::default(),
            shared: Vec::with_capacity(SHARED_CAPACITY),
            stuck: StuckWatch::default(),
            joined_late: false,
        })
    }

    fn band_here(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        let inside = p.x >= self.town_min_m[0]
            && p.x <= self.town_max_m[0]
            && p.y >= self.town_min_m[1]
            && p.y <= self.town_max_m[1];
        if inside { self.band } else { None }
    }

    /// Takes a newer plan or assignment from the world, if one was sent (reallocation).
    fn refresh_mission(&mut self, ports: &Ports) -> Result<(), AgentRunError> {
        while let Some(a) = ports
            .assignments
            .receive()
            .map_err(|e| TransportError::of("assignments", e))?
        {
            if a.id == self.id && a.version > self.brief.assignment.version {
                self.brief.assignment = *a;
            }
        }
        if let Some(bytes) = receive_latest_blob(&ports.plan)? {
            self.brief.plan = decode(self.id, "plan", &bytes)?;
            self.pacer = ReferencePacer::default();
            // A new plan may be blocked again; it deserves its own request.
            self.vehicle.obstacles_mut().new_plan();
            self.stuck.new_plan();
        }
        Ok(())
    }

    /// Asks the world for a plan from here when the vehicle has stayed behind its reference
    /// without moving on: the MPC is caught in a local minimum (a corner, a cul-de-sac) that
    /// only the global planner gets it out of (§II-C).
    fn watch_for_stuck(
        &mut self,
        ports: &Ports,
        tick: u64,
        time_s: f64,
        p: Vector3<f64>,
    ) -> Result<(), AgentRunError> {
        let (reference, _) = self.brief.plan.at(time_s);
        if self.stuck.observe(time_s, p, Vector3::from(reference)) {
            tracing::info!(
                id = self.id,
                "stuck behind the reference: asking the world for a new plan"
            );
            let ask = ReplanRequest {
                tick,
                time_s,
                position_m: [p.x, p.y, p.z],
                vehicle: self.id,
                reserved: 0,
            };
            send(&ports.replans_out, ask, "replan request")?;
        }
        Ok(())
    }

    /// Takes this tick's detections and the neighbours' shared obstacles into the local map;
    /// shares what is new and asks the world for a new plan when a fixed obstacle blocks the
    /// reference ahead.
    fn take_obstacles(
        &mut self,
        ports: &Ports,
        tick: u64,
        p0: Vector3<f64>,
        t0_s: f64,
    ) -> Result<(), AgentRunError> {
        let id = self.id;
        let s = &self.brief.scenario;
        let (range_m, noise_m, share) = (s.sensing.range_m, s.sensing.noise_m, s.sensing.share);
        let radio_m = s.radio.sensing_range_m;
        let clearance_m = s.vehicles.radius_m + PATH_BLOCK_MARGIN_M;
        let set = self.vehicle.obstacles_mut();
        set.expire(t0_s);
        while let Some(r) = ports
            .sensor
            .receive()
            .map_err(|e| TransportError::of("sensor", e))?
        {
            let r = *r;
            if r.observer == id && set.sense(&r, p0, range_m, noise_m) == Learned::New {
                tracing::info!(id, track = r.track, range_m = r.range_m, "obstacle sensed");
                if share {
                    send(&ports.obstacles_out, r, "obstacle share")?;
                }
            }
        }
        if share {
            // A report sent this tick (by a neighbour that stepped first) waits for the next,
            // so what a vehicle knows never depends on the order the agents stepped in.
            let mut k = 0;
            while k < self.shared.len() {
                if self.shared[k].tick < tick {
                    let r = self.shared.swap_remove(k);
                    set.hear(&r, id, p0, radio_m);
                } else {
                    k += 1;
                }
            }
            while let Some(r) = ports
                .obstacles_in
                .receive()
                .map_err(|e| TransportError::of("obstacles", e))?
            {
                let r = *r;
                if r.observer == id {
                    continue;
                }
                if r.tick < tick {
                    set.hear(&r, id, p0, radio_m);
                } else if self.shared.len() < self.shared.capacity() {
                    self.shared.push(r);
                }
            }
        }
        if let Some(track) = set.blocking(&self.brief.plan, t0_s, BLOCK_LOOKAHEAD_S, clearance_m) {
            set.mark_asked(track);
            if let Some(k) = set.get(track) {
                let mut ask = k.report;
                ask.tick = tick;
                ask.observer = id;
                ask.observer_m = [p0.x, p0.y, p0.z];
                ask.blocks_path = 1;
                tracing::info!(id, track, "reference blocked: asking the world for a new plan");
                send(&ports.obstacles_out, ask, "replan request")?;
            }
        }
        Ok(())
    }

    /// One tick: hear the radio, step the vehicle to the end of tick `tick`, publish.
    fn step(&mut self, transport: &Transport, ports: &Ports, tick: u64) -> Result<(), AgentRunError> {
        let id = self.id;
        let t0_s = (tick - 1) as f64 * self.tick_s;
        let p0 = self.vehicle.position_m();
        self.take_obstacles(ports, tick, p0, t0_s)?;
        let table = self.vehicle.neighbours_mut();
        if tick == 1 && !self.joined_late {
            // Only a vehicle flying from the start hears the preflight exchange; a replacement
            // launched later learns of its neighbours by radio.
            table.hear_launch_manifest(&self.brief.scenario, id);
        }
        self.radio.deliver(tick, p0, |state| {
            let newer = table.get(state.id).is_none_or(|n| state.time_s > n.time_s);
            if newer {
                table.update(
                    state.id,
                    state.time_s,
                    state.position_m.into(),
                    state.velocity_mps.into(),
                );
            }
        });
        self.pacer.pace(&mut self.brief.plan, t0_s, self.tick_s, p0);
        let band = self.band_here(p0);
        let out = self
            .vehicle
            .step(t0_s, self.tick_s, &self.brief.plan, &self.brief.map, band)
            .map_err(|source| AgentRunError::Vehicle { id, source })?;
        if let Some(r) = out.solve {
            self.last_solve = Some(r);
            self.solve_exits[r.exit.index()] += 1;
        }
        let target = Vector3::from(self.brief.assignment.target_m);
        let arrived = (out.position_m - target).norm() <= self.brief.scenario.mission.arrival_radius_m;
        if !arrived {
            self.watch_for_stuck(ports, tick, out.time_s, out.position_m)?;
        }
        let mode = if arrived {
            VehicleMode::Arrived
        } else {
            VehicleMode::Cruise
        } as u32;
        let (reference, _) = self.brief.plan.at(out.time_s);
        let to_array = |v: Vector3<f64>| [v.x, v.y, v.z];
        send(
            &ports.telemetry,
            TelemetrySample {
                tick,
                time_s: out.time_s,
                position_m: to_array(out.position_m),
                velocity_mps: to_array(out.velocity_mps),
                attitude_rad: to_array(out.attitude_rad),
                reference_m: reference,
                id,
                mode,
            },
            "telemetry send",
        )?;
        if tick.is_multiple_of(self.broadcast_every) {
            self.radio.follow(transport, out.position_m, tick)?;
            self.radio.broadcast(VehicleState {
                sequence: 0,
                tick,
                time_s: out.time_s,
                position_m: to_array(out.position_m),
                velocity_mps: to_array(out.velocity_mps),
                id,
                mode,
            })?;
        }
        let solve = out.solve;
        self.report(ports, tick, solve)
    }

    fn report(
        &mut self,
        ports: &Ports,
        tick: u64,
        solve: Option<crate::SolveReport>,
    ) -> Result<(), AgentRunError> {
        let c = self.radio.counters;
        let (solve_time_ns, iterations) = match solve {
            Some(r) => (((r.solve_time_s * 1e9) as u64).max(1), r.iterations),
            None => (0, 0),
        };
        send(
            &ports.reports,
            StepReport {
                tick,
                solve_time_ns,
                id: self.id,
                iterations,
                messages_sent: c.sent,
                messages_received: c.received,
                messages_out_of_range: c.out_of_range,
                deadline_misses: self.deadline_misses,
                messages_lost: c.lost,
                messages_rejected: c.rejected,
                loop_late_p99_us: self.lateness.recent_p99_us().min(u64::from(u32::MAX)) as u32,
                loop_late_max_us: self.lateness.max_us().min(u64::from(u32::MAX)) as u32,
                solve_exits: self.solve_exits,
                safety_interventions: self.vehicle.safety().interventions,
                reserved: 0,
            },
            "step report send",
        )?;
        ports
            .report_event
            .notify()
            .map_err(|e| TransportError::of("report event", e))?;
        Ok(())
    }

    fn run_lockstep(
        &mut self,
        args: &AgentArgs,
        transport: &Transport,
        ports: &Ports,
        stop: &AtomicBool,
    ) -> Result<AgentExit, AgentRunError> {
        let mut last_heard = Instant::now();
        let mut last_tick = 0u64;
        let mut last_ready = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(AgentExit::Interrupted);
            }
            if last_tick == 0 && last_ready.elapsed() > READY_REPEAT {
                // Until the clock starts, say "ready" again: the world may have missed it.
                last_ready = Instant::now();
                self.report(ports, 0, None)?;
            }
            // Woken by the world's clock event; the timeout bounds the wait for a dead world.
            wait_for_event(&ports.clock_event, Duration::from_millis(50))?;
            while let Some(tick) = ports
                .clock
                .receive()
                .map_err(|e| TransportError::of("clock", e))?
            {
                last_heard = Instant::now();
                if tick.command == ClockCommand::Stop as u32 {
                    return Ok(AgentExit::Stopped);
                }
                if tick.tick <= last_tick {
                    continue;
                }
                last_tick = tick.tick;
                self.refresh_mission(ports)?;
                self.step(transport, ports, tick.tick)?;
            }
            // Before the first tick the world is waiting for the rest of the swarm to join.
            let patience = if last_tick == 0 {
                args.join_timeout
            } else {
                args.world_timeout
            };
            if last_heard.elapsed() > patience {
                tracing::warn!(
                    id = self.id,
                    "world silent for {patience:?}: holding position and exiting"
                );
                return Ok(AgentExit::WorldLost);
            }
        }
    }

    fn run_wall(
        &mut self,
        args: &AgentArgs,
        transport: &Transport,
        ports: &Ports,
        stop: &AtomicBool,
    ) -> Result<AgentExit, AgentRunError> {
        // The world's first tick is the common start signal; from then on the agent paces
        // itself on the monotonic clock, as flight software would.
        let go = Instant::now();
        let mut last_ready = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(AgentExit::Interrupted);
            }
            if last_ready.elapsed() > READY_REPEAT {
                last_ready = Instant::now();
                self.report(ports, 0, None)?;
            }
            wait_for_event(&ports.clock_event, Duration::from_millis(50))?;
            if let Some(tick) = ports
                .clock
                .receive()
                .map_err(|e| TransportError::of("clock", e))?
            {
                if tick.command == ClockCommand::Stop as u32 {
                    return Ok(AgentExit::Stopped);
                }
                self.joined_late = tick.tick > 1;
                break;
            }
            // The world starts the clock once the whole swarm has joined.
            if go.elapsed() > args.join_timeout {
                return Ok(AgentExit::WorldLost);
            }
        }
        let start = Instant::now();
        let tick_period = Duration::from_secs_f64(self.tick_s);
        let mut tick = 0u64;
        let mut last_heard = Instant::now();
        loop {
            tick += 1;
            if stop.load(Ordering::Relaxed) {
                return Ok(AgentExit::Interrupted);
            }
            while let Some(t) = ports
                .clock
                .receive()
                .map_err(|e| TransportError::of("clock", e))?
            {
                last_heard = Instant::now();
                if t.command == ClockCommand::Stop as u32 {
                    return Ok(AgentExit::Stopped);
                }
            }
            // How late this step starts against its schedule: the loop's jitter.
            let scheduled = start + tick_period * (tick - 1) as u32;
            self.lateness
                .record(Instant::now().saturating_duration_since(scheduled));
            self.refresh_mission(ports)?;
            self.step(transport, ports, tick)?;
            let deadline = start + tick_period * tick as u32;
            let now = Instant::now();
            if now > deadline {
                self.deadline_misses += 1;
            } else {
                std::thread::sleep(deadline - now);
            }
            if last_heard.elapsed() > args.world_timeout {
                return Ok(AgentExit::WorldLost);
            }
        }
    }
}
