//! The agent's iceoryx2 ports apart from the radio, and the join: waiting for the world's
//! brief, plan and assignment.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::transport::{BlobSub, Listen, Notify, Pub, Sub, Transport, TransportError, receive_latest_blob};
use config::wire::{
    Assignment, ClockTick, ObstacleReport, PredictionSample, ReplanRequest, StepReport, TelemetrySample,
};
use config::{Map, ReferencePath, Scenario};

use super::{AgentArgs, AgentRunError};

/// What the agent holds from the world.
pub(super) struct Brief {
    pub scenario: Scenario,
    pub map: Map,
    pub plan: ReferencePath,
    pub assignment: Assignment,
}

/// The agent's ports apart from the radio.
pub(super) struct Ports {
    pub brief: BlobSub,
    pub plan: BlobSub,
    pub assignments: Sub<Assignment>,
    pub clock: Sub<ClockTick>,
    pub clock_event: Listen,
    pub telemetry: Pub<TelemetrySample>,
    /// Each solve's predicted trajectory, for the recording.
    pub predictions: Pub<PredictionSample>,
    pub reports: Pub<StepReport>,
    pub report_event: Notify,
    /// This vehicle's obstacle sensor (the world's sensor model), and what vehicles in radio
    /// range reported, relayed by the world.
    pub sensor: Sub<ObstacleReport>,
    /// Obstacles this vehicle shares, and plans it asks around a blocking one.
    pub obstacles_out: Pub<ObstacleReport>,
    /// Replans asked of the world from where the vehicle is stuck.
    pub replans_out: Pub<ReplanRequest>,
}

impl Ports {
    /// Opens vehicle `id`'s ports on the run's services.
    pub fn open(transport: &Transport, id: u32) -> Result<Ports, TransportError> {
        let names = transport.names();
        Ok(Ports {
            brief: transport.blob_subscriber(&names.brief())?,
            plan: transport.blob_subscriber(&names.plan(id))?,
            assignments: transport.subscriber(&names.assignment(id))?,
            clock: transport.subscriber(&names.clock())?,
            clock_event: transport.listener(&names.clock_event())?,
            telemetry: transport.publisher(&names.telemetry())?,
            predictions: transport.publisher(&names.predictions())?,
            reports: transport.publisher(&names.step_reports())?,
            report_event: transport.notifier(&names.report_event())?,
            sensor: transport.subscriber(&names.sensor(id))?,
            obstacles_out: transport.publisher(&names.obstacle_reports())?,
            replans_out: transport.publisher(&names.replan_requests())?,
        })
    }
}

/// Decodes one of the world's JSON blobs.
pub(super) fn decode<T: serde::de::DeserializeOwned>(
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

/// Sends one sample by copy, naming the port in the error.
pub(super) fn send<T: Copy + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    p: &Pub<T>,
    value: T,
    what: &str,
) -> Result<(), TransportError> {
    p.send_copy(value)
        .map(|_| ())
        .map_err(|e| TransportError::send(what, e))
}

/// The first wait between two looks for the brief (it doubles up to [`BRIEF_POLL_MAX`]).
const BRIEF_POLL_FIRST: Duration = Duration::from_millis(10);

/// The longest wait between two looks for the brief: what it adds to the join at most.
const BRIEF_POLL_MAX: Duration = Duration::from_millis(250);

/// Waits for the brief, this vehicle's plan and its newest assignment; `None` when `stop` is set.
pub(super) fn wait_for_brief(
    args: &AgentArgs,
    ports: &Ports,
    stop: &AtomicBool,
) -> Result<Option<Brief>, AgentRunError> {
    let id = args.id;
    let start = Instant::now();
    let (mut scenario, mut plan, mut assignment) = (None, None, None);
    let mut poll = BRIEF_POLL_FIRST;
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
            .map_err(|e| TransportError::receive("assignments", e))?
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
        // A thousand agents may be waiting on two cores while the world plans: each one that
        // polls often takes the CPU the world needs to brief them, so the wait backs off.
        std::thread::sleep(poll);
        poll = (poll * 2).min(BRIEF_POLL_MAX);
    }
}
