//! What the vehicles send the world, from the one uplink service: each message sorted by kind
//! into a buffer, and taken from there when the world reaches its tick.
//!
//! In a lockstep window a vehicle may be ticks ahead of the world, so a message waits in its
//! buffer until the world reaches the tick it was sent at; messages of one kind come out in
//! the order they arrived.

use config::transport::{Sub, TransportError};
use config::wire::{
    LOCKSTEP_WINDOW_MAX_TICKS, ObstacleReport, PredictionSample, ReplanRequest, StepReport, TelemetrySample,
    Uplink, UplinkKind,
};
use std::time::Instant;

use super::AgentStatus;

/// Messages of one kind that arrived for a tick the world has not taken yet, in arrival order.
pub(super) struct Ahead<T> {
    items: Vec<T>,
}

impl<T: Copy> Ahead<T> {
    /// A buffer for `n` messages before it allocates.
    pub(super) fn with_capacity(n: usize) -> Ahead<T> {
        Ahead {
            items: Vec::with_capacity(n),
        }
    }

    /// Hands `take` every held message of tick `tick` or earlier, in arrival order.
    pub(super) fn release(&mut self, tick: u64, tick_of: impl Fn(&T) -> u64, mut take: impl FnMut(T)) {
        self.items.retain(|item| {
            let due = tick_of(item) <= tick;
            if due {
                take(*item);
            }
            !due
        });
    }

    /// Keeps `item` for a later tick.
    pub(super) fn hold(&mut self, item: T) {
        self.items.push(item);
    }
}

/// The uplink's subscriber and the messages taken from it, per kind.
pub(super) struct Inbox {
    uplink: Sub<Uplink>,
    pub(super) reports: Ahead<StepReport>,
    pub(super) telemetry: Ahead<TelemetrySample>,
    pub(super) predictions: Ahead<PredictionSample>,
    pub(super) obstacle_reports: Ahead<ObstacleReport>,
    pub(super) replan_requests: Ahead<ReplanRequest>,
}

impl Inbox {
    /// Reads `uplink`, with room for a window and a tick of each per vehicle of `n` before
    /// anything allocates.
    pub(super) fn new(uplink: Sub<Uplink>, n: usize) -> Inbox {
        let window = LOCKSTEP_WINDOW_MAX_TICKS as usize + 1;
        Inbox {
            uplink,
            reports: Ahead::with_capacity(n * window),
            telemetry: Ahead::with_capacity(n * window),
            predictions: Ahead::with_capacity(n * window),
            obstacle_reports: Ahead::with_capacity(n),
            replan_requests: Ahead::with_capacity(n),
        }
    }

    /// Sorts everything that has arrived into its buffer. A step report counts as hearing from
    /// its vehicle and raises the tick it has reported, in `agents`, as it arrives.
    pub(super) fn pump(&mut self, agents: &mut [AgentStatus]) -> Result<(), TransportError> {
        while let Some(m) = self
            .uplink
            .receive()
            .map_err(|e| TransportError::receive("uplink", e))?
        {
            let kind = UplinkKind::from_wire(m.kind);
            if matches!(kind, Some(UplinkKind::Step | UplinkKind::Ready))
                && let Some(a) = agents.get_mut(m.report.id as usize)
            {
                a.reported_tick = a.reported_tick.max(m.report.tick);
                a.last_heard = Some(Instant::now());
            }
            match kind {
                Some(UplinkKind::Step) => {
                    self.reports.hold(m.report);
                    self.telemetry.hold(m.telemetry);
                }
                Some(UplinkKind::Ready) => self.reports.hold(m.report),
                Some(UplinkKind::Prediction) => self.predictions.hold(m.prediction),
                Some(UplinkKind::Obstacle) => self.obstacle_reports.hold(m.obstacle),
                Some(UplinkKind::Replan) => self.replan_requests.hold(m.replan),
                None => tracing::warn!(kind = m.kind, "an uplink message of no known kind was ignored"),
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Ahead;

    #[test]
    fn held_messages_come_out_at_their_tick_in_arrival_order() {
        let mut ahead = Ahead::with_capacity(4);
        for (tick, id) in [(3, 'a'), (2, 'b'), (4, 'c'), (2, 'd')] {
            ahead.hold((tick, id));
        }
        let mut out = Vec::new();
        ahead.release(1, |m| m.0, |m| out.push(m.1));
        assert!(out.is_empty(), "nothing is due before its tick");
        ahead.release(2, |m| m.0, |m| out.push(m.1));
        assert_eq!(out, ['b', 'd']);
        ahead.release(4, |m| m.0, |m| out.push(m.1));
        assert_eq!(out, ['b', 'd', 'a', 'c']);
        ahead.release(9, |m| m.0, |m| out.push(m.1));
        assert_eq!(out.len(), 4, "each message once");
    }
}
