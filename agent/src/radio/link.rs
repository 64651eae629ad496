//! The agent's radio over iceoryx2: publish on the service of the radio cell it is in, listen
//! to the 3×3 cells around it, keep only senders within the sensing range.
//!
//! Cells have the side of the sensing range, so every sender in range is in one of the nine
//! cells: receive cost grows with local density, not with the swarm (area-of-interest
//! management). Ports are remade only when the vehicle crosses into another cell.

use config::Scenario;
use config::scenario::RadioSpec;
use config::wire::VehicleState;
use nalgebra::Vector3;
use plumbing::transport::{Pub, Sub, Transport, TransportError};

use crate::radio::message_check::{MessageCheck, Rejection, WALL_FUTURE_TICKS};
use crate::radio::{Admission, BurstLoss, ImpairedInbox, RadioError, RadioImpairments, radio_cell};

/// Broadcasts held between arrival and delivery (in flight, or waiting out their latency).
const INBOX_CAPACITY: usize = 1024;

/// The receiver-side impairments a scenario's radio asks for.
pub fn impairments(radio: &RadioSpec) -> RadioImpairments {
    let bursty = radio.burst_length > 1.0;
    RadioImpairments {
        latency_ms: radio.latency_ms,
        jitter_ms: radio.jitter_ms,
        // With bursts, the loss probability is the channel's long-run rate, not an extra one.
        loss_probability: if bursty { 0.0 } else { radio.loss_probability },
        burst: bursty.then(|| BurstLoss::gilbert(radio.burst_length, radio.loss_probability)),
    }
}

/// Counters of the radio link, reported in every step report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RadioCounters {
    /// Broadcasts sent.
    pub sent: u32,
    /// Broadcasts accepted from senders in range.
    pub received: u32,
    /// Broadcasts discarded because the sender was beyond the sensing range.
    pub out_of_range: u32,
    /// Broadcasts rejected as malformed, per [`config::wire::REJECTION_REASONS`].
    pub rejected: [u32; config::wire::REJECTION_KINDS],
    /// Broadcasts lost to radio impairments or a full receive buffer (a read that finds one
    /// sender's iceoryx2 queue full counts one: it may have overwritten the oldest).
    pub lost: u32,
}

/// The 3×3 cells around `cell`.
fn window((ix, iy): (i32, i32)) -> [(i32, i32); 9] {
    let mut cells = [(0, 0); 9];
    for (k, c) in cells.iter_mut().enumerate() {
        *c = (ix + k as i32 % 3 - 1, iy + k as i32 / 3 - 1);
    }
    cells
}

/// The publisher of vehicle `vehicle` in `cell`, refused when the cell then holds more than
/// `capacity` vehicles: its service is sized for that many, and a silent drop would be worse.
fn cell_publisher(
    transport: &Transport,
    vehicle: u32,
    cell: (i32, i32),
    capacity: usize,
) -> Result<Pub<VehicleState>, RadioLinkError> {
    let (publisher, vehicles) =
        transport.counted_publisher(&transport.names().radio_cell(cell.0, cell.1), capacity)?;
    if vehicles > capacity {
        return Err(RadioLinkError::CellFull {
            vehicle,
            cell,
            vehicles,
            capacity,
        });
    }
    Ok(publisher)
}

fn open_cell(transport: &Transport, (ix, iy): (i32, i32)) -> Result<Sub<VehicleState>, TransportError> {
    transport.subscriber(&transport.names().radio_cell(ix, iy))
}

/// Why the radio could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum RadioLinkError {
    /// An iceoryx2 port failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The scenario's impairments are not a valid radio model.
    #[error("radio impairments: {0:?}")]
    Impairments(RadioError),
    /// A radio cell holds more vehicles than its service is sized for.
    #[error(
        "vehicle {vehicle}: radio cell ({}, {}) holds {vehicles} vehicles, more than its limit of {capacity} (radio.cell_capacity; docs/PERFORMANCE.md)",
        cell.0,
        cell.1
    )]
    CellFull {
        /// The vehicle that entered the full cell.
        vehicle: u32,
        /// The cell.
        cell: (i32, i32),
        /// Vehicles in it with this one (the service's publishers).
        vehicles: usize,
        /// The scenario's density limit.
        capacity: usize,
    },
}

impl From<RadioError> for RadioLinkError {
    fn from(e: RadioError) -> RadioLinkError {
        RadioLinkError::Impairments(e)
    }
}

/// A subscriber of one radio cell.
struct CellSubscriber {
    cell: (i32, i32),
    /// Broadcasts sent at or before this tick may or may not have reached a subscriber opened
    /// during it (the sender may have stepped first), so they are dropped for determinism.
    opened_at_tick: u64,
    port: Sub<VehicleState>,
}

/// The radio cells a vehicle publishes and listens in.
#[derive(Debug, Clone, Copy)]
struct CellSpec {
    /// A cell's side (m).
    side_m: f64,
    /// How far a broadcast is heard (m).
    range_m: f64,
    /// The scenario's radio-cell density limit (vehicles).
    capacity: usize,
}

/// One vehicle's radio: its publisher, its nine subscribers and the held-back messages.
pub struct RadioLink {
    own_id: u32,
    check: MessageCheck,
    /// The radio cells' size and limit.
    cells: CellSpec,
    cell: (i32, i32),
    publisher: Pub<VehicleState>,
    /// The publisher of the cell left at the last broadcast tick, kept until the next one: a
    /// neighbour a window behind may not have read its last broadcast yet, and iceoryx2 drops
    /// what a subscriber has not read when its publisher goes.
    previous: Option<Pub<VehicleState>>,
    /// One subscriber per cell of the 3×3 window, with the tick it was opened at.
    subscribers: Vec<CellSubscriber>,
    inbox: Box<ImpairedInbox<VehicleState, INBOX_CAPACITY>>,
    /// Broadcasts of the current tick (from neighbours that stepped first), with their cell:
    /// held out of the inbox until the next tick, so that closing a cell drops them whether or
    /// not they had arrived yet.
    early: Vec<((i32, i32), VehicleState)>,
    sequence: u64,
    /// The link's counters.
    pub counters: RadioCounters,
}

impl RadioLink {
    /// Opens the ports of vehicle `own_id` of `scenario` around `position_m`.
    pub fn open(
        transport: &Transport,
        own_id: u32,
        scenario: &Scenario,
        position_m: Vector3<f64>,
    ) -> Result<RadioLink, RadioLinkError> {
        let (radio, seed, tick_ms) = (&scenario.radio, scenario.seed, scenario.clock.tick_ms);
        let range_m = radio.sensing_range_m;
        let v = &scenario.vehicles;
        let future_ticks = match scenario.clock.mode {
            // A neighbour may be up to a window ahead: its broadcast waits for its tick.
            config::scenario::ClockMode::Lockstep => config::wire::LOCKSTEP_WINDOW_MAX_TICKS - 1,
            config::scenario::ClockMode::Wall => WALL_FUTURE_TICKS,
        };
        let check = MessageCheck::new(
            own_id,
            v.count,
            scenario.map.min_m,
            scenario.map.max_m,
            v.max_speed_mps,
            v.max_climb_mps,
            tick_ms as f64 / 1000.0,
            range_m,
            future_ticks,
        );
        let side_m = range_m;
        let inbox = Box::new(ImpairedInbox::new(impairments(radio), seed, own_id, tick_ms)?);
        let cell = radio_cell(position_m, side_m);
        let capacity = scenario.radio_cell_capacity() as usize;
        let publisher = cell_publisher(transport, own_id, cell, capacity)?;
        let mut subscribers = Vec::with_capacity(9);
        for c in window(cell) {
            subscribers.push(CellSubscriber {
                cell: c,
                opened_at_tick: 0,
                port: open_cell(transport, c)?,
            });
        }
        Ok(RadioLink {
            own_id,
            check,
            cells: CellSpec {
                side_m,
                range_m,
                capacity,
            },
            cell,
            publisher,
            previous: None,
            subscribers,
            inbox,
            early: Vec::with_capacity(INBOX_CAPACITY),
            sequence: 0,
            counters: RadioCounters::default(),
        })
    }

    /// The radio cell the ports are open for.
    pub fn cell(&self) -> (i32, i32) {
        self.cell
    }

    /// Moves the ports when `position_m` lies in another cell at tick `tick`: cells that stay
    /// in the 3×3 window keep their subscriber (nothing queued on them is lost), cells that
    /// leave it are closed, cells that enter it are opened.
    pub fn follow(
        &mut self,
        transport: &Transport,
        position_m: Vector3<f64>,
        tick: u64,
    ) -> Result<(), RadioLinkError> {
        // Every neighbour has read what was sent before the last broadcast tick by now.
        self.previous = None;
        let cell = radio_cell(position_m, self.cells.side_m);
        if cell == self.cell {
            return Ok(());
        }
        // No drain here: everything sent before this tick was drained at its start, and what a
        // closing cell's subscriber may hold now is this tick's broadcast of a sender that is out
        // of range from the new cell — and is there or not depending on who stepped first.
        let keep = window(cell);
        // Senders in a cell leaving the window are beyond the sensing range from the new cell.
        self.subscribers.retain(|s| keep.contains(&s.cell));
        self.early.retain(|(c, _)| keep.contains(c));
        for c in keep {
            if !self.subscribers.iter().any(|s| s.cell == c) {
                self.subscribers.push(CellSubscriber {
                    cell: c,
                    opened_at_tick: tick,
                    port: open_cell(transport, c)?,
                });
            }
        }
        let publisher = cell_publisher(transport, self.own_id, cell, self.cells.capacity)?;
        self.previous = Some(std::mem::replace(&mut self.publisher, publisher));
        self.cell = cell;
        Ok(())
    }

    /// Broadcasts this vehicle's state; the sequence number is filled in here.
    pub fn broadcast(&mut self, mut state: VehicleState) -> Result<(), TransportError> {
        state.sequence = self.sequence;
        self.sequence += 1;
        self.publisher
            .send_copy(state)
            .map_err(|e| TransportError::send("radio", e))?;
        self.counters.sent += 1;
        Ok(())
    }

    /// Moves every broadcast sent before `now_tick` into the inbox, where the radio model
    /// drops or delays it; this tick's broadcasts wait in `early`.
    fn drain_into_inbox(&mut self, now_tick: u64) {
        let mut k = 0;
        while k < self.early.len() {
            if self.early[k].1.tick < now_tick {
                let (cell, state) = self.early.swap_remove(k);
                self.offer(state, cell, now_tick);
            } else {
                k += 1;
            }
        }
        for s in 0..self.subscribers.len() {
            // iceoryx2 hands out one sender's queue whole before the next one's, so a run of a
            // whole buffer from one sender means its queue was full: it may have overwritten the
            // oldest. Counted, so that a reader that fell behind shows in the summary.
            let full = self.subscribers[s].port.buffer_size();
            let mut run: Option<(iceoryx2::identifiers::UniquePublisherId, usize)> = None;
            // A receive error means a vanished publisher's segment: nothing left to read.
            while let Ok(Some(sample)) = self.subscribers[s].port.receive() {
                let origin = sample.origin();
                let length = match run {
                    Some((o, n)) if o == origin => n + 1,
                    _ => 1,
                };
                run = Some((origin, length));
                if length == full {
                    self.counters.lost += 1;
                }
                let state = *sample;
                let sub = &self.subscribers[s];
                if state.id == self.own_id || (sub.opened_at_tick > 0 && state.tick <= sub.opened_at_tick) {
                    // Our own broadcast on our own cell, or one that may or may not have reached
                    // a subscriber opened during its tick.
                    continue;
                }
                if self.check.from_the_future(&state, now_tick) {
                    // Refused now: held in `early`, a flood of them would crowd out real ones.
                    self.reject(Rejection::BadTime);
                    continue;
                }
                if state.tick >= now_tick {
                    if self.early.len() < self.early.capacity() {
                        self.early.push((sub.cell, state));
                    } else {
                        self.counters.lost += 1;
                    }
                    continue;
                }
                let cell = sub.cell;
                self.offer(state, cell, now_tick);
            }
        }
    }

    fn reject(&mut self, why: Rejection) {
        self.counters.rejected[why as usize] += 1;
    }

    fn offer(&mut self, state: VehicleState, service_cell: (i32, i32), now_tick: u64) {
        if let Err(why) = self.check.check(&state, service_cell, now_tick) {
            self.reject(why);
            return;
        }
        // Heard at the earliest in the tick after it was sent, so that in lockstep what a vehicle
        // hears never depends on which neighbour stepped first.
        match self.inbox.offer(state, state.tick + 1) {
            Ok(Admission::DeliverAt { .. }) => {}
            Ok(Admission::Lost) | Err(_) => self.counters.lost += 1,
        }
    }

    /// Delivers, in (delivery tick, sender, sequence) order, every broadcast due by tick
    /// `now_tick` from a sender within range of `own_position_m`.
    pub fn deliver(
        &mut self,
        now_tick: u64,
        own_position_m: Vector3<f64>,
        mut accept: impl FnMut(&VehicleState),
    ) {
        self.drain_into_inbox(now_tick);
        while let Some(state) = self.inbox.pop_due(now_tick) {
            let distance = (Vector3::from(state.position_m) - own_position_m).norm();
            if distance > self.cells.range_m {
                self.counters.out_of_range += 1;
                continue;
            }
            self.counters.received += 1;
            accept(&state);
        }
    }
}
