//! The world as an OS process: plan, brief the agents over iceoryx2, run the clock, referee the
//! ground truth, record the flight, end the mission and stop every agent.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::scenario::ClockMode;
use config::transport::{
    BlobPub, Listen, Notify, Pub, ServiceKind, Sub, Transport, TransportError, send_blob,
};
use config::wire::{Assignment, ClockCommand, ClockTick, StepReport, TelemetrySample};
use config::{Map, Scenario};
use iceoryx2::port::update_connections::UpdateConnections;

use crate::mission::Mission;
use crate::planner::{MissionPlan, PlanError, plan_scenario};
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
}

/// What the world reports while it runs, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Simulated time (s).
    pub time_s: f64,
    /// Mission time limit (s).
    pub time_limit_s: f64,
    /// Vehicles arrived.
    pub arrived: u32,
    /// Vehicles lost.
    pub lost: u32,
    /// Smallest separation so far (m), infinite before any pair.
    pub min_separation_m: f64,
}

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

/// Runs the mission to its end; `progress` is called about twice a second of wall time.
pub fn run_world(
    args: &WorldArgs,
    stop: &AtomicBool,
    mut progress: impl FnMut(&Progress),
) -> Result<WorldOutcome, WorldError> {
    let wall_start = Instant::now();
    let s = &args.scenario;
    let n = s.vehicles.count as usize;
    let map = Map::from_spec(&s.map);
    let plan = plan_scenario(s, &map)?;
    let transport = Transport::join(&args.run, &args.root, n, "world")?;
    let ports = open_ports(&transport, s, &plan)?;
    let mission = Mission::new(s);
    let mut recorder = FlightRecorder::create(&args.out_dir)?;
    let mut referee = Referee::new(s, &map, RefereeSettings::default());
    let mut agents = vec![AgentStatus::default(); n];
    let mut solve_ms: Vec<f64> = Vec::with_capacity(n * 2048);

    wait_for_agents(args, &ports, &mut agents, stop)?;
    let tick_s = s.clock.tick_ms as f64 / 1000.0;
    let max_ticks = (s.mission.time_limit_s / tick_s).ceil() as u64;
    let mut samples: Vec<Option<TelemetrySample>> = vec![None; n];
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
        if let Some(speed) = args.speed {
            let due = run_start + Duration::from_secs_f64((time_s - tick_s) / speed);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        ports.tick(tick, time_s, ClockCommand::Step)?;
        let wait = match s.clock.mode {
            ClockMode::Lockstep => {
                collect_lockstep(args, &ports, tick, &mut agents, &mut samples, &mut solve_ms, stop)?
            }
            ClockMode::Wall => collect_wall(
                args,
                &ports,
                tick,
                time_s,
                &run_start,
                &mut agents,
                &mut samples,
                &mut solve_ms,
                stop,
            )?,
        };
        for (id, lost_now) in wait.newly_lost.iter().enumerate() {
            if *lost_now {
                referee.mark_lost(id as u32, time_s, "silent past the timeout");
            }
        }
        tick_samples.clear();
        tick_samples.extend(samples.iter_mut().filter_map(Option::take));
        referee.observe_tick(&tick_samples);
        for sample in &tick_samples {
            recorder.record_sample(sample)?;
        }
        for event in referee.new_events() {
            recorder.record_event(event)?;
        }
        sim_s = time_s;
        let summary = referee.summary();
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
        if summary.all_arrived || wait.everyone_lost {
            break;
        }
    }
    ports.tick(u64::MAX, sim_s, ClockCommand::Stop)?;

    let referee_summary = referee.summary();
    let cells_covered = count_cells_covered(&mission, &referee);
    let mut summary = RunSummary::new(s, &referee_summary, cells_covered);
    summary.mpc_solve_ms = percentiles(&mut solve_ms);
    summary.messages = message_counts(&agents);
    summary.deadline_misses = agents
        .iter()
        .filter_map(|a| a.last_report)
        .map(|r| r.deadline_misses as u64)
        .sum();
    summary.sim_s = sim_s;
    summary.wall_s = wall_start.elapsed().as_secs_f64();
    summary.interrupted = interrupted;
    progress(&Progress {
        time_s: sim_s,
        time_limit_s: s.mission.time_limit_s,
        arrived: referee_summary.arrived,
        lost: referee_summary.lost,
        min_separation_m: referee_summary.min_separation_m,
    });
    write_agent_table(&args.out_dir, s, &agents, &referee)?;
    recorder.finish(&summary)?;
    let success = !interrupted
        && referee_summary.all_arrived
        && referee_summary.vehicle_collisions == 0
        && referee_summary.building_collisions == 0;
    Ok(WorldOutcome { summary, success })
}

fn open_ports(transport: &Transport, s: &Scenario, plan: &MissionPlan) -> Result<Ports, WorldError> {
    let names = transport.names().clone();
    let encode = |what: &'static str, value: &dyn erased::Json| {
        value
            .to_json()
            .map_err(|reason| WorldError::Encode { what, reason })
    };
    let brief_bytes = encode("brief", s)?;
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
        clock: transport.publisher(&names.clock(), ServiceKind::Clock)?,
        clock_event: transport.notifier(&names.clock_event())?,
        reports: transport.subscriber(&names.step_reports(), ServiceKind::Report)?,
        telemetry: transport.subscriber(&names.telemetry(), ServiceKind::Report)?,
        report_event: transport.listener(&names.report_event())?,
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
        ports
            .report_event
            .timed_wait(|_| {}, Duration::from_millis(10))
            .map_err(|e| transport_error("report event", e))?;
    }
}

/// What waiting for one tick found.
struct TickWait {
    newly_lost: Vec<bool>,
    everyone_lost: bool,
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

fn declare_silent_lost(args: &WorldArgs, agents: &mut [AgentStatus], newly_lost: &mut [bool]) {
    for (i, a) in agents.iter_mut().enumerate() {
        if !a.lost && a.last_heard.is_some_and(|t| t.elapsed() > args.silence_timeout) {
            a.lost = true;
            newly_lost[i] = true;
            tracing::warn!(
                vehicle = i,
                "silent for {:?}: declared lost",
                args.silence_timeout
            );
        }
    }
}

/// Waits until every live agent reported `tick`; an agent silent past the timeout is lost.
fn collect_lockstep(
    args: &WorldArgs,
    ports: &Ports,
    tick: u64,
    agents: &mut [AgentStatus],
    samples: &mut [Option<TelemetrySample>],
    solve_ms: &mut Vec<f64>,
    stop: &AtomicBool,
) -> Result<TickWait, WorldError> {
    let mut newly_lost = vec![false; agents.len()];
    loop {
        while let Some(r) = ports
            .reports
            .receive()
            .map_err(|e| transport_error("step reports", e))?
        {
            take_report(&r, agents, solve_ms);
        }
        let done = agents
            .iter()
            .all(|a| a.lost || a.last_report.is_some_and(|r| r.tick >= tick));
        if done || stop.load(Ordering::Relaxed) {
            break;
        }
        declare_silent_lost(args, agents, &mut newly_lost);
        ports
            .report_event
            .timed_wait(|_| {}, Duration::from_millis(20))
            .map_err(|e| transport_error("report event", e))?;
    }
    // Each agent publishes its telemetry before its report, so all of this tick's is here.
    take_telemetry(ports, tick, samples)?;
    Ok(TickWait {
        everyone_lost: agents.iter().all(|a| a.lost),
        newly_lost,
    })
}

/// Wall mode: the world keeps its own pace and takes whatever telemetry has arrived.
#[allow(clippy::too_many_arguments)]
fn collect_wall(
    args: &WorldArgs,
    ports: &Ports,
    tick: u64,
    time_s: f64,
    run_start: &Instant,
    agents: &mut [AgentStatus],
    samples: &mut [Option<TelemetrySample>],
    solve_ms: &mut Vec<f64>,
    stop: &AtomicBool,
) -> Result<TickWait, WorldError> {
    let mut newly_lost = vec![false; agents.len()];
    let due = *run_start + Duration::from_secs_f64(time_s);
    while Instant::now() < due && !stop.load(Ordering::Relaxed) {
        ports
            .report_event
            .timed_wait(
                |_| {},
                due.saturating_duration_since(Instant::now())
                    .min(Duration::from_millis(5)),
            )
            .map_err(|e| transport_error("report event", e))?;
        while let Some(r) = ports
            .reports
            .receive()
            .map_err(|e| transport_error("step reports", e))?
        {
            take_report(&r, agents, solve_ms);
        }
    }
    take_telemetry(ports, tick, samples)?;
    declare_silent_lost(args, agents, &mut newly_lost);
    Ok(TickWait {
        everyone_lost: agents.iter().all(|a| a.lost),
        newly_lost,
    })
}

/// `agents.csv`: one row per vehicle with its arrival and its own counters.
fn write_agent_table(
    dir: &std::path::Path,
    s: &Scenario,
    agents: &[AgentStatus],
    referee: &Referee,
) -> Result<(), WorldError> {
    let mut text = String::from(
        "id,team,cell,arrival_s,lost,messages_sent,messages_received,messages_filtered,messages_dropped,messages_rejected,deadline_misses\n",
    );
    for (i, a) in agents.iter().enumerate() {
        let id = i as u32;
        let (team, cell) = s.team_of(id).map_or((String::new(), 0), |(t, k)| {
            (s.teams[t].name.clone(), s.teams[t].cells[k])
        });
        let arrival = referee
            .arrival_time_s(id)
            .map_or(String::new(), |t| format!("{t:.2}"));
        let r = a.last_report.unwrap_or(StepReport {
            tick: 0,
            solve_time_ns: 0,
            id,
            iterations: 0,
            messages_sent: 0,
            messages_received: 0,
            messages_filtered: 0,
            messages_rejected: 0,
            deadline_misses: 0,
            messages_dropped: 0,
        });
        text.push_str(&format!(
            "{id},{team},{cell},{arrival},{},{},{},{},{},{},{}\n",
            a.lost,
            r.messages_sent,
            r.messages_received,
            r.messages_filtered,
            r.messages_dropped,
            r.messages_rejected,
            r.deadline_misses
        ));
    }
    let path = dir.join("agents.csv");
    let tmp = dir.join("agents.csv.tmp");
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|source| WorldError::Recorder(RecorderError::Io { path, source }))
}

fn count_cells_covered(mission: &Mission, referee: &Referee) -> u32 {
    mission
        .assignments()
        .filter(|(id, _)| referee.arrival_time_s(*id).is_some())
        .count() as u32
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
        m.dropped += r.messages_filtered as u64 + r.messages_dropped as u64;
        m.rejected += r.messages_rejected as u64;
    }
    m
}
