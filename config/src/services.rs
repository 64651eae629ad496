//! The iceoryx2 services of one run, all under a per-run prefix: each a typed topic that
//! carries its payload type and its kind's settings, so a port of the wrong type or settings
//! cannot be opened on it.

use std::marker::PhantomData;

use crate::ipc::{EXTRA_PARTICIPANTS, RunLimits};
use crate::wire::{ClockTick, Departure, ObstacleReport, Uplink, VehicleState};

/// How a service of one kind keeps and buffers samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceSettings {
    /// Samples a late subscriber receives from the past.
    pub history: usize,
    /// Samples buffered per publisher → subscriber connection.
    pub buffer: usize,
    /// Samples a subscriber may hold received at once.
    pub borrowed: usize,
}

/// Samples a subscriber may hold at once on a service that does not need fewer: iceoryx2's
/// default.
pub const DEFAULT_BORROWED: usize = 2;

/// The settings of each service kind of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServiceKind {
    /// Radio state broadcasts: no history, buffered for the clock mode (`RunLimits::radio_buffer`).
    Radio,
    /// Lockstep clock ticks: no history.
    Clock,
    /// The uplink and the sensors: no history; buffered for a reader that falls behind.
    Report,
    /// The brief and orders: the latest version is kept for late joiners.
    Blob,
    /// Departures of other hosts' vehicles: room for the whole swarm at once (a host lost).
    Departures,
}

impl ServiceKind {
    /// The settings of this kind for a swarm with `limits`.
    pub fn settings(self, limits: &RunLimits) -> ServiceSettings {
        match self {
            // A vehicle copies each broadcast out and lets it go before the next: room for a
            // second borrowed sample would cost every publisher a sample per subscriber the
            // cell allows, and every connection a byte for each of those.
            ServiceKind::Radio => ServiceSettings {
                history: 0,
                buffer: limits.radio_buffer,
                borrowed: 1,
            },
            ServiceKind::Clock => ServiceSettings {
                history: 0,
                buffer: 4,
                borrowed: DEFAULT_BORROWED,
            },
            ServiceKind::Report => ServiceSettings {
                history: 0,
                buffer: REPORT_BUFFER,
                borrowed: DEFAULT_BORROWED,
            },
            ServiceKind::Blob => ServiceSettings {
                history: 1,
                buffer: 2,
                borrowed: DEFAULT_BORROWED,
            },
            ServiceKind::Departures => ServiceSettings {
                history: 0,
                buffer: REPORT_BUFFER.max(limits.max_subscribers),
                borrowed: DEFAULT_BORROWED,
            },
        }
    }
}

/// Who publishes on a service and who subscribes. A side that is one process and a few tools
/// gets ports for [`EXTRA_PARTICIPANTS`]; a side that is every vehicle gets ports for the
/// swarm. The buffers iceoryx2 keeps per publisher grow with the subscribers a service allows,
/// and every connection with them, so a service sized for the swarm on both sides costs every
/// vehicle memory in proportion to the swarm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fanout {
    /// Every vehicle publishes and subscribes (the shared obstacles).
    AllToAll,
    /// Every vehicle publishes, the world subscribes (the uplink).
    ToWorld,
    /// The world publishes, every vehicle subscribes (clock, brief).
    FromWorld,
    /// One publisher and one subscriber (a vehicle's sensor, its orders).
    OneToOne,
}

impl Fanout {
    /// Publishers and subscribers a service of this fan-out allows under `limits`.
    pub fn ports(self, limits: &RunLimits) -> (usize, usize) {
        self.sides(limits.max_publishers, limits.max_subscribers)
    }

    /// Notifiers and listeners an event service of this fan-out allows under `limits`: each
    /// port reserves a slot for every port of the other side the service allows.
    pub fn event_ports(self, limits: &RunLimits) -> (usize, usize) {
        self.sides(limits.max_event_ports, limits.max_event_ports)
    }

    /// The sending and the receiving side's ports: `all_send` and `all_receive` on a side that
    /// is every vehicle, [`EXTRA_PARTICIPANTS`] on one that is the world and a few tools.
    fn sides(self, all_send: usize, all_receive: usize) -> (usize, usize) {
        let few = EXTRA_PARTICIPANTS.min(all_send);
        match self {
            Fanout::AllToAll => (all_send, all_receive),
            Fanout::ToWorld => (all_send, few),
            Fanout::FromWorld => (few, all_receive),
            Fanout::OneToOne => (few, few),
        }
    }
}

/// Samples a subscriber of a report service (the uplink, a vehicle's sensor) holds unread from
/// each publisher: far more than a window of one vehicle's steps, solves and shares for the
/// world, and than a tick of relayed obstacle reports for a vehicle.
pub const REPORT_BUFFER: usize = 256;

/// A publish-subscribe service of fixed-size `T` samples with its kind's settings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topic<T> {
    name: String,
    kind: ServiceKind,
    fanout: Fanout,
    payload: PhantomData<fn() -> T>,
}

impl<T> Topic<T> {
    fn new(name: String, kind: ServiceKind, fanout: Fanout) -> Topic<T> {
        Topic {
            name,
            kind,
            fanout,
            payload: PhantomData,
        }
    }

    /// Who publishes and who subscribes.
    pub fn fanout(&self) -> Fanout {
        self.fanout
    }

    /// The iceoryx2 service name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// How the service keeps and buffers samples.
    pub fn kind(&self) -> ServiceKind {
        self.kind
    }
}

/// A publish-subscribe service of byte blobs (JSON), the latest kept for late joiners.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BlobTopic {
    name: String,
    fanout: Fanout,
}

impl BlobTopic {
    /// Who publishes and who subscribes.
    pub fn fanout(&self) -> Fanout {
        self.fanout
    }

    /// The iceoryx2 service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// An event service: notifiers wake listeners.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EventTopic {
    name: String,
    fanout: Fanout,
}

impl EventTopic {
    /// The iceoryx2 service name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Who notifies and who listens.
    pub fn fanout(&self) -> Fanout {
        self.fanout
    }
}

/// Builds the service names of one run; two runs with different prefixes never share one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    run: String,
}

impl ServiceNames {
    /// Names for the run called `run` (letters, digits, `-` and `_`).
    pub fn new(run: &str) -> ServiceNames {
        ServiceNames { run: run.to_string() }
    }

    /// The run's identifier.
    pub fn run(&self) -> &str {
        &self.run
    }

    /// Radio broadcasts of the vehicles inside horizontal radio cell (ix, iy).
    pub fn radio_cell(&self, ix: i32, iy: i32) -> Topic<VehicleState> {
        Topic::new(
            format!("urban-swarm/{}/radio/cell/{ix}/{iy}", self.run),
            ServiceKind::Radio,
            Fanout::AllToAll,
        )
    }

    /// Lockstep clock ticks from the world.
    pub fn clock(&self) -> Topic<ClockTick> {
        Topic::new(
            format!("urban-swarm/{}/clock", self.run),
            ServiceKind::Clock,
            Fanout::FromWorld,
        )
    }

    /// Everything the vehicles send the world: step reports with their ground truth, solves'
    /// predictions, obstacles shared and plans asked (one service, see [`Uplink`]).
    pub fn uplink(&self) -> Topic<Uplink> {
        Topic::new(
            format!("urban-swarm/{}/uplink", self.run),
            ServiceKind::Report,
            Fanout::ToWorld,
        )
    }

    /// The world's brief to the agents: the run's effective scenario, map included, as JSON bytes.
    pub fn brief(&self) -> BlobTopic {
        BlobTopic {
            name: format!("urban-swarm/{}/brief", self.run),
            fanout: Fanout::FromWorld,
        }
    }

    /// Event: the world published a clock tick (or the brief); agents wake on it.
    pub fn clock_event(&self) -> EventTopic {
        EventTopic {
            name: format!("urban-swarm/{}/clock-event", self.run),
            fanout: Fanout::FromWorld,
        }
    }

    /// Event: an agent sent something on the uplink; the world wakes on it.
    pub fn report_event(&self) -> EventTopic {
        EventTopic {
            name: format!("urban-swarm/{}/report-event", self.run),
            fanout: Fanout::ToWorld,
        }
    }

    /// What one vehicle's onboard obstacle sensor detects, from the world's sensor model, and
    /// the obstacle reports of vehicles within radio range, relayed by the world. The world
    /// reads the shares on the uplink: a service every vehicle both published and read cost
    /// each vehicle a connection per vehicle of the swarm (docs/PERFORMANCE.md, "Memory per
    /// agent").
    pub fn sensor(&self, vehicle: u32) -> Topic<ObstacleReport> {
        Topic::new(
            format!("urban-swarm/{}/sensor/{vehicle}", self.run),
            ServiceKind::Report,
            Fanout::OneToOne,
        )
    }

    /// Vehicles of other hosts that left the run, from the world's relay to the world (a run
    /// across hosts, docs/SCALING.md).
    pub fn departures(&self) -> Topic<Departure> {
        Topic::new(
            format!("urban-swarm/{}/departures", self.run),
            ServiceKind::Departures,
            Fanout::OneToOne,
        )
    }

    /// Vehicle `vehicle`'s orders ([`crate::Orders`]: its assignment and reference path) as
    /// JSON bytes, the latest kept for a restarted agent.
    pub fn orders(&self, vehicle: u32) -> BlobTopic {
        BlobTopic {
            name: format!("urban-swarm/{}/orders/{vehicle}", self.run),
            fanout: Fanout::OneToOne,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ClockMode;

    #[test]
    fn names_of_two_runs_never_collide() {
        let (a, b) = (ServiceNames::new("r1"), ServiceNames::new("r2"));
        assert_ne!(a.clock(), b.clock());
        assert_ne!(a.radio_cell(-1, 2), b.radio_cell(-1, 2));
        assert_ne!(a.radio_cell(-1, 2), a.radio_cell(2, -1));
        assert!(a.orders(3).name().starts_with("urban-swarm/r1/"));
        assert_ne!(a.orders(3), a.orders(4));
    }

    #[test]
    fn each_topic_carries_its_kind() {
        let names = ServiceNames::new("r1");
        assert_eq!(names.radio_cell(0, 0).kind(), ServiceKind::Radio);
        assert_eq!(names.clock().kind(), ServiceKind::Clock);
        assert_eq!(names.sensor(2).kind(), names.uplink().kind());
        assert_ne!(names.sensor(2).name(), names.sensor(3).name());
    }

    #[test]
    fn services_are_sized_by_who_publishes_and_who_subscribes() {
        use crate::ipc::RunLimits;
        let names = ServiceNames::new("r1");
        assert_eq!(names.uplink().fanout(), Fanout::ToWorld);
        assert_eq!(
            (names.clock().fanout(), names.brief().fanout()),
            (Fanout::FromWorld, Fanout::FromWorld)
        );
        assert_eq!(
            (names.sensor(3).fanout(), names.orders(3).fanout()),
            (Fanout::OneToOne, Fanout::OneToOne)
        );
        let l = RunLimits::for_run(1024, 73, ClockMode::Lockstep);
        assert_eq!(Fanout::AllToAll.ports(&l), (1040, 1040));
        assert_eq!(Fanout::ToWorld.ports(&l), (1040, 16));
        assert_eq!(Fanout::FromWorld.ports(&l), (16, 1040));
        assert_eq!(Fanout::OneToOne.ports(&l), (16, 16));
        // The world notifies every vehicle of a tick; every vehicle notifies the world of a report.
        assert_eq!(names.clock_event().fanout(), Fanout::FromWorld);
        assert_eq!(names.report_event().fanout(), Fanout::ToWorld);
        assert_eq!(Fanout::FromWorld.event_ports(&l), (16, 1040));
        assert_eq!(Fanout::ToWorld.event_ports(&l), (1040, 16));
        assert_eq!((l.radio_publishers, l.radio_subscribers), (89, 673));
        // Sixteen vehicles: radio cells as large as before, so nothing Fort Benning does changes.
        let fb = RunLimits::for_run(16, 73, ClockMode::Lockstep);
        assert_eq!((fb.radio_publishers, fb.radio_subscribers), (32, 32));
    }
}
