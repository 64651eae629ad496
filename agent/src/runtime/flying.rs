//! The vehicle in flight: one [`FlyingAgent::step`] per tick takes what the sensor and the radio
//! delivered, steps plant and replanner, and publishes the broadcast and the report with the
//! ground truth.

use config::Orders;
use config::scenario::ClockMode;
use config::wire::{
    PredictionSample, ReplanRequest, SOLVE_EXIT_KINDS, StepReport, TelemetrySample, Uplink, VehicleMode,
};
use nalgebra::Vector3;
use plumbing::transport::{Transport, TransportError, receive_latest_blob};

use super::link::{Brief, Ports, decode, send};
use super::{AgentArgs, AgentRunError};
use crate::coordination::{self, Coordination};
use crate::lateness::LatenessHistogram;
use crate::obstacles::intake::ObstacleIntake;
use crate::radio::link::RadioLink;
use crate::stuck::StuckWatch;
use crate::vehicle::Vehicle;
use config::layout::TOWN_MARGIN_M;

/// One vehicle in flight with its ports and everything it needs each tick.
pub struct FlyingAgent {
    pub(super) args: AgentArgs,
    transport: Transport,
    pub(super) ports: Ports,
    brief: Brief,
    vehicle: Vehicle,
    radio: RadioLink,
    pub(super) cadence: Cadence,
    /// The team's altitude band, flown inside the town's extent.
    airspace: Airspace,
    /// What its step reports say of its timing and solves.
    pub(super) health: StepHealth,
    obstacles: ObstacleIntake,
    /// What it asks the world for.
    pub(super) requests: Requests,
    /// Reference pacing, and coordination with neighbours when the scenario asks for it.
    coordination: Coordination,
}

/// The clock as the vehicle keeps it.
pub(super) struct Cadence {
    /// Simulated time of a tick (s).
    pub(super) tick_s: f64,
    /// Ticks between two state broadcasts.
    broadcast_every: u64,
    /// Whether it joined a clock already running (a replacement), so missed the preflight.
    pub(super) joined_late: bool,
}

/// Where the team's altitude band holds: inside the town's extent, with a margin.
#[derive(Debug, Clone, Copy)]
struct Airspace {
    band: Option<(f64, f64)>,
    town_min_m: [f64; 2],
    town_max_m: [f64; 2],
}

impl Airspace {
    /// The team's altitude band at `p`: inside the town's extent only.
    fn band_at(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        let inside = p.x >= self.town_min_m[0]
            && p.x <= self.town_max_m[0]
            && p.y >= self.town_min_m[1]
            && p.y <= self.town_max_m[1];
        if inside { self.band } else { None }
    }
}

/// What the vehicle's step reports say of its own timing and solves.
#[derive(Default)]
pub(super) struct StepHealth {
    pub(super) deadline_misses: u32,
    /// Wall mode: how late each step started against its schedule.
    pub(super) lateness: LatenessHistogram,
    /// Solves so far per [`config::wire::SOLVE_EXITS`].
    solve_exits: [u32; SOLVE_EXIT_KINDS],
}

/// What the vehicle asks the world for.
#[derive(Default)]
pub(super) struct Requests {
    /// Whether it is stuck behind its reference (asks the world for a plan once per plan).
    stuck: StuckWatch,
    /// Whether this step asked the world for something (a plan, or shared an obstacle):
    /// in a lockstep window the vehicle then waits for the world's answer before stepping on.
    pub(super) asked: bool,
}

impl FlyingAgent {
    pub(super) fn new(
        args: &AgentArgs,
        transport: Transport,
        ports: Ports,
        brief: Brief,
    ) -> Result<FlyingAgent, AgentRunError> {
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
        let radio = RadioLink::open(&transport, id, s, vehicle.position_m())?;
        let coordination = Coordination::new(
            id,
            &s.replanner,
            &brief.plan,
            &brief.map,
            vehicle.neighbours_mut(),
        );
        Ok(FlyingAgent {
            args: args.clone(),
            cadence: Cadence {
                tick_s: s.clock.tick_ms as f64 / 1000.0,
                broadcast_every: s.broadcast_every_ticks(),
                joined_late: false,
            },
            airspace: Airspace {
                band,
                town_min_m: [lo[0] - TOWN_MARGIN_M, lo[1] - TOWN_MARGIN_M],
                town_max_m: [hi[0] + TOWN_MARGIN_M, hi[1] + TOWN_MARGIN_M],
            },
            obstacles: ObstacleIntake::new(s, id),
            vehicle,
            radio,
            transport,
            ports,
            brief,
            health: StepHealth::default(),
            requests: Requests::default(),
            coordination,
        })
    }

    /// Lockstep or wall, as the scenario says.
    pub fn clock_mode(&self) -> ClockMode {
        self.brief.scenario.clock.mode
    }

    fn id(&self) -> u32 {
        self.args.id
    }

    /// The team's altitude band at `p`: inside the town's extent only.
    fn band_here(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        self.airspace.band_at(p)
    }

    /// Takes a newer plan or assignment from the world, if one was sent (a reallocation, a
    /// replan).
    pub(super) fn refresh_mission(&mut self) -> Result<(), AgentRunError> {
        let Some(bytes) = receive_latest_blob(&self.ports.orders)? else {
            return Ok(());
        };
        let orders: Orders = decode(self.id(), "orders", &bytes)?;
        let a = orders.assignment;
        if a.id == self.id() && a.version > self.brief.assignment.version {
            self.brief.assignment = a;
        }
        if orders.plan_version > self.brief.plan_version {
            self.brief.plan = orders.reference;
            self.brief.plan_version = orders.plan_version;
            // A new plan may be blocked again; it deserves its own request.
            self.vehicle.obstacles_mut().new_plan();
            self.requests.stuck.new_plan();
            self.coordination.new_plan(
                &self.brief.plan,
                self.brief.plan.start_time_s,
                &self.brief.map,
                self.vehicle.neighbours_mut(),
            );
        }
        Ok(())
    }

    /// Asks the world for a plan from here when the vehicle has stayed behind its reference
    /// without moving on: the MPC is caught in a local minimum (a corner, a cul-de-sac) that
    /// only the global planner gets it out of (§II-C).
    fn watch_for_stuck(&mut self, tick: u64, time_s: f64, p: Vector3<f64>) -> Result<(), AgentRunError> {
        let (reference, _) = self.brief.plan.at(time_s);
        if self.requests.stuck.observe(time_s, p, Vector3::from(reference)) {
            tracing::info!(
                id = self.id(),
                "stuck behind the reference: asking the world for a new plan"
            );
            let ask = ReplanRequest {
                tick,
                time_s,
                position_m: [p.x, p.y, p.z],
                vehicle: self.id(),
                reserved: 0,
            };
            send(&self.ports.uplink, Uplink::replan(ask), "replan request")?;
            self.requests.asked = true;
        }
        Ok(())
    }

    /// Takes this tick's detections and the neighbours' shared obstacles into the local map;
    /// shares what is new and asks the world for a new plan when a fixed obstacle blocks the
    /// reference ahead.
    fn take_obstacles(&mut self, tick: u64, p0: Vector3<f64>, t0_s: f64) -> Result<(), AgentRunError> {
        let set = self.vehicle.obstacles_mut();
        set.expire(t0_s);
        while let Some(r) = self
            .ports
            .sensor
            .receive()
            .map_err(|e| TransportError::receive("sensor", e))?
        {
            if r.observer != self.args.id {
                // A neighbour's report, relayed by the world.
                if self.obstacles.shares() {
                    self.obstacles.heard(*r);
                }
            } else if let Some(share) = self.obstacles.sensed(set, *r, p0) {
                send(&self.ports.uplink, Uplink::obstacle(share), "obstacle share")?;
                self.requests.asked = true;
            }
        }
        self.obstacles.release_held(set, tick, p0);
        if let Some(ask) = self
            .obstacles
            .blocked_request(set, &self.brief.plan, t0_s, tick, p0)
        {
            send(&self.ports.uplink, Uplink::obstacle(ask), "replan request")?;
            self.requests.asked = true;
        }
        Ok(())
    }

    /// Hears the radio's states delivered at tick `tick` (and, at tick 1, the launch manifest).
    fn hear_neighbours(&mut self, tick: u64, p0: Vector3<f64>) {
        let table = self.vehicle.neighbours_mut();
        if tick == 1 && !self.cadence.joined_late {
            // Only a vehicle flying from the start hears the preflight exchange; a replacement
            // launched later learns of its neighbours by radio.
            table.hear_launch_manifest(&self.brief.scenario, self.args.id);
        }
        self.radio.deliver(tick, p0, |state| {
            let newer = table.get(state.id).is_none_or(|n| state.time_s > n.time_s);
            if newer {
                table.hear(state);
            }
        });
    }

    /// One tick: hear sensor and radio, step the vehicle to the end of tick `tick`, publish.
    pub fn step(&mut self, tick: u64) -> Result<(), AgentRunError> {
        let id = self.id();
        self.requests.asked = false;
        let t0_s = (tick - 1) as f64 * self.cadence.tick_s;
        let p0 = self.vehicle.position_m();
        self.take_obstacles(tick, p0, t0_s)?;
        self.hear_neighbours(tick, p0);
        self.coordination.pace(
            &mut self.brief.plan,
            t0_s,
            self.cadence.tick_s,
            p0,
            self.vehicle.neighbours(),
        );
        let band = self.band_here(p0);
        let interventions_before = self.vehicle.safety().interventions;
        let out = self
            .vehicle
            .step(t0_s, self.cadence.tick_s, &self.brief.plan, &self.brief.map, band)
            .map_err(|source| AgentRunError::Vehicle { id, source })?;
        if let Some(r) = out.solve {
            self.health.solve_exits[r.exit.index()] += 1;
            self.send_prediction(tick, t0_s, &r)?;
        }
        let target = Vector3::from(self.brief.assignment.target_m);
        let arrived = (out.position_m - target).norm() <= self.brief.scenario.mission.arrival_radius_m;
        if !arrived {
            self.watch_for_stuck(tick, out.time_s, out.position_m)?;
        }
        let mode = if arrived {
            VehicleMode::Arrived
        } else {
            VehicleMode::Cruise
        } as u32;
        let (reference, _) = self.brief.plan.at(out.time_s);
        let to_array = |v: Vector3<f64>| [v.x, v.y, v.z];
        let sample = TelemetrySample {
            tick,
            time_s: out.time_s,
            position_m: to_array(out.position_m),
            velocity_mps: to_array(out.velocity_mps),
            attitude_rad: to_array(out.attitude_rad),
            reference_m: reference,
            id,
            mode,
            safety: u32::from(self.vehicle.safety().interventions != interventions_before),
            reserved: 0,
        };
        if tick.is_multiple_of(self.cadence.broadcast_every) {
            self.radio.follow(&self.transport, out.position_m, tick)?;
            let state = coordination::broadcast(
                id,
                tick,
                out.time_s,
                sample.position_m,
                sample.velocity_mps,
                mode,
                self.vehicle.intent(out.time_s),
                self.coordination.claims(arrived),
            );
            self.radio.broadcast(state)?;
        }
        self.send_report(tick, out.solve, Some(sample))
    }

    /// Sends the solve's predicted trajectory for the recording.
    fn send_prediction(&self, tick: u64, time_s: f64, r: &crate::SolveReport) -> Result<(), AgentRunError> {
        let Some((points_m, count, step_s)) = self.vehicle.prediction() else {
            return Ok(());
        };
        let sample = PredictionSample {
            tick,
            time_s,
            solve_time_ns: (r.solve_time_s * 1e9) as u64,
            step_s,
            points_m,
            id: self.id(),
            count,
            iterations: r.iterations,
            exit: r.exit.index() as u32,
            neighbours: self.vehicle.replanner().problem().neighbours.count as u32,
            reserved: 0,
        };
        send(&self.ports.uplink, Uplink::prediction(sample), "prediction")?;
        Ok(())
    }

    /// [`StepReport::flags`] of tick `tick` (none for tick 0, "ready").
    fn step_flags(&self, tick: u64) -> u32 {
        if tick == 0 {
            return 0;
        }
        let holds = !self.vehicle.obstacles().is_empty() || self.obstacles.holds_any();
        let mut flags = 0;
        if holds {
            flags |= config::wire::STEP_HOLDS_OBSTACLES;
        }
        if self.requests.asked {
            flags |= config::wire::STEP_ASKED;
        }
        flags
    }

    /// Reports tick `tick` to the world (tick 0: ready) and wakes it.
    pub(super) fn report(
        &mut self,
        tick: u64,
        solve: Option<crate::SolveReport>,
    ) -> Result<(), AgentRunError> {
        self.send_report(tick, solve, None)?;
        self.wake_world()
    }

    /// Wakes the world to read the reports sent: once a window in lockstep, as the world
    /// waits for a window's last tick (or a vehicle that asked) anyway.
    pub(super) fn wake_world(&self) -> Result<(), AgentRunError> {
        self.ports
            .report_event
            .notify()
            .map_err(|e| TransportError::notify("report event", e))?;
        Ok(())
    }

    /// Sends the report of tick `tick`, with the ground truth at its end (none before the first
    /// step), without waking the world.
    fn send_report(
        &mut self,
        tick: u64,
        solve: Option<crate::SolveReport>,
        truth: Option<TelemetrySample>,
    ) -> Result<(), AgentRunError> {
        let c = self.radio.counters;
        let (solve_time_ns, solve_cpu_ns, iterations) = match solve {
            Some(r) => (
                ((r.solve_time_s * 1e9) as u64).max(1),
                (r.solve_cpu_s * 1e9) as u64,
                r.iterations,
            ),
            None => (0, 0, 0),
        };
        let report = StepReport {
            tick,
            solve_time_ns,
            solve_cpu_ns,
            id: self.id(),
            iterations,
            messages_sent: c.sent,
            messages_received: c.received,
            messages_out_of_range: c.out_of_range,
            deadline_misses: self.health.deadline_misses,
            messages_lost: c.lost,
            messages_rejected: c.rejected,
            loop_late_p99_us: self.health.lateness.recent_p99_us().min(u64::from(u32::MAX)) as u32,
            loop_late_max_us: self.health.lateness.max_us().min(u64::from(u32::MAX)) as u32,
            solve_exits: self.health.solve_exits,
            safety_interventions: self.vehicle.safety().interventions,
            safety_causes: self.vehicle.safety().causes,
            reserved: 0,
            flags: self.step_flags(tick),
        };
        let message = match truth {
            Some(t) => Uplink::step(report, t),
            None => Uplink::ready(report),
        };
        send(&self.ports.uplink, message, "step report")?;
        Ok(())
    }
}
