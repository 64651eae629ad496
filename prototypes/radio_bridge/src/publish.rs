//! `publish`: one sender on a radio cell, at a fixed rate or flat out, each sample stamped.
//!
//! Sample k carries `sequence` = k and `tick` = CLOCK_MONOTONIC (ns) just before it is
//! written into its shared-memory slot, `time_s` its slot's time on the schedule; the other
//! fields are a fixed, valid state.

use std::time::{Duration, Instant};

use config::wire::{NO_INTENT, NO_MOUTH, VehicleMode, VehicleState};

use crate::clock::monotonic_ns;
use crate::domain::{Cell, Domain, send_state};
use crate::error::BridgeError;

/// Vehicle id the prototype's sender claims.
const SENDER_ID: u32 = 1;

/// What one `publish` run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublishSummary {
    /// Samples sent.
    pub sent: u64,
    /// Slots of the schedule skipped because the publisher woke too late for them.
    pub skipped: u64,
    /// Wall time from the first send to the last (s).
    pub elapsed_s: f64,
    /// How late the latest send started against its slot (µs); 0 flat out.
    pub late_max_us: f64,
}

/// A valid state of vehicle `id` at rest at the origin, with no intent, plan or mouth.
pub fn blank_state(id: u32) -> VehicleState {
    VehicleState {
        sequence: 0,
        tick: 0,
        time_s: 0.0,
        position_m: [0.0; 3],
        velocity_mps: [0.0; 3],
        id,
        mode: VehicleMode::Cruise as u32,
        intent_m: NO_INTENT,
        intent_step_ms: 0,
        goal_plan_s: -1.0,
        mouth_m: NO_MOUTH.0,
        mouth_plan_s: NO_MOUTH.1,
    }
}

/// The send schedule: slots `period` apart from the start, as a radio's broadcast clock.
///
/// A publisher that wakes late sends once and skips the slots it missed, as a radio sends
/// its latest state and not a backlog: a catch-up burst would overflow the receivers'
/// buffers (32 samples) after a few-millisecond stall at 10 kHz, and count as loss.
struct Schedule {
    start: Instant,
    end: Instant,
    period: Option<Duration>,
    slot: u64,
    skipped: u64,
    late_max: Duration,
}

impl Schedule {
    fn new(rate_hz: f64, seconds: f64) -> Schedule {
        let start = Instant::now();
        Schedule {
            start,
            end: start + Duration::from_secs_f64(seconds),
            period: (rate_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / rate_hz)),
            slot: 0,
            skipped: 0,
            late_max: Duration::ZERO,
        }
    }

    /// Waits for the next slot and returns its simulated time (s), or `None` at the end.
    fn next(&mut self) -> Option<f64> {
        let Some(period) = self.period else {
            return (Instant::now() < self.end).then_some(0.0);
        };
        let due = self.start + period.mul_f64(self.slot as f64);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        } else {
            self.late_max = self.late_max.max(now - due);
            // The slot now running; those between are skipped.
            let current = ((now - self.start).as_secs_f64() / period.as_secs_f64()) as u64;
            self.skipped += current.saturating_sub(self.slot);
            self.slot = current.max(self.slot);
        }
        if Instant::now() >= self.end {
            return None;
        }
        let time_s = self.slot as f64 * period.as_secs_f64();
        self.slot += 1;
        Some(time_s)
    }
}

/// Publishes on `cell` of domain `domain` at `rate_hz` (0: as fast as it can) for `seconds`.
pub fn run(domain: &str, cell: Cell, rate_hz: f64, seconds: f64) -> Result<PublishSummary, BridgeError> {
    let domain = Domain::join(domain, "radio-bridge-publish")?;
    let publisher = domain.transport().publisher(&domain.radio_cell(cell))?;
    let mut schedule = Schedule::new(rate_hz, seconds);
    let mut state = blank_state(SENDER_ID);
    let mut sent = 0u64;
    while let Some(time_s) = schedule.next() {
        state.sequence = sent;
        state.time_s = time_s;
        state.tick = monotonic_ns();
        send_state(&publisher, state)?;
        sent += 1;
    }
    Ok(PublishSummary {
        sent,
        skipped: schedule.skipped,
        elapsed_s: schedule.start.elapsed().as_secs_f64(),
        late_max_us: schedule.late_max.as_secs_f64() * 1e6,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_publisher_skips_slots_instead_of_bursting() {
        let mut s = Schedule::new(1000.0, 1.0);
        assert_eq!(s.next(), Some(0.0));
        std::thread::sleep(Duration::from_millis(20));
        let t = s.next().expect("inside the second");
        // About 20 slots missed at once: one send now, the rest skipped.
        assert!(t >= 0.019, "{t}");
        assert!(s.skipped >= 18, "{}", s.skipped);
        let next = s.next().expect("inside the second");
        assert!(next >= t + 0.001 - 1e-9, "the slot after: {next} after {t}");
    }
}
