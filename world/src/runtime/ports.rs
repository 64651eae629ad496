//! The world's iceoryx2 ports: what it sends on (the brief, each vehicle's orders, the clock,
//! each vehicle's sensor), opening them, and the join handshake.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::ipc::JOIN_HEARTBEAT;
use config::wire::{Assignment, ClockCommand, ClockTick, ObstacleReport};
use config::{Map, OrdersRef, ReferencePath, Scenario};
use iceoryx2::port::update_connections::UpdateConnections;
use plumbing::transport::{
    BlobPub, Listen, Notify, Pub, Sub, Transport, TransportError, send_blob, wait_for_event,
};

use super::fleet::AgentStatus;
use super::inbox::Inbox;
use super::{WorldArgs, WorldError};
use crate::planner::{MissionPlan, plan_scenario};

/// The ports the world sends on, and the event it waits on for the vehicles' reports.
pub(super) struct Ports {
    brief: BlobPub,
    /// Each vehicle's orders, by id.
    orders: Vec<BlobPub>,
    /// The assignment and reference version last sent to each vehicle, by id (the reference
    /// itself is in the world's routes).
    orders_sent: Vec<(Assignment, u64)>,
    clock: Pub<ClockTick>,
    clock_event: Notify,
    /// Notified by every vehicle's report.
    pub(super) report_event: Listen,
    /// Each vehicle's simulated obstacle sensor.
    pub(super) sensors: Vec<Pub<ObstacleReport>>,
}

/// Tells the agents that the world is alive while it is busy before the clock starts
/// (planning, opening every vehicle's services, waiting for the swarm): it notifies the clock
/// event at most every [`JOIN_HEARTBEAT`], so an agent's patience is measured from the world's
/// last word, not from its own start.
pub(super) struct Heartbeat {
    notifier: Notify,
    last: Option<Instant>,
}

impl Heartbeat {
    /// A notifier of its own on the clock event.
    pub(super) fn open(transport: &Transport) -> Result<Heartbeat, WorldError> {
        Ok(Heartbeat {
            notifier: transport.notifier(&transport.names().clock_event())?,
            last: None,
        })
    }

    /// Notifies the clock event if the last beat is [`JOIN_HEARTBEAT`] old (or there was none).
    pub(super) fn beat(&mut self) -> Result<(), WorldError> {
        if self.last.is_none_or(|t| t.elapsed() >= JOIN_HEARTBEAT) {
            self.last = Some(Instant::now());
            self.notifier
                .notify()
                .map_err(|e| TransportError::notify("clock event", e))?;
        }
        Ok(())
    }
}

impl Ports {
    /// Delivers history (the brief, the orders) to agents that joined since the last call.
    pub(super) fn welcome_late_joiners(&self) -> Result<(), TransportError> {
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
    pub(super) fn send_orders(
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
    pub(super) fn tick(
        &self,
        tick: u64,
        until: u64,
        time_s: f64,
        command: ClockCommand,
    ) -> Result<(), TransportError> {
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

/// Opens the world's ports and sends the brief and every vehicle's first orders, beating
/// `heartbeat` as it goes (it opens two services a vehicle); the uplink's subscriber is
/// returned apart, for the inbox.
pub(super) fn open_ports(
    transport: &Transport,
    s: &Scenario,
    plan: &MissionPlan,
    heartbeat: &mut Heartbeat,
) -> Result<(Ports, Sub<config::wire::Uplink>), WorldError> {
    let names = transport.names().clone();
    let encode = |what: &'static str, value: &dyn erased::Json| {
        value
            .to_json()
            .map_err(|reason| WorldError::Encode { what, reason })
    };
    // Listen before briefing: an agent may report ready as soon as it has the brief, and a
    // report sent before the world's subscriber exists would be lost.
    let uplink = transport.subscriber(&names.uplink())?;
    let report_event = transport.listener(&names.report_event())?;
    let clock = transport.publisher(&names.clock())?;
    let clock_event = transport.notifier(&names.clock_event())?;
    // The agents get the map, never the unmapped obstacles: those they must sense.
    let mut brief_scenario = s.clone();
    brief_scenario.obstacles.clear();
    let brief_bytes = encode("brief", &brief_scenario)?;
    let brief = transport.blob_publisher(&names.brief(), brief_bytes.len())?;
    send_blob(&brief, &brief_bytes)?;
    // Plans and ids are in the same order (the planner plans every vehicle, by id).
    let mut orders = Vec::with_capacity(plan.vehicles.len());
    let mut orders_sent = Vec::with_capacity(plan.vehicles.len());
    for v in &plan.vehicles {
        heartbeat.beat()?;
        let assignment = Assignment {
            version: 1,
            target_m: v.target_m,
            id: v.id,
            cell: v.cell,
            team: v.team as u32,
            reserved: 0,
        };
        let first = OrdersRef {
            assignment: &assignment,
            plan_version: 1,
            reference: &v.reference,
        };
        let bytes = encode("orders", &first)?;
        let publisher = transport.blob_publisher(&names.orders(v.id), bytes.len())?;
        send_blob(&publisher, &bytes)?;
        orders.push(publisher);
        orders_sent.push((assignment, 1));
    }
    let mut sensors = Vec::with_capacity(plan.vehicles.len());
    for id in 0..s.vehicles.count {
        heartbeat.beat()?;
        sensors.push(transport.publisher(&names.sensor(id))?);
    }
    let ports = Ports {
        brief,
        orders,
        orders_sent,
        clock,
        clock_event,
        report_event,
        sensors,
    };
    Ok((ports, uplink))
}

/// JSON encoding behind a trait object, so one closure encodes both blob types.
pub(super) mod erased {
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

/// How often the world connects agents that joined to the brief's and orders' history while it
/// waits for them.
const WELCOME_EVERY: Duration = Duration::from_millis(20);

/// Waits until every agent has reported ready, welcoming late joiners meanwhile and telling
/// those waiting for the first tick that the world is alive (`heartbeat`). Fails only when no
/// agent has joined for the join timeout: a swarm that keeps joining is waited for however
/// large it is.
pub(super) fn wait_for_agents(
    args: &WorldArgs,
    ports: &Ports,
    inbox: &mut Inbox,
    agents: &mut [AgentStatus],
    heartbeat: &mut Heartbeat,
    stop: &AtomicBool,
) -> Result<(), WorldError> {
    let mut progress = Instant::now();
    let mut joined = 0;
    let mut welcomed: Option<Instant> = None;
    loop {
        // Every ready report wakes the world; connecting the N + 1 history publishers at each
        // wake-up would cost O(N) per joining agent, so it is done at most every WELCOME_EVERY.
        if welcomed.is_none_or(|t| t.elapsed() >= WELCOME_EVERY) {
            ports.welcome_late_joiners()?;
            welcomed = Some(Instant::now());
        }
        inbox.pump(agents)?;
        inbox.reports.release(
            0,
            |r| r.tick,
            |r| {
                if let Some(a) = agents.get_mut(r.id as usize) {
                    a.joined = true;
                }
            },
        );
        let now_joined = agents.iter().filter(|a| a.joined).count();
        if now_joined == agents.len() || stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        if now_joined > joined {
            joined = now_joined;
            progress = Instant::now();
        }
        heartbeat.beat()?;
        if progress.elapsed() > args.timeouts.join {
            let missing = agents
                .iter()
                .enumerate()
                .filter(|(_, a)| !a.joined)
                .map(|(i, _)| i as u32)
                .collect();
            return Err(WorldError::JoinTimeout {
                missing,
                seconds: args.timeouts.join.as_secs_f64(),
            });
        }
        wait_for_event(&ports.report_event, Duration::from_millis(10))?;
    }
}

/// Plans the mission on a thread of its own, notifying the clock event every
/// [`config::ipc::JOIN_HEARTBEAT`] meanwhile: the agents waiting for their brief then know the
/// world is alive however long a large town takes to plan.
pub(super) fn plan_with_heartbeat(
    heartbeat: &mut Heartbeat,
    s: &Scenario,
    map: &Map,
) -> Result<MissionPlan, WorldError> {
    std::thread::scope(|scope| {
        let planning = scope.spawn(|| plan_scenario(s, map));
        while !planning.is_finished() {
            heartbeat.beat()?;
            std::thread::sleep(Duration::from_millis(20));
        }
        match planning.join() {
            Ok(plan) => Ok(plan?),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}
