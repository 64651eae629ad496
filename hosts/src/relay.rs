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
use std::collections::btree_map::Entry;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use config::wire::{ClockTick, Departure, DepartureReason, ObstacleReport, Uplink};
use plumbing::transport::{
    BlobSub, Listen, Notify, Pub, Sub, Transport, TransportError, receive_latest_blob, wait_for_event,
};
use zenoh::Wait;
use zenoh::handlers::FifoChannel;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

use crate::frame::{Bundle, Frame, link_encoding};
use crate::interest::Interest;
use crate::link::{BridgeThreads, CHANNEL_CAPACITY, Domain, checked_frames, put_bundle};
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

/// The world's ports the out-thread reads, and what each host has been sent.
struct RelayOut {
    clock_event: Listen,
    clock: Sub<ClockTick>,
    brief: BlobSub,
    orders: Vec<BlobSub>,
    sensors: Vec<Sub<ObstacleReport>>,
    host_of: Vec<usize>,
    /// Zenoh drops what is put before a subscriber is known, and the brief and orders are sent
    /// once: each host gets the latest of both when its subscriber first matches.
    matched: Vec<bool>,
    latest_brief: Option<Vec<u8>>,
    latest_orders: Vec<Option<Vec<u8>>>,
    /// The clock ticks taken in this look.
    ticks: Vec<ClockTick>,
}

impl RelayOut {
    fn open(t: &Transport, plan: &RelayPlan) -> Result<RelayOut, String> {
        let e = |e: TransportError| e.to_string();
        let names = t.names();
        let vehicles = plan.host_of.len() as u32;
        let mut orders = Vec::with_capacity(vehicles as usize);
        let mut sensors = Vec::with_capacity(vehicles as usize);
        for id in 0..vehicles {
            orders.push(t.blob_subscriber(&names.orders(id)).map_err(e)?);
            sensors.push(t.subscriber(&names.sensor(id)).map_err(e)?);
        }
        Ok(RelayOut {
            clock_event: t.listener(&names.clock_event()).map_err(e)?,
            clock: t.subscriber(&names.clock()).map_err(e)?,
            brief: t.blob_subscriber(&names.brief()).map_err(e)?,
            orders,
            sensors,
            host_of: plan.host_of.clone(),
            matched: vec![false; plan.hosts.len()],
            latest_brief: None,
            latest_orders: vec![None; vehicles as usize],
            ticks: Vec::new(),
        })
    }

    /// Takes the clock (first: everything the world sent before these ticks is queued by now).
    fn take_clock(&mut self) -> Result<(), String> {
        self.ticks.clear();
        while let Some(s) = self.clock.receive().map_err(|x| format!("clock: {x:?}"))? {
            self.ticks.push(*s.payload());
        }
        Ok(())
    }

    /// For each host whose subscriber has just matched, the latest brief and its orders.
    fn catch_up(
        &mut self,
        publishers: &[zenoh::pubsub::Publisher<'static>],
        bundles: &mut [Bundle],
    ) -> Result<(), String> {
        for (h, publisher) in publishers.iter().enumerate() {
            if self.matched[h] || !is_matched(publisher)? {
                continue;
            }
            self.matched[h] = true;
            if let Some(b) = &self.latest_brief {
                bundles[h].push(&Frame::Brief(b));
            }
            for (id, o) in self.latest_orders.iter().enumerate() {
                if let Some(bytes) = o.as_deref().filter(|_| self.host_of[id] == h) {
                    bundles[h].push(&Frame::Orders { id: id as u32, bytes });
                }
            }
        }
        Ok(())
    }

    /// The brief, orders and sensor reports the world sent, to the hosts they are for.
    fn take_data(&mut self, bundles: &mut [Bundle]) -> Result<(), String> {
        let e = |e: TransportError| e.to_string();
        if let Some(b) = receive_latest_blob(&self.brief).map_err(e)? {
            for (h, bundle) in bundles.iter_mut().enumerate() {
                if self.matched[h] {
                    bundle.push(&Frame::Brief(&b));
                }
            }
            self.latest_brief = Some(b);
        }
        for (id, sub) in self.orders.iter().enumerate() {
            if let Some(b) = receive_latest_blob(sub).map_err(e)? {
                let h = self.host_of[id];
                if self.matched[h] {
                    bundles[h].push(&Frame::Orders {
                        id: id as u32,
                        bytes: &b,
                    });
                }
                self.latest_orders[id] = Some(b);
            }
        }
        for (id, sub) in self.sensors.iter().enumerate() {
            while let Some(s) = sub.receive().map_err(|x| format!("sensor: {x:?}"))? {
                bundles[self.host_of[id]].push(&Frame::Sensor {
                    id: id as u32,
                    report: *s.payload(),
                });
            }
        }
        Ok(())
    }
}

fn world_to_hosts(
    domain: &Domain,
    plan: &RelayPlan,
    publishers: &[zenoh::pubsub::Publisher<'static>],
    stop: &AtomicBool,
    stats: &LinkStats,
    ready: &mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let t = Transport::join_with(&domain.run, &domain.root, domain.limits, "relay-out")
        .map_err(|e| e.to_string())?;
    let mut ports = RelayOut::open(&t, plan)?;
    let _ = ready.send(Ok(()));
    let mut bundles: Vec<Bundle> = plan.hosts.iter().map(|_| Bundle::new()).collect();
    while !stop.load(Ordering::Relaxed) {
        let heard =
            wait_for_event(&ports.clock_event, Duration::from_millis(50)).map_err(|e| e.to_string())?;
        ports.take_clock()?;
        bundles.iter_mut().for_each(Bundle::clear);
        ports.catch_up(publishers, &mut bundles)?;
        ports.take_data(&mut bundles)?;
        for bundle in &mut bundles {
            for tick in &ports.ticks {
                bundle.push(&Frame::Clock(*tick));
            }
            if heard && ports.ticks.is_empty() {
                bundle.push(&Frame::Beat);
            }
        }
        for (bundle, publisher) in bundles.iter_mut().zip(publishers) {
            put_bundle(publisher, bundle, stats)?;
        }
    }
    Ok(())
}

/// The world's ports the in-thread publishes on, and who can hear what.
struct RelayIn {
    t: Transport,
    report_event: Notify,
    departures: Pub<Departure>,
    /// One uplink publisher per vehicle, as the vehicle's own.
    uplinks: BTreeMap<u32, Pub<Uplink>>,
    interest: Interest,
    hosts: Vec<String>,
    /// The process of each vehicle whose token came last.
    newest_pid: Vec<Option<u32>>,
    /// States passed on to each host from this bundle.
    forward: Vec<Bundle>,
}

impl RelayIn {
    fn open(domain: &Domain, plan: &RelayPlan) -> Result<RelayIn, String> {
        let e = |e: TransportError| e.to_string();
        let t = Transport::join_with(&domain.run, &domain.root, domain.limits, "relay-in").map_err(e)?;
        Ok(RelayIn {
            report_event: t.notifier(&t.names().report_event()).map_err(e)?,
            departures: t.publisher(&t.names().departures()).map_err(e)?,
            t,
            uplinks: BTreeMap::new(),
            interest: Interest::new(&plan.host_of, &plan.starts_m, plan.radio_side_m),
            hosts: plan.hosts.clone(),
            newest_pid: vec![None; plan.host_of.len()],
            forward: plan.hosts.iter().map(|_| Bundle::new()).collect(),
        })
    }

    /// Passes a host's states on to the hosts that can hear them, then publishes its reports
    /// to the world and wakes it: no tick that follows from the reports can overtake the states.
    fn take_bundle(
        &mut self,
        frames: &[Frame<'_>],
        publishers: &[zenoh::pubsub::Publisher<'static>],
        stats: &LinkStats,
    ) -> Result<(), String> {
        self.forward.iter_mut().for_each(Bundle::clear);
        for frame in frames {
            if let Frame::Radio { cell, state } = frame {
                // A state of no vehicle of the run goes nowhere: a host would open a port for it.
                let Some(origin) = self.interest.host_of.get(state.id as usize).copied() else {
                    continue;
                };
                let origin = Some(origin);
                for (h, bundle) in self.forward.iter_mut().enumerate() {
                    if Some(h) != origin && self.interest.heard_on(h, *cell) {
                        bundle.push(frame);
                    }
                }
            }
        }
        for (bundle, publisher) in self.forward.iter_mut().zip(publishers) {
            put_bundle(publisher, bundle, stats)?;
        }
        let mut woke = false;
        for frame in frames {
            if let Frame::Uplink(u) = frame {
                self.interest.take(u);
                let Some(id) = u
                    .sender()
                    .filter(|&id| (id as usize) < self.interest.host_of.len())
                else {
                    continue;
                };
                let port = match self.uplinks.entry(id) {
                    Entry::Occupied(o) => o.into_mut(),
                    Entry::Vacant(v) => v.insert(
                        self.t
                            .publisher(&self.t.names().uplink())
                            .map_err(|e| e.to_string())?,
                    ),
                };
                port.send_copy(*u)
                    .map_err(|x| format!("uplink: cannot send: {x:?}"))?;
                woke = true;
            }
        }
        if woke {
            self.report_event
                .notify()
                .map_err(|x| format!("report event: cannot notify: {x:?}"))?;
        }
        Ok(())
    }

    /// Tells the world vehicle `id` is gone.
    fn depart(&mut self, id: u32, reason: DepartureReason) -> Result<(), String> {
        if let Some(g) = self.interest.gone.get_mut(id as usize) {
            *g = true;
        }
        self.departures
            .send_copy(Departure {
                id,
                reason: reason as u32,
            })
            .map(|_| ())
            .map_err(|x| format!("departures: cannot send: {x:?}"))
    }

    /// A vehicle's token that came (its newest process) or went (that process ended), or a
    /// host's that went (all its vehicles).
    fn take_liveliness(&mut self, sample: &Sample, host_token: bool) -> Result<(), String> {
        let key = sample.key_expr().as_str();
        if !host_token {
            let Some((id, pid)) = agent_of_token(key) else {
                return Ok(());
            };
            let Some(newest) = self.newest_pid.get_mut(id as usize) else {
                return Ok(());
            };
            match sample.kind() {
                SampleKind::Put => *newest = Some(pid),
                // The end of a process a replacement has taken over from is no news.
                SampleKind::Delete if newest.is_none_or(|n| n == pid) => {
                    self.depart(id, DepartureReason::ProcessEnded)?;
                }
                SampleKind::Delete => {}
            }
            return Ok(());
        }
        if sample.kind() != SampleKind::Delete {
            return Ok(());
        }
        let Some(h) = self.hosts.iter().position(|h| host_token_key(h) == key) else {
            return Ok(());
        };
        tracing::warn!("host {} is gone: its vehicles are lost", self.hosts[h]);
        for id in 0..self.interest.host_of.len() as u32 {
            if self.interest.host_of[id as usize] == h && !self.interest.gone[id as usize] {
                self.depart(id, DepartureReason::HostLost)?;
            }
        }
        Ok(())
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
    let mut ports = RelayIn::open(domain, plan)?;
    let key = to_world_key(&plan.run);
    let zenoh_error = |x: zenoh::Error| format!("Zenoh: {x}");
    let inbound = session
        .declare_subscriber(key.clone())
        .with(FifoChannel::new(CHANNEL_CAPACITY))
        .wait()
        .map_err(zenoh_error)?;
    let agents = session
        .liveliness()
        .declare_subscriber(agent_tokens(&plan.run))
        .with(FifoChannel::new(CHANNEL_CAPACITY))
        .wait()
        .map_err(zenoh_error)?;
    let host_tokens = session
        .liveliness()
        .declare_subscriber("urban-swarm/host/*")
        .with(FifoChannel::new(256))
        .wait()
        .map_err(zenoh_error)?;
    let _ = ready.send(Ok(()));
    while !stop.load(Ordering::Relaxed) {
        if let Some(sample) = inbound
            .recv_timeout(Duration::from_millis(5))
            .map_err(zenoh_error)?
        {
            let bytes = sample.payload().to_bytes();
            if let Some(frames) = checked_frames(&sample, &bytes, stats, "a host") {
                ports.take_bundle(&frames, publishers, stats)?;
            }
        }
        while let Some(s) = agents.try_recv().map_err(zenoh_error)? {
            ports.take_liveliness(&s, false)?;
        }
        while let Some(s) = host_tokens.try_recv().map_err(zenoh_error)? {
            ports.take_liveliness(&s, true)?;
        }
    }
    Ok(())
}
