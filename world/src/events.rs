//! The events of a run, as the referee and the supervisor report them and `events.csv` lists
//! them.

pub use config::events::EventKind;

/// One event of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Simulated time (s).
    pub time_s: f64,
    /// What happened.
    pub kind: EventKind,
    /// The vehicle it happened to.
    pub vehicle: u32,
    /// The other vehicle of a pair event.
    pub other: Option<u32>,
    /// The distance that triggered it (m): separation, clearance or distance to the target.
    pub value_m: Option<f64>,
    /// Free text: a building's name, a cell, a reason.
    pub detail: String,
}

/// Every event of a run in the order it happened: the referee's judgments and what the world
/// did (kills, restarts, losses, reassignments, detections, replans). Owned by the world, so
/// the referee only judges; `events.csv` is written from it as the run goes.
#[derive(Debug, Clone, Default)]
pub struct EventLog {
    events: Vec<Event>,
    /// How many events were handed out by [`EventLog::unwritten`].
    written: usize,
}

impl EventLog {
    /// An empty log with room for a busy run's events, so ticks do not grow it early.
    pub fn new() -> EventLog {
        EventLog {
            events: Vec::with_capacity(256),
            written: 0,
        }
    }

    /// Records what the world did to vehicle `vehicle` (and `other`, for a pair) at `time_s`.
    pub fn note(&mut self, time_s: f64, kind: EventKind, vehicle: u32, other: Option<u32>, detail: &str) {
        self.record(time_s, kind, vehicle, other, None, detail);
    }

    /// As [`EventLog::note`], with the distance that goes with it (a detection's range).
    pub fn note_distance(
        &mut self,
        time_s: f64,
        kind: EventKind,
        vehicle: u32,
        other: Option<u32>,
        value_m: f64,
        detail: &str,
    ) {
        self.record(time_s, kind, vehicle, other, Some(value_m), detail);
    }

    /// Records one event.
    pub fn record(
        &mut self,
        time_s: f64,
        kind: EventKind,
        vehicle: u32,
        other: Option<u32>,
        value_m: Option<f64>,
        detail: &str,
    ) {
        self.events.push(Event {
            time_s,
            kind,
            vehicle,
            other,
            value_m,
            detail: detail.to_string(),
        });
    }

    /// Appends judged events (the referee's, since its last report).
    pub fn extend(&mut self, judged: &[Event]) {
        self.events.extend_from_slice(judged);
    }

    /// Every event so far, in the order they happened.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// The events since the last call (for writing `events.csv` as the run goes).
    pub fn unwritten(&mut self) -> &[Event] {
        let from = self.written;
        self.written = self.events.len();
        &self.events[from..]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_log_keeps_the_order_events_happened_in_and_hands_each_out_once() {
        let mut log = EventLog::new();
        log.note(1.0, EventKind::Kill, 3, None, "scheduled");
        let judged = [Event {
            time_s: 1.02,
            kind: EventKind::Conflict,
            vehicle: 1,
            other: Some(2),
            value_m: Some(3.5),
            detail: String::new(),
        }];
        log.extend(&judged);
        assert_eq!(log.unwritten().len(), 2);
        log.note_distance(2.0, EventKind::Detection, 4, Some(0), 12.5, "box");
        let fresh = log.unwritten();
        assert_eq!(fresh.len(), 1);
        assert_eq!(
            (fresh[0].kind, fresh[0].value_m),
            (EventKind::Detection, Some(12.5))
        );
        assert!(log.unwritten().is_empty());
        let kinds: Vec<EventKind> = log.events().iter().map(|e| e.kind).collect();
        assert_eq!(
            kinds,
            [EventKind::Kill, EventKind::Conflict, EventKind::Detection]
        );
    }
}
