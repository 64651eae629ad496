//! What the vehicles send the world, from the one uplink service: each message sorted by kind
//! into a buffer, and taken from there when the world reaches its tick.
//!
//! In a lockstep window a vehicle may be ticks ahead of the world, so a message waits in its
//! buffer until the world reaches the tick it was sent at; messages of one kind come out in
//! the order they arrived.

use config::wire::{
    LOCKSTEP_WINDOW_MAX_TICKS, ObstacleReport, PredictionSample, ReplanRequest, StepReport, TelemetrySample,
    Uplink, UplinkKind,
};
use plumbing::transport::{Sub, TransportError};
use std::time::Instant;

use super::fleet::AgentStatus;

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
    /// Messages of no known kind ignored so far (only a foreign or broken sender sends them).
    unknown: u64,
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
            unknown: 0,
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
                None => {
                    // Said once: a sender of garbage must not flood the log.
                    self.unknown += 1;
                    if self.unknown == 1 {
                        tracing::warn!(
                            kind = m.kind,
                            "an uplink message of no known kind was ignored (and any later ones will be)"
                        );
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plumbing::transport::Transport;

    /// Takes every message of tick `tick` or earlier out of `ahead`.
    fn due<T: Copy>(ahead: &mut Ahead<T>, tick: u64, tick_of: impl Fn(&T) -> u64) -> Vec<T> {
        let mut out = Vec::new();
        ahead.release(tick, tick_of, |m| out.push(m));
        out
    }

    #[test]
    fn each_kind_lands_in_its_buffer_and_waits_for_its_tick() {
        let run = format!("inbox-{}", std::process::id());
        let root = format!("{}/urban-swarm-test-{run}/", std::env::temp_dir().display());
        let transport = Transport::join(&run, &root, 4, "world").expect("transport");
        let names = transport.names().clone();
        let mut inbox = Inbox::new(transport.subscriber(&names.uplink()).expect("subscriber"), 4);
        let sender = transport.publisher(&names.uplink()).expect("publisher");
        let report = StepReport {
            tick: 3,
            id: 2,
            ..StepReport::default()
        };
        let telemetry = TelemetrySample {
            tick: 3,
            id: 2,
            ..TelemetrySample::default()
        };
        let prediction = PredictionSample {
            tick: 4,
            id: 1,
            ..PredictionSample::default()
        };
        let obstacle = ObstacleReport {
            tick: 3,
            observer: 1,
            ..ObstacleReport::default()
        };
        let replan = ReplanRequest {
            tick: 5,
            vehicle: 3,
            ..ReplanRequest::default()
        };
        let foreign = Uplink {
            kind: 99,
            ..Uplink::default()
        };
        for m in [
            Uplink::step(report, telemetry),
            Uplink::prediction(prediction),
            Uplink::obstacle(obstacle),
            Uplink::replan(replan),
            foreign,
        ] {
            sender.send_copy(m).expect("send");
        }
        let mut agents = vec![AgentStatus::default(); 4];
        inbox.pump(&mut agents).expect("pump");
        // A step counts as hearing from its vehicle on arrival, whatever tick the world is at.
        assert_eq!(agents[2].reported_tick, 3);
        assert!(agents[2].last_heard.is_some() && agents[1].last_heard.is_none());
        assert!(
            due(&mut inbox.reports, 2, |r| r.tick).is_empty(),
            "not before its tick"
        );
        assert_eq!(due(&mut inbox.reports, 3, |r| r.tick), [report]);
        assert_eq!(due(&mut inbox.telemetry, 3, |t| t.tick), [telemetry]);
        assert!(due(&mut inbox.predictions, 3, |p| p.tick).is_empty());
        assert_eq!(due(&mut inbox.predictions, 4, |p| p.tick), [prediction]);
        assert_eq!(due(&mut inbox.obstacle_reports, 3, |o| o.tick), [obstacle]);
        assert_eq!(due(&mut inbox.replan_requests, 5, |q| q.tick), [replan]);
        assert_eq!(inbox.unknown, 1, "the foreign message is counted and dropped");
        drop((inbox, sender, transport));
        config::ipc::remove_run_files(&run, &root).expect("clean run");
        let _ = std::fs::remove_dir_all(&root);
    }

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
