//! A host's side of a run: what comes from the world goes into the host's iceoryx2 domain,
//! and what the host's vehicles send goes out to the world.
//!
//! Two threads, each with its own iceoryx2 node (ports cannot leave the thread that made them):
//! - **In** (`world_to_host`): each bundle's frames are published in order: radio states of
//!   other hosts' vehicles (one publisher per sender, as the sender itself would have, so each
//!   keeps its own queue at every subscriber), sensor reports, the brief and orders (with
//!   history, offered to late joiners every 20 ms), and last the clock tick, after which the
//!   clock event wakes the vehicles.
//! - **Out** (`host_to_world`): woken by the vehicles' report event, it takes the uplink
//!   first, then the radio cells its vehicles may send on, and puts one bundle: the states, then
//!   the reports. Every state sent before a report is in its cell by the time the report is
//!   taken, so the world can never start the next window before the states of this one are on
//!   their way. It listens to the 3 × 3 cells around each of its vehicles (from their latest
//!   telemetry), opened before the world can issue the next window.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use config::ipc::RunLimits;
use config::layout::radio_cell;
use config::transport::{BlobPub, Pub, Sub, Transport, TransportError, send_blob, wait_for_event};
use config::wire::{ObstacleReport, Uplink, UplinkKind, VehicleState};
use iceoryx2::port::update_connections::UpdateConnections;
use zenoh::Wait;
use zenoh::handlers::FifoChannel;
use zenoh::qos::CongestionControl;

use crate::control::{LinkCounts, PlacedVehicle};
use crate::frame::{Bundle, Frame, check_encoding, link_encoding, now_ns, read_bundle};
use crate::link_stats::LinkStats;

/// Bundles held between Zenoh's threads and a bridge's loop.
pub(crate) const CHANNEL_CAPACITY: usize = 8_192;

/// How often blob publishers offer their history to processes that joined since.
const WELCOME_EVERY: Duration = Duration::from_millis(20);

/// The iceoryx2 domain a bridge works in: a run id (its services' prefix), root and limits.
#[derive(Debug, Clone)]
pub struct Domain {
    /// The domain's run id.
    pub run: String,
    /// Its iceoryx2 root.
    pub root: String,
    /// The limits its services are made with (the world's, so a bridge never runs short).
    pub limits: RunLimits,
}

/// One thread's work: given the stop flag, the link's counts and a channel to say it is
/// ready (or why it could not start).
pub(crate) type BridgeJob = Box<
    dyn FnOnce(Arc<AtomicBool>, LinkStats, mpsc::Sender<Result<(), String>>) -> Result<(), String> + Send,
>;

/// A bridge's threads and their counts.
pub struct BridgeThreads {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<Result<(), String>>>,
    stats: LinkStats,
}

impl BridgeThreads {
    /// Starts `jobs` (each given the stop flag, the stats and a channel to say it is ready or
    /// why it could not start) and waits until every one is ready.
    pub(crate) fn start(jobs: Vec<BridgeJob>) -> Result<BridgeThreads, String> {
        let stop = Arc::new(AtomicBool::new(false));
        let stats = LinkStats::default();
        let (tx, rx) = mpsc::channel();
        let mut threads = Vec::new();
        let count = jobs.len();
        for job in jobs {
            let (stop, stats, tx) = (stop.clone(), stats.clone(), tx.clone());
            threads.push(std::thread::spawn(move || {
                let said = tx.clone();
                let result = job(stop, stats, tx);
                if let Err(e) = &result {
                    let _ = said.send(Err(e.clone()));
                }
                result
            }));
        }
        let mut bridge = BridgeThreads { stop, threads, stats };
        for _ in 0..count {
            match rx.recv_timeout(Duration::from_secs(30)) {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    bridge.stop();
                    return Err(e);
                }
                Err(_) => {
                    bridge.stop();
                    return Err("a bridge thread did not start within 30 s".into());
                }
            }
        }
        Ok(bridge)
    }

    /// Stops the threads; what crossed, and the first error a thread ended with.
    pub fn stop(&mut self) -> (LinkCounts, Option<String>) {
        self.stop.store(true, Ordering::Relaxed);
        let mut first = None;
        for t in self.threads.drain(..) {
            match t.join() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    first.get_or_insert(e);
                }
                Err(_) => {
                    first.get_or_insert("a bridge thread panicked".to_string());
                }
            }
        }
        (self.stats.counts(), first)
    }

    /// What crossed so far.
    pub fn counts(&self) -> LinkCounts {
        self.stats.counts()
    }
}

impl Drop for BridgeThreads {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Starts a host's bridge for its vehicles `vehicles` in `domain`, on `session`.
pub fn start_host_bridge(
    session: &zenoh::Session,
    run: &str,
    host: &str,
    domain: &Domain,
    vehicles: &[PlacedVehicle],
    radio_side_m: f64,
) -> Result<BridgeThreads, String> {
    let (s_in, s_out) = (session.clone(), session.clone());
    let (d_in, d_out) = (domain.clone(), domain.clone());
    let in_key = crate::session::to_host_key(run, host);
    let out_key = crate::session::to_world_key(run);
    let vehicles = vehicles.to_vec();
    BridgeThreads::start(vec![
        Box::new(move |stop, stats, ready| world_to_host(&s_in, &in_key, &d_in, &stop, &stats, &ready)),
        Box::new(move |stop, stats, ready| {
            host_to_world(
                &s_out,
                &out_key,
                &d_out,
                &vehicles,
                radio_side_m,
                &stop,
                &stats,
                &ready,
            )
        }),
    ])
}

fn port_error(e: TransportError) -> String {
    e.to_string()
}

/// Each remote sender's publisher on its current radio cell, and on the one before until its
/// next broadcast (a vehicle's own rule, `agent::radio_link`): a subscriber that has not read
/// a state yet loses it when its publisher goes.
#[derive(Default)]
pub(crate) struct RadioRepublisher {
    senders: BTreeMap<u32, SenderPorts>,
}

struct SenderPorts {
    cell: (i32, i32),
    port: Pub<VehicleState>,
    previous: Option<Pub<VehicleState>>,
}

impl RadioRepublisher {
    /// Publishes `state` on `cell` as its sender's own port would.
    pub(crate) fn publish(
        &mut self,
        t: &Transport,
        cell: (i32, i32),
        state: VehicleState,
    ) -> Result<(), String> {
        let open = || {
            t.publisher(&t.names().radio_cell(cell.0, cell.1))
                .map_err(port_error)
        };
        let ports = match self.senders.get_mut(&state.id) {
            Some(p) if p.cell == cell => {
                p.previous = None;
                p
            }
            Some(p) => {
                let new = open()?;
                p.previous = Some(std::mem::replace(&mut p.port, new));
                p.cell = cell;
                p
            }
            None => self.senders.entry(state.id).or_insert(SenderPorts {
                cell,
                port: open()?,
                previous: None,
            }),
        };
        ports
            .port
            .send_copy(state)
            .map(|_| ())
            .map_err(|e| format!("radio cell ({}, {}): cannot send: {e:?}", cell.0, cell.1))
    }
}

/// The in-thread of a host: bundles from the world into the domain.
fn world_to_host(
    session: &zenoh::Session,
    key: &str,
    domain: &Domain,
    stop: &AtomicBool,
    stats: &LinkStats,
    ready: &mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let t = Transport::join_with(&domain.run, &domain.root, domain.limits, "host-in").map_err(port_error)?;
    let names = t.names().clone();
    let clock = t.publisher(&names.clock()).map_err(port_error)?;
    let clock_event = t.notifier(&names.clock_event()).map_err(port_error)?;
    let mut brief: Option<BlobPub> = None;
    let mut orders: BTreeMap<u32, BlobPub> = BTreeMap::new();
    let mut sensors: BTreeMap<u32, Pub<ObstacleReport>> = BTreeMap::new();
    let mut radio = RadioRepublisher::default();
    let inbound = session
        .declare_subscriber(key.to_string())
        .with(FifoChannel::new(CHANNEL_CAPACITY))
        .wait()
        .map_err(|e| format!("Zenoh subscriber on {key}: {e}"))?;
    let _ = ready.send(Ok(()));
    let mut welcomed = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        if let Some(sample) = inbound
            .recv_timeout(WELCOME_EVERY)
            .map_err(|e| format!("Zenoh: {key}: {e}"))?
        {
            let bytes = sample.payload().to_bytes();
            let frames = match check_encoding(sample.encoding()).and_then(|()| read_bundle(&bytes)) {
                Ok((sent_ns, frames)) => {
                    stats.received(frames.len(), bytes.len(), sent_ns);
                    frames
                }
                Err(e) => {
                    stats.refused();
                    tracing::warn!("refused a bundle from the world: {e}");
                    continue;
                }
            };
            let mut wake = false;
            for frame in frames {
                match frame {
                    Frame::Radio { cell, state } => radio.publish(&t, cell, state)?,
                    Frame::Sensor { id, report } => {
                        let port = match sensors.entry(id) {
                            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
                            std::collections::btree_map::Entry::Vacant(e) => {
                                e.insert(t.publisher(&names.sensor(id)).map_err(port_error)?)
                            }
                        };
                        port.send_copy(report)
                            .map_err(|e| format!("sensor {id}: cannot send: {e:?}"))?;
                    }
                    Frame::Brief(b) => {
                        if brief.is_none() {
                            brief = Some(t.blob_publisher(&names.brief(), b.len()).map_err(port_error)?);
                        }
                        if let Some(p) = &brief {
                            send_blob(p, b).map_err(port_error)?;
                        }
                        wake = true;
                    }
                    Frame::Orders { id, bytes } => {
                        let port = match orders.entry(id) {
                            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
                            std::collections::btree_map::Entry::Vacant(e) => e.insert(
                                t.blob_publisher(&names.orders(id), bytes.len())
                                    .map_err(port_error)?,
                            ),
                        };
                        send_blob(port, bytes).map_err(port_error)?;
                        wake = true;
                    }
                    Frame::Clock(tick) => {
                        clock
                            .send_copy(tick)
                            .map_err(|e| format!("clock: cannot send: {e:?}"))?;
                        wake = true;
                    }
                    Frame::Beat => wake = true,
                    Frame::Uplink(_) => stats.refused(),
                }
            }
            if wake {
                clock_event
                    .notify()
                    .map_err(|e| format!("clock event: cannot notify: {e:?}"))?;
            }
        }
        if welcomed.elapsed() >= WELCOME_EVERY {
            welcomed = Instant::now();
            for p in brief.iter().chain(orders.values()) {
                p.update_connections()
                    .map_err(|e| format!("brief/orders: cannot connect late joiners: {e:?}"))?;
            }
        }
    }
    Ok(())
}

/// The cells within `reach` (Chebyshev) of `cell`.
pub(crate) fn cells_around(cell: (i32, i32), reach: i32) -> impl Iterator<Item = (i32, i32)> {
    (-reach..=reach).flat_map(move |dx| (-reach..=reach).map(move |dy| (cell.0 + dx, cell.1 + dy)))
}

/// Chebyshev distance between two cells.
pub(crate) fn cell_distance(a: (i32, i32), b: (i32, i32)) -> i32 {
    (a.0 - b.0).abs().max((a.1 - b.1).abs())
}

/// The out-thread of a host: its vehicles' reports and broadcasts to the world.
#[allow(clippy::too_many_arguments)]
fn host_to_world(
    session: &zenoh::Session,
    key: &str,
    domain: &Domain,
    vehicles: &[PlacedVehicle],
    radio_side_m: f64,
    stop: &AtomicBool,
    stats: &LinkStats,
    ready: &mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let t = Transport::join_with(&domain.run, &domain.root, domain.limits, "host-out").map_err(port_error)?;
    let names = t.names().clone();
    let uplink: Sub<Uplink> = t.subscriber(&names.uplink()).map_err(port_error)?;
    let report_event = t.listener(&names.report_event()).map_err(port_error)?;
    let local: BTreeSet<u32> = vehicles.iter().map(|v| v.id).collect();
    let start_cell: BTreeMap<u32, (i32, i32)> = vehicles
        .iter()
        .map(|v| (v.id, radio_cell(v.start_m, radio_side_m)))
        .collect();
    let mut position = start_cell.clone();
    let mut cells: BTreeMap<(i32, i32), Sub<VehicleState>> = BTreeMap::new();
    follow_vehicles(&t, &position, &mut cells)?;
    let publisher = session
        .declare_publisher(key.to_string())
        .congestion_control(CongestionControl::Block)
        .encoding(link_encoding())
        .wait()
        .map_err(|e| format!("Zenoh publisher on {key}: {e}"))?;
    let _ = ready.send(Ok(()));
    let mut uplinks: Vec<Uplink> = Vec::new();
    let mut bundle = Bundle::new();
    while !stop.load(Ordering::Relaxed) {
        wait_for_event(&report_event, Duration::from_millis(50)).map_err(port_error)?;
        uplinks.clear();
        while let Some(s) = uplink
            .receive()
            .map_err(|e| format!("uplink: cannot receive: {e:?}"))?
        {
            uplinks.push(*s.payload());
        }
        for u in &uplinks {
            match UplinkKind::from_wire(u.kind) {
                Some(UplinkKind::Step) => {
                    position.insert(u.telemetry.id, radio_cell(u.telemetry.position_m, radio_side_m));
                }
                Some(UplinkKind::Ready) => {
                    if let Some(&c) = start_cell.get(&u.report.id) {
                        position.insert(u.report.id, c);
                    }
                }
                _ => {}
            }
        }
        bundle.clear();
        for (&cell, sub) in &cells {
            while let Some(s) = sub
                .receive()
                .map_err(|e| format!("radio: cannot receive: {e:?}"))?
            {
                let state = *s.payload();
                // The host's own vehicles only: the others' states came in from the world.
                if local.contains(&state.id) {
                    bundle.push(&Frame::Radio { cell, state });
                }
            }
        }
        follow_vehicles(&t, &position, &mut cells)?;
        for u in &uplinks {
            bundle.push(&Frame::Uplink(*u));
        }
        if !bundle.is_empty() {
            let frames = bundle.len();
            let bytes = bundle.seal(now_ns());
            let n = bytes.len();
            publisher
                .put(bytes.to_vec())
                .wait()
                .map_err(|e| format!("Zenoh: cannot put on {key}: {e}"))?;
            stats.sent(frames, n);
        }
    }
    Ok(())
}

/// Listens to every cell within one of a vehicle's cell, and lets go of cells two away from
/// every vehicle (a vehicle moves well under a cell a window, so none is missed).
fn follow_vehicles(
    t: &Transport,
    position: &BTreeMap<u32, (i32, i32)>,
    cells: &mut BTreeMap<(i32, i32), Sub<VehicleState>>,
) -> Result<(), String> {
    for &c in position.values() {
        for cell in cells_around(c, 1) {
            if let std::collections::btree_map::Entry::Vacant(e) = cells.entry(cell) {
                e.insert(
                    t.subscriber(&t.names().radio_cell(cell.0, cell.1))
                        .map_err(port_error)?,
                );
            }
        }
    }
    cells.retain(|&cell, _| position.values().any(|&c| cell_distance(c, cell) <= 2));
    Ok(())
}
