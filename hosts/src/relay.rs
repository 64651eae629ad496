//! The world's side of a run across hosts: it runs in the launcher, in the world's domain.
//!
//! - **Out** (`world_to_hosts`): woken by the world's clock event, it takes the clock first,
//!   then the brief, every remote vehicle's orders and sensor reports, and puts one bundle per
//!   host: the data, then the ticks. Whatever the world sent before a tick is in its queue by
//!   the time the tick is taken.
//! - **In** (`hosts_to_world`): each host's bundle is taken in order: its radio states go on to
//!   the other hosts whose vehicles can hear them (those with a vehicle within two cells of the
//!   state's cell by its latest telemetry: area of interest, one level up), put *before* its
//!   reports are published to the world, so no tick that follows from those reports can reach a
//!   host before the states do; then the reports go on the world's uplink (one publisher per
//!   vehicle, as the vehicle's own), and the report event wakes the world.
//! - Liveliness: a vehicle's token going (its process ended: its host saw it) or a whole host's
//!   token going (SIGKILL, a cut link, after the link's lease) becomes a `Departure` on the
//!   world's `departures` topic, which the world reads where it reads its own dead nodes.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use config::layout::radio_cell;
use config::transport::{BlobSub, Pub, Sub, Transport, receive_latest_blob, wait_for_event};
use config::wire::{ClockTick, Departure, DepartureReason, ObstacleReport, Uplink, UplinkKind};
use zenoh::Wait;
use zenoh::handlers::FifoChannel;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use crate::frame::{Bundle, Frame, check_encoding, link_encoding, now_ns, read_bundle};
use crate::host_bridge::{BridgeThreads, CHANNEL_CAPACITY, Domain, cell_distance};
use crate::link_stats::LinkStats;
use crate::session::{
    agent_of_token, agent_tokens, host_token_key, to_host_key, to_world_key, world_token_key,
};

/// Where each vehicle of a run flies, as the relay needs it.
#[derive(Debug, Clone)]
pub struct RelayPlan {
    /// The run's id (its Zenoh keys).
    pub run: String,
    /// The hosts' names, in placement order.
    pub hosts: Vec<String>,
    /// The host of each vehicle, by id.
    pub host_of: Vec<usize>,
    /// Each vehicle's start position, by id (m).
    pub starts_m: Vec<[f64; 3]>,
    /// The radio cell's side (m).
    pub radio_side_m: f64,
}

/// Starts the world's relay in `domain` on `session`; it holds the world's liveliness token,
/// so each host ends its part of the run if the launcher goes.
pub fn start_relay(
    session: &zenoh::Session,
    domain: &Domain,
    plan: &RelayPlan,
) -> Result<BridgeThreads, String> {
    let (s_in, s_out) = (session.clone(), session.clone());
    let (d_in, d_out) = (domain.clone(), domain.clone());
    let (p_in, p_out) = (plan.clone(), plan.clone());
    let publishers = Arc::new(host_publishers(session, plan)?);
    let p2 = publishers.clone();
    let run = plan.run.clone();
    BridgeThreads::start(vec![
        Box::new(move |stop, stats, ready| {
            world_to_hosts(&d_out, &p_out, &publishers, &stop, &stats, &ready)
        }),
        Box::new(move |stop, stats, ready| hosts_to_world(&s_in, &d_in, &p_in, &p2, &stop, &stats, &ready)),
        Box::new(move |stop, _stats, ready| hold_world_token(&s_out, &run, &stop, &ready)),
    ])
}

/// One Zenoh publisher per host, reliable and blocking when the link is full (lockstep must
/// lose nothing).
fn host_publishers(
    session: &zenoh::Session,
    plan: &RelayPlan,
) -> Result<Vec<zenoh::pubsub::Publisher<'static>>, String> {
    plan.hosts
        .iter()
        .map(|h| {
            let key = to_host_key(&plan.run, h);
            session
                .declare_publisher(key.clone())
                .congestion_control(CongestionControl::Block)
                .encoding(link_encoding())
                .wait()
                .map_err(|e| format!("Zenoh publisher on {key}: {e}"))
        })
        .collect()
}

/// Whether a host's subscriber is known to `publisher`.
fn is_matched(publisher: &zenoh::pubsub::Publisher<'_>) -> Result<bool, String> {
    publisher
        .matching_status()
        .wait()
        .map(|m| m.matching())
        .map_err(|x| format!("Zenoh matching status: {x}"))
}

fn put(
    publisher: &zenoh::pubsub::Publisher<'_>,
    bundle: &mut Bundle,
    stats: &LinkStats,
) -> Result<(), String> {
    if bundle.is_empty() {
        return Ok(());
    }
    let frames = bundle.len();
    let bytes = bundle.seal(now_ns());
    let n = bytes.len();
    publisher
        .put(bytes.to_vec())
        .wait()
        .map_err(|e| format!("Zenoh: cannot put on {}: {e}", publisher.key_expr()))?;
    stats.sent(frames, n);
    Ok(())
}

/// Holds the world's liveliness token until stopped.
fn hold_world_token(
    session: &zenoh::Session,
    run: &str,
    stop: &AtomicBool,
    ready: &mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let key = world_token_key(run);
    let token = session
        .liveliness()
        .declare_token(key.clone())
        .wait()
        .map_err(|e| format!("Zenoh token {key}: {e}"))?;
    let _ = ready.send(Ok(()));
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(token);
    Ok(())
}

/// The world's ports the out-thread reads.
struct WorldOut {
    clock: Sub<ClockTick>,
    brief: BlobSub,
    orders: Vec<(u32, BlobSub)>,
    sensors: Vec<(u32, Sub<ObstacleReport>)>,
}

fn world_to_hosts(
    domain: &Domain,
    plan: &RelayPlan,
    publishers: &[zenoh::pubsub::Publisher<'static>],
    stop: &AtomicBool,
    stats: &LinkStats,
    ready: &mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let e = |e: config::transport::TransportError| e.to_string();
    let t = Transport::join_with(&domain.run, &domain.root, domain.limits, "relay-out").map_err(e)?;
    let names = t.names().clone();
    let clock_event = t.listener(&names.clock_event()).map_err(e)?;
    let vehicles = plan.host_of.len() as u32;
    let mut ports = WorldOut {
        clock: t.subscriber(&names.clock()).map_err(e)?,
        brief: t.blob_subscriber(&names.brief()).map_err(e)?,
        orders: Vec::with_capacity(vehicles as usize),
        sensors: Vec::with_capacity(vehicles as usize),
    };
    for id in 0..vehicles {
        ports
            .orders
            .push((id, t.blob_subscriber(&names.orders(id)).map_err(e)?));
        ports
            .sensors
            .push((id, t.subscriber(&names.sensor(id)).map_err(e)?));
    }
    let _ = ready.send(Ok(()));
    let mut bundles: Vec<Bundle> = plan.hosts.iter().map(|_| Bundle::new()).collect();
    let mut ticks: Vec<ClockTick> = Vec::new();
    // Zenoh drops what is put before a subscriber is known, and the brief and orders are sent
    // once: each host gets the latest of both when its subscriber first matches.
    let mut matched = vec![false; plan.hosts.len()];
    let mut brief: Option<Vec<u8>> = None;
    let mut orders: Vec<Option<Vec<u8>>> = vec![None; vehicles as usize];
    while !stop.load(Ordering::Relaxed) {
        let heard = wait_for_event(&clock_event, Duration::from_millis(50)).map_err(e)?;
        // The clock first: everything the world sent before these ticks is queued by now.
        ticks.clear();
        while let Some(s) = ports.clock.receive().map_err(|x| format!("clock: {x:?}"))? {
            ticks.push(*s.payload());
        }
        bundles.iter_mut().for_each(Bundle::clear);
        for (h, publisher) in publishers.iter().enumerate() {
            if matched[h] || !is_matched(publisher)? {
                continue;
            }
            matched[h] = true;
            if let Some(b) = &brief {
                bundles[h].push(&Frame::Brief(b));
            }
            for (id, o) in orders.iter().enumerate() {
                if let Some(bytes) = o.as_deref().filter(|_| plan.host_of[id] == h) {
                    bundles[h].push(&Frame::Orders { id: id as u32, bytes });
                }
            }
        }
        if let Some(b) = receive_latest_blob(&ports.brief).map_err(e)? {
            for (h, bundle) in bundles.iter_mut().enumerate() {
                if matched[h] {
                    bundle.push(&Frame::Brief(&b));
                }
            }
            brief = Some(b);
        }
        for (id, sub) in &ports.orders {
            if let Some(b) = receive_latest_blob(sub).map_err(e)? {
                let h = plan.host_of[*id as usize];
                if matched[h] {
                    bundles[h].push(&Frame::Orders { id: *id, bytes: &b });
                }
                orders[*id as usize] = Some(b);
            }
        }
        for (id, sub) in &ports.sensors {
            while let Some(s) = sub.receive().map_err(|x| format!("sensor: {x:?}"))? {
                bundles[plan.host_of[*id as usize]].push(&Frame::Sensor {
                    id: *id,
                    report: *s.payload(),
                });
            }
        }
        for bundle in &mut bundles {
            for tick in &ticks {
                bundle.push(&Frame::Clock(*tick));
            }
            if heard && ticks.is_empty() {
                bundle.push(&Frame::Beat);
            }
        }
        for (bundle, publisher) in bundles.iter_mut().zip(publishers) {
            put(publisher, bundle, stats)?;
        }
    }
    Ok(())
}

/// Who can hear what: each vehicle's radio cell by its latest telemetry, and whether it left.
struct Interest {
    host_of: Vec<usize>,
    start_cell: Vec<(i32, i32)>,
    cell: Vec<(i32, i32)>,
    gone: Vec<bool>,
    side_m: f64,
}

impl Interest {
    fn new(plan: &RelayPlan) -> Interest {
        let start_cell: Vec<(i32, i32)> = plan
            .starts_m
            .iter()
            .map(|s| radio_cell(*s, plan.radio_side_m))
            .collect();
        Interest {
            host_of: plan.host_of.clone(),
            cell: start_cell.clone(),
            start_cell,
            gone: vec![false; plan.host_of.len()],
            side_m: plan.radio_side_m,
        }
    }

    fn take(&mut self, u: &Uplink) {
        match UplinkKind::from_wire(u.kind) {
            Some(UplinkKind::Step) => {
                if let Some(c) = self.cell.get_mut(u.telemetry.id as usize) {
                    *c = radio_cell(u.telemetry.position_m, self.side_m);
                }
            }
            Some(UplinkKind::Ready) => {
                let id = u.report.id as usize;
                if id < self.cell.len() {
                    self.cell[id] = self.start_cell[id];
                    self.gone[id] = false;
                }
            }
            _ => {}
        }
    }

    /// Whether a vehicle of host `host` may hear a state sent on `cell` before the next window:
    /// one within two cells of it (its telemetry is at most a window old, and it hears the
    /// cells next to its own).
    fn heard_on(&self, host: usize, cell: (i32, i32)) -> bool {
        (0..self.cell.len())
            .any(|i| self.host_of[i] == host && !self.gone[i] && cell_distance(self.cell[i], cell) <= 2)
    }
}

fn hosts_to_world(
    session: &zenoh::Session,
    domain: &Domain,
    plan: &RelayPlan,
    publishers: &[zenoh::pubsub::Publisher<'static>],
    stop: &AtomicBool,
    stats: &LinkStats,
    ready: &mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let e = |e: config::transport::TransportError| e.to_string();
    let t = Transport::join_with(&domain.run, &domain.root, domain.limits, "relay-in").map_err(e)?;
    let names = t.names().clone();
    let report_event = t.notifier(&names.report_event()).map_err(e)?;
    let departures: Pub<Departure> = t.publisher(&names.departures()).map_err(e)?;
    let mut uplinks: BTreeMap<u32, Pub<Uplink>> = BTreeMap::new();
    let key = to_world_key(&plan.run);
    let inbound = session
        .declare_subscriber(key.clone())
        .with(FifoChannel::new(CHANNEL_CAPACITY))
        .wait()
        .map_err(|x| format!("Zenoh subscriber on {key}: {x}"))?;
    let agents = session
        .liveliness()
        .declare_subscriber(agent_tokens(&plan.run))
        .with(FifoChannel::new(CHANNEL_CAPACITY))
        .wait()
        .map_err(|x| format!("Zenoh liveliness subscriber: {x}"))?;
    let host_tokens = session
        .liveliness()
        .declare_subscriber("urban-swarm/host/*")
        .with(FifoChannel::new(256))
        .wait()
        .map_err(|x| format!("Zenoh liveliness subscriber: {x}"))?;
    let _ = ready.send(Ok(()));
    let mut interest = Interest::new(plan);
    let mut forward: Vec<Bundle> = plan.hosts.iter().map(|_| Bundle::new()).collect();
    let depart = |id: u32, reason: DepartureReason, interest: &mut Interest| -> Result<(), String> {
        if let Some(g) = interest.gone.get_mut(id as usize) {
            *g = true;
        }
        departures
            .send_copy(Departure {
                id,
                reason: reason as u32,
            })
            .map(|_| ())
            .map_err(|x| format!("departures: cannot send: {x:?}"))
    };
    while !stop.load(Ordering::Relaxed) {
        if let Some(sample) = inbound
            .recv_timeout(Duration::from_millis(5))
            .map_err(|x| format!("Zenoh: {key}: {x}"))?
        {
            let bytes = sample.payload().to_bytes();
            match check_encoding(sample.encoding()).and_then(|()| read_bundle(&bytes)) {
                Ok((sent_ns, frames)) => {
                    stats.received(frames.len(), bytes.len(), sent_ns);
                    forward.iter_mut().for_each(Bundle::clear);
                    for frame in &frames {
                        if let Frame::Radio { cell, state } = frame {
                            let origin = interest.host_of.get(state.id as usize).copied();
                            for (h, bundle) in forward.iter_mut().enumerate() {
                                if Some(h) != origin && interest.heard_on(h, *cell) {
                                    bundle.push(frame);
                                }
                            }
                        }
                    }
                    // The states first: no tick that follows from these reports may overtake them.
                    for (bundle, publisher) in forward.iter_mut().zip(publishers) {
                        put(publisher, bundle, stats)?;
                    }
                    let mut woke = false;
                    for frame in &frames {
                        if let Frame::Uplink(u) = frame {
                            interest.take(u);
                            let Some(id) = u.sender().filter(|&id| (id as usize) < plan.host_of.len()) else {
                                continue;
                            };
                            let port = match uplinks.entry(id) {
                                std::collections::btree_map::Entry::Occupied(o) => o.into_mut(),
                                std::collections::btree_map::Entry::Vacant(v) => {
                                    v.insert(t.publisher(&names.uplink()).map_err(e)?)
                                }
                            };
                            port.send_copy(*u)
                                .map_err(|x| format!("uplink: cannot send: {x:?}"))?;
                            woke = true;
                        }
                    }
                    if woke {
                        report_event
                            .notify()
                            .map_err(|x| format!("report event: cannot notify: {x:?}"))?;
                    }
                }
                Err(x) => {
                    stats.refused();
                    tracing::warn!("refused a bundle from a host: {x}");
                }
            }
        }
        while let Some(s) = agents.try_recv().map_err(|x| format!("Zenoh liveliness: {x}"))? {
            if s.kind() == SampleKind::Delete
                && let Some(id) = agent_of_token(s.key_expr().as_str())
            {
                depart(id, DepartureReason::ProcessEnded, &mut interest)?;
            }
        }
        while let Some(s) = host_tokens
            .try_recv()
            .map_err(|x| format!("Zenoh liveliness: {x}"))?
        {
            if s.kind() != SampleKind::Delete {
                continue;
            }
            let Some(h) = plan
                .hosts
                .iter()
                .position(|h| host_token_key(h) == s.key_expr().as_str())
            else {
                continue;
            };
            tracing::warn!("host {} is gone: its vehicles are lost", plan.hosts[h]);
            for id in 0..plan.host_of.len() as u32 {
                if plan.host_of[id as usize] == h && !interest.gone[id as usize] {
                    depart(id, DepartureReason::HostLost, &mut interest)?;
                }
            }
        }
    }
    Ok(())
}
