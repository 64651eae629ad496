//! The world as an OS process: plan, brief the agents over iceoryx2, run the clock, referee the
//! ground truth, record the flight, end the mission and stop every agent.
//!
//! The world in flight is a handful of owners, each in its own module:
//! - [`ports`]: the iceoryx2 ports it sends on (brief, orders, clock, sensors) and the join;
//! - [`inbox`]: what the vehicles send, held until the world reaches its tick;
//! - [`fleet`]: the book of the vehicles (joined, lost, last report and telemetry) and the
//!   watch over their processes ([`watch`]);
//! - [`judge`]: the referee with the run's event log and the mob meter;
//! - [`recorders`]: `flight.csv`, `events.csv` and `flight.mcap`;
//! - [`routes`]: the mission's assignments, the global planner, each vehicle's reference;
//! - [`sensing`]: the unmapped obstacles and the tick's intake about them;
//! - [`window`]: the lockstep clock and how far it may run ahead.
//!
//! The tick loop below reads as calls on them; what needs several at once (a fault, a replan,
//! the end of the run) is a method of [`World`] in `faults`, `replans` and `record`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::Map;
use config::scenario::ClockMode;
use config::wire::{ClockCommand, TelemetrySample};
use plumbing::transport::{Transport, TransportError};

use crate::planner::PlanError;
use crate::recorder::{RecorderError, RunSummary};

pub use args::{FaultOrders, WorldArgs};
pub use config::world_lines::Progress;
use config::world_lines::WorldLine;

use faults::FaultSchedule;
use fleet::Fleet;
use inbox::Inbox;
use judge::Judge;
use ports::{Heartbeat, Ports, open_ports, plan_with_heartbeat, wait_for_agents};
use recorders::Recorders;
use routes::Routes;
use sensing::Sensing;
use window::Clock;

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

/// A scheduled fault for agent `id` at simulated time `at_s`: a kill (SIGKILL) or a restart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentOrder {
    /// Vehicle id.
    pub id: u32,
    /// Simulated time of the kill (s).
    pub at_s: f64,
}

/// The world in flight: the owners one tick calls on.
struct World<'a> {
    args: &'a WorldArgs,
    transport: Transport,
    ports: Ports,
    inbox: Inbox,
    fleet: Fleet,
    judge: Judge,
    recorders: Recorders,
    routes: Routes<'a>,
    sensing: Sensing,
    clock: Clock,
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
    let (tick_s, max_ticks) = (world.clock.tick_s, world.clock.max_ticks);
    let mut faults = FaultSchedule::new(args);
    let mut tick_samples: Vec<TelemetrySample> = Vec::with_capacity(world.fleet.len());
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
                world.issue_window(tick, &faults, &run_start)?
            }
        };
        for k in tick..=until {
            let time_s = k as f64 * tick_s;
            match s.clock.mode {
                ClockMode::Lockstep => world.collect_lockstep(k, time_s - tick_s, stop)?,
                ClockMode::Wall => world.collect_wall(k, time_s - tick_s, time_s, &run_start, stop)?,
            }
            world.take_obstacle_reports(k, time_s)?;
            world.fleet.promote_samples(&mut tick_samples);
            if k == until && world.may_issue_early(until + 1, &faults) {
                // The agents step the next window while the world judges and records this one.
                issued = Some(world.issue_window(until + 1, &faults, &run_start)?);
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
            if summary.all_arrived || world.fleet.all_lost() {
                break 'run;
            }
            world.resume_askers(k, until)?;
        }
        tick = until + 1;
    }
    world.ports.tick(u64::MAX, u64::MAX, sim_s, ClockCommand::Stop)?;
    world.finish(wall_start, sim_s, interrupted, &mut progress)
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
        let watch = watch::VehicleWatch::open(&transport, n, &args.remote_agents)?;
        let routes = Routes::new(s, map, &plan);
        let judge = Judge::new(s, map, routes.plans());
        heartbeat.beat()?;
        let mouths = judge.mob.mouths().to_vec();
        let recorders = Recorders::create(
            &args.out_dir,
            args.mcap,
            args.live.as_deref(),
            s,
            map,
            routes.plans(),
        )?;
        crate::recorder::write_plan(&args.out_dir, &config::plan::PlanFile { plan, mouths })?;
        heartbeat.beat()?;
        let mut world = World {
            args,
            transport,
            ports,
            inbox: Inbox::new(uplink, n),
            fleet: Fleet::new(n, watch),
            judge,
            recorders,
            routes,
            sensing: Sensing::new(s),
            clock: Clock::new(s),
        };
        heartbeat.beat()?;
        wait_for_agents(
            args,
            &world.ports,
            &mut world.inbox,
            &mut world.fleet.agents,
            &mut heartbeat,
            stop,
        )?;
        world.clock.join_s = started.elapsed().as_secs_f64();
        // Silence counts from the start of the clock, not from each agent's join: starting
        // hundreds of processes on two cores takes longer than the silence timeout.
        world.fleet.heard_all_at(Instant::now());
        Ok(world)
    }

    /// Judges the tick's telemetry, records it and the new events, and records arrivals in
    /// the mission; the referee's summary so far.
    fn judge_and_record(
        &mut self,
        tick: u64,
        time_s: f64,
        tick_samples: &[TelemetrySample],
    ) -> Result<crate::referee::RefereeSummary, WorldError> {
        let summary = self
            .judge
            .judge_tick(time_s, tick_samples, self.sensing.tracker.truth(time_s));
        self.record_tick(tick, time_s, tick_samples)?;
        Ok(summary)
    }
}

mod args;
mod collect;
mod faults;
mod fleet;
mod inbox;
mod judge;
mod ports;
mod record;
mod recorders;
mod replans;
mod routes;
mod sensing;
mod watch;
mod window;
