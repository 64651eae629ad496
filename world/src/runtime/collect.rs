//! Collecting what the agents sent for a tick: their step reports (the lockstep barrier) and
//! telemetry, in lockstep and in wall mode.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use plumbing::transport::wait_for_event;

use super::{World, WorldError};

/// How long a lockstep tick may take before the world looks for dead agents, and how often it
/// looks at least while it waits.
const LIVENESS_EVERY: Duration = Duration::from_millis(20);

impl World<'_> {
    /// Waits until every live agent reported `tick`; dead or silent agents are lost.
    pub(super) fn collect_lockstep(
        &mut self,
        tick: u64,
        start_s: f64,
        stop: &AtomicBool,
    ) -> Result<(), WorldError> {
        let waiting_since = Instant::now();
        let mut last_check = Instant::now();
        let mut check_every = LIVENESS_EVERY;
        loop {
            self.fleet.drain_reports(&mut self.inbox, tick)?;
            if self.fleet.all_reported(tick) || stop.load(Ordering::Relaxed) {
                break;
            }
            // A healthy tick takes well under a millisecond; only a slow one pays for a look.
            // A look is one poll of the vehicles' pidfds, unless it must read every node's
            // files (a process ended, or one is not watched yet): then a large swarm looks less
            // often, so that at most a tenth of the wait goes to it.
            if waiting_since.elapsed() > LIVENESS_EVERY && last_check.elapsed() > check_every {
                let looked = Instant::now();
                self.check_liveness(start_s, Some(waiting_since))?;
                last_check = Instant::now();
                check_every = LIVENESS_EVERY.max(10 * looked.elapsed());
            }
            wait_for_event(&self.ports.report_event, Duration::from_millis(10))?;
        }
        // Each report carries its tick's telemetry, so all of this tick's is here.
        self.fleet.take_telemetry(&mut self.inbox, tick)?;
        Ok(())
    }

    /// Wall mode: the world keeps its own pace and takes whatever telemetry has arrived.
    pub(super) fn collect_wall(
        &mut self,
        tick: u64,
        start_s: f64,
        time_s: f64,
        run_start: &Instant,
        stop: &AtomicBool,
    ) -> Result<(), WorldError> {
        let due = *run_start + Duration::from_secs_f64(time_s);
        while Instant::now() < due && !stop.load(Ordering::Relaxed) {
            wait_for_event(
                &self.ports.report_event,
                due.saturating_duration_since(Instant::now())
                    .min(Duration::from_millis(5)),
            )?;
            // A vehicle on its own clock may be a tick ahead: its report waits for that tick.
            self.fleet.drain_reports(&mut self.inbox, tick)?;
        }
        self.fleet.take_telemetry(&mut self.inbox, tick)?;
        if tick.is_multiple_of(5) {
            self.check_liveness(start_s, None)?;
        }
        Ok(())
    }
}
