//! The agent's iceoryx2 ports apart from the radio, and the join: waiting for the world's
//! brief and orders.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::wire::{Assignment, ClockTick, ObstacleReport, Uplink};
use config::{Map, Orders, ReferencePath, Scenario};
use plumbing::transport::{
    BlobSub, Listen, Notify, Pub, Sub, Transport, TransportError, receive_latest_blob, wait_for_event,
};

use super::{AgentArgs, AgentRunError};

/// What the agent holds from the world.
pub(super) struct Brief {
    /// The run's scenario, but for its buildings: they are in `map` (moved, not copied, as an
    /// agent on a large town would hold them twice).
    pub scenario: Scenario,
    pub map: Map,
    pub plan: ReferencePath,
    /// [`Orders::plan_version`] of `plan`.
    pub plan_version: u64,
    pub assignment: Assignment,
}

/// The agent's ports apart from the radio.
pub(super) struct Ports {
    /// This vehicle's assignment and reference path.
    pub orders: BlobSub,
    pub clock: Sub<ClockTick>,
    pub clock_event: Listen,
    /// Steps with their ground truth, solves' predictions (for the recording), obstacles
    /// shared, and plans asked around a blocking one or from where the vehicle is stuck.
    pub uplink: Pub<Uplink>,
    pub report_event: Notify,
    /// This vehicle's obstacle sensor (the world's sensor model), and what vehicles in radio
    /// range reported, relayed by the world.
    pub sensor: Sub<ObstacleReport>,
}

impl Ports {
    /// Opens vehicle `id`'s ports on the run's services.
    pub fn open(transport: &Transport, id: u32) -> Result<Ports, TransportError> {
        let names = transport.names();
        Ok(Ports {
            orders: transport.blob_subscriber(&names.orders(id))?,
            clock: transport.subscriber(&names.clock())?,
            clock_event: transport.listener(&names.clock_event())?,
            uplink: transport.publisher(&names.uplink())?,
            report_event: transport.notifier(&names.report_event())?,
            sensor: transport.subscriber(&names.sensor(id))?,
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

/// Sends one message to the world by copy, naming what it is in the error.
pub(super) fn send(uplink: &Pub<Uplink>, message: Uplink, what: &str) -> Result<(), TransportError> {
    uplink
        .send_copy(message)
        .map(|_| ())
        .map_err(|e| TransportError::send(what, e))
}

/// The first wait between two looks for the brief (it doubles up to [`BRIEF_POLL_MAX`]).
const BRIEF_POLL_FIRST: Duration = Duration::from_millis(10);

/// The longest wait between two looks for the brief: what it adds to the join at most.
const BRIEF_POLL_MAX: Duration = Duration::from_millis(250);

/// Waits for the brief and this vehicle's newest orders; `None` when `stop` is set. The brief's
/// port is opened here and closed on return: it is read once, and every port an agent keeps
/// costs it heap (iceoryx2 reserves room per possible publisher) and the world open files.
pub(super) fn wait_for_brief(
    args: &AgentArgs,
    transport: &Transport,
    ports: &Ports,
    stop: &AtomicBool,
) -> Result<Option<Brief>, AgentRunError> {
    let id = args.id;
    let brief: BlobSub = transport.blob_subscriber(&transport.names().brief())?;
    // Reset by the world's clock event: it notifies it every JOIN_HEARTBEAT while it plans and
    // opens the swarm's services (and a replacement hears every tick: the world is alive).
    let mut start = Instant::now();
    let (mut scenario, mut orders) = (None, None);
    let mut poll = BRIEF_POLL_FIRST;
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        if scenario.is_none()
            && let Some(bytes) = receive_latest_blob(&brief)?
        {
            scenario = Some(decode::<Scenario>(id, "brief", &bytes)?);
        }
        if orders.is_none()
            && let Some(bytes) = receive_latest_blob(&ports.orders)?
        {
            orders = Some(decode::<Orders>(id, "orders", &bytes)?);
        }
        (scenario, orders) = match (scenario, orders) {
            (Some(mut scenario), Some(orders)) => {
                let map = Map::take_from(&mut scenario.map);
                return Ok(Some(Brief {
                    scenario,
                    map,
                    plan: orders.reference,
                    plan_version: orders.plan_version,
                    assignment: orders.assignment,
                }));
            }
            waiting => waiting,
        };
        if start.elapsed() > args.join_timeout {
            let what = if scenario.is_none() { "brief" } else { "orders" };
            return Err(AgentRunError::JoinTimeout {
                id,
                what,
                seconds: args.join_timeout.as_secs_f64(),
            });
        }
        // A thousand agents may be waiting on two cores while the world plans: each one that
        // polls often takes the CPU the world needs to brief them, so the wait backs off.
        if wait_for_event(&ports.clock_event, poll)? {
            start = Instant::now();
        }
        poll = (poll * 2).min(BRIEF_POLL_MAX);
    }
}
