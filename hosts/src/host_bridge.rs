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

use std::collections::btree_map::Entry;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use config::wire::{ClockTick, ObstacleReport, Uplink, VehicleState};
use iceoryx2::port::update_connections::UpdateConnections;
use plumbing::transport::{
    BlobPub, Listen, Notify, Pub, Sub, Transport, TransportError, send_blob, wait_for_event,
};
use zenoh::Wait;
use zenoh::handlers::FifoChannel;
use zenoh::qos::CongestionControl;

use crate::control::PlacedVehicle;
use crate::frame::{Bundle, Frame, link_encoding};
use crate::interest::{VehicleCells, cell_distance, cells_around};
use crate::link::{BridgeThreads, CHANNEL_CAPACITY, Domain, checked_frames, put_bundle};
use crate::link_stats::LinkStats;

/// How often blob publishers offer their history to processes that joined since.
const WELCOME_EVERY: Duration = Duration::from_millis(20);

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
/// next broadcast (a vehicle's own rule, `agent::radio::link`): a subscriber that has not read
/// a state yet loses it when its publisher goes.
#[derive(Default)]
pub(crate) struct RadioRepublisher {
    senders: BTreeMap<u32, SenderPorts>,
}

struct SenderPorts {
    cell: (i32, i32),
    port: Pub<VehicleState>,
    previous: Option<Pub<VehicleState>>,
    /// The tick of the sender's last state.
    last_tick: u64,
}

/// Ticks a remote sender may stay silent before its ports here close: two of the longest
/// windows, long after every vehicle here has read its last state. A sender killed, or no
/// longer heard here, would otherwise hold a place in its last cell and count against the
/// cell's density limit for the rest of the run.
const SILENT_SENDER_TICKS: u64 = 2 * config::wire::LOCKSTEP_WINDOW_MAX_TICKS;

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
                last_tick: state.tick,
            }),
        };
        ports.last_tick = state.tick;
        ports
            .port
            .send_copy(state)
            .map(|_| ())
            .map_err(|e| format!("radio cell ({}, {}): cannot send: {e:?}", cell.0, cell.1))
    }
}

/// The host's ports for what comes from the world, made as it first comes.
struct HostIn {
    t: Transport,
    clock: Pub<ClockTick>,
    clock_event: Notify,
    brief: Option<BlobPub>,
    orders: BTreeMap<u32, BlobPub>,
    sensors: BTreeMap<u32, Pub<ObstacleReport>>,
    radio: RadioRepublisher,
}

impl HostIn {
    fn open(domain: &Domain) -> Result<HostIn, String> {
        let t =
            Transport::join_with(&domain.run, &domain.root, domain.limits, "host-in").map_err(port_error)?;
        Ok(HostIn {
            clock: t.publisher(&t.names().clock()).map_err(port_error)?,
            clock_event: t.notifier(&t.names().clock_event()).map_err(port_error)?,
            t,
            brief: None,
            orders: BTreeMap::new(),
            sensors: BTreeMap::new(),
            radio: RadioRepublisher::default(),
        })
    }

    /// Publishes one frame; whether the vehicles must be woken for it.
    fn publish(&mut self, frame: Frame<'_>, stats: &LinkStats) -> Result<bool, String> {
        // Per frame, nothing is allocated: names are built only for a port made the first time.
        let t = &self.t;
        match frame {
            Frame::Radio { cell, state } => self.radio.publish(t, cell, state)?,
            Frame::Sensor { id, report } => {
                let port = match self.sensors.entry(id) {
                    Entry::Occupied(e) => e.into_mut(),
                    Entry::Vacant(e) => e.insert(t.publisher(&t.names().sensor(id)).map_err(port_error)?),
                };
                port.send_copy(report)
                    .map_err(|e| format!("sensor {id}: cannot send: {e:?}"))?;
            }
            Frame::Brief(b) => {
                if self.brief.is_none() {
                    self.brief = Some(
                        t.blob_publisher(&t.names().brief(), b.len())
                            .map_err(port_error)?,
                    );
                }
                if let Some(p) = &self.brief {
                    send_blob(p, b).map_err(port_error)?;
                }
                return Ok(true);
            }
            Frame::Orders { id, bytes } => {
                let port = match self.orders.entry(id) {
                    Entry::Occupied(e) => e.into_mut(),
                    Entry::Vacant(e) => e.insert(
                        t.blob_publisher(&t.names().orders(id), bytes.len())
                            .map_err(port_error)?,
                    ),
                };
                send_blob(port, bytes).map_err(port_error)?;
                return Ok(true);
            }
            Frame::Clock(tick) => {
                self.clock
                    .send_copy(tick)
                    .map_err(|e| format!("clock: cannot send: {e:?}"))?;
                self.radio.forget_silent(tick.tick);
                return Ok(true);
            }
            Frame::Beat => return Ok(true),
            Frame::Uplink(_) => stats.refused(),
        }
        Ok(false)
    }

    /// Wakes the vehicles (the clock event).
    fn wake(&self) -> Result<(), String> {
        self.clock_event
            .notify()
            .map(|_| ())
            .map_err(|e| format!("clock event: cannot notify: {e:?}"))
    }

    /// Offers the brief's and orders' history to processes that joined since the last call.
    fn welcome(&self) -> Result<(), String> {
        for p in self.brief.iter().chain(self.orders.values()) {
            p.update_connections()
                .map_err(|e| format!("brief/orders: cannot connect late joiners: {e:?}"))?;
        }
        Ok(())
    }
}

impl RadioRepublisher {
    /// Closes the ports of senders silent for [`SILENT_SENDER_TICKS`] before `tick`.
    pub(crate) fn forget_silent(&mut self, tick: u64) {
        self.senders
            .retain(|_, p| p.last_tick.saturating_add(SILENT_SENDER_TICKS) >= tick);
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
    let mut ports = HostIn::open(domain)?;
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
            let mut wake = false;
            for frame in checked_frames(&sample, &bytes, stats, "the world").unwrap_or_default() {
                wake |= ports.publish(frame, stats)?;
            }
            if wake {
                ports.wake()?;
            }
        }
        if welcomed.elapsed() >= WELCOME_EVERY {
            welcomed = Instant::now();
            ports.welcome()?;
        }
    }
    Ok(())
}

/// The host's ports for what its vehicles send, and where they are.
struct HostOut {
    t: Transport,
    uplink: Sub<Uplink>,
    report_event: Listen,
    local: BTreeSet<u32>,
    /// Each of its vehicles' radio cells by their latest telemetry.
    position: VehicleCells,
    /// The cells listened to.
    cells: BTreeMap<(i32, i32), Sub<VehicleState>>,
    /// The uplink taken in this look.
    uplinks: Vec<Uplink>,
}

impl HostOut {
    fn open(domain: &Domain, vehicles: &[PlacedVehicle], side_m: f64) -> Result<HostOut, String> {
        let t =
            Transport::join_with(&domain.run, &domain.root, domain.limits, "host-out").map_err(port_error)?;
        let mut out = HostOut {
            uplink: t.subscriber(&t.names().uplink()).map_err(port_error)?,
            report_event: t.listener(&t.names().report_event()).map_err(port_error)?,
            t,
            local: vehicles.iter().map(|v| v.id).collect(),
            position: VehicleCells::new(vehicles.iter().map(|v| (v.id, v.start_m)), side_m),
            cells: BTreeMap::new(),
            uplinks: Vec::new(),
        };
        follow_vehicles(&out.t, &out.position, &mut out.cells)?;
        Ok(out)
    }

    /// Takes the uplink (first: every state sent before a report is in its cell by now) and
    /// moves each vehicle to the cell of its latest telemetry.
    fn take_uplink(&mut self) -> Result<(), String> {
        self.uplinks.clear();
        while let Some(s) = self
            .uplink
            .receive()
            .map_err(|e| format!("uplink: cannot receive: {e:?}"))?
        {
            self.uplinks.push(*s.payload());
        }
        for u in &self.uplinks {
            self.position.take(u);
        }
        Ok(())
    }

    /// Adds the states its vehicles sent to `bundle`, then follows them to their new cells.
    fn take_radio(&mut self, bundle: &mut Bundle) -> Result<(), String> {
        for (&cell, sub) in &self.cells {
            while let Some(s) = sub
                .receive()
                .map_err(|e| format!("radio: cannot receive: {e:?}"))?
            {
                let state = *s.payload();
                // The host's own vehicles only: the others' states came in from the world.
                if self.local.contains(&state.id) {
                    bundle.push(&Frame::Radio { cell, state });
                }
            }
        }
        follow_vehicles(&self.t, &self.position, &mut self.cells)
    }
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
    let mut ports = HostOut::open(domain, vehicles, radio_side_m)?;
    let publisher = session
        .declare_publisher(key.to_string())
        .congestion_control(CongestionControl::Block)
        .encoding(link_encoding())
        .wait()
        .map_err(|e| format!("Zenoh publisher on {key}: {e}"))?;
    let _ = ready.send(Ok(()));
    let mut bundle = Bundle::new();
    while !stop.load(Ordering::Relaxed) {
        wait_for_event(&ports.report_event, Duration::from_millis(50)).map_err(port_error)?;
        ports.take_uplink()?;
        bundle.clear();
        ports.take_radio(&mut bundle)?;
        for u in &ports.uplinks {
            bundle.push(&Frame::Uplink(*u));
        }
        put_bundle(&publisher, &mut bundle, stats)?;
    }
    Ok(())
}

/// Listens to every cell within one of a vehicle's cell, and lets go of cells two away from
/// every vehicle (a vehicle moves well under a cell a window, so none is missed).
fn follow_vehicles(
    t: &Transport,
    position: &VehicleCells,
    cells: &mut BTreeMap<(i32, i32), Sub<VehicleState>>,
) -> Result<(), String> {
    for (_, c) in position.iter() {
        for cell in cells_around(c, 1) {
            if let Entry::Vacant(e) = cells.entry(cell) {
                e.insert(
                    t.subscriber(&t.names().radio_cell(cell.0, cell.1))
                        .map_err(port_error)?,
                );
            }
        }
    }
    cells.retain(|&cell, _| position.iter().any(|(_, c)| cell_distance(c, cell) <= 2));
    Ok(())
}
