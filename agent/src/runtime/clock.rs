//! The agent's two clock loops: lockstep steps through each window of ticks the world issues;
//! wall mode takes the world's first tick as the start signal and paces itself on the
//! monotonic clock.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::wire::ClockCommand;
use plumbing::transport::{TransportError, wait_for_event};

use super::{AgentExit, AgentRunError, FlyingAgent};

/// How often an agent repeats "ready" until the clock starts (the world may have missed it).
const READY_REPEAT: Duration = Duration::from_secs(1);

/// How long one wait for the world's clock event lasts before the loop looks at `stop` again.
const CLOCK_WAIT: Duration = Duration::from_millis(50);

impl FlyingAgent {
    /// Steps through each window of ticks the world issues, until it says stop or goes silent.
    pub(super) fn run_lockstep(&mut self, stop: &AtomicBool) -> Result<AgentExit, AgentRunError> {
        let mut last_heard = Instant::now();
        let mut last_tick = 0u64;
        let mut last_ready = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(AgentExit::Interrupted);
            }
            if last_tick == 0 && last_ready.elapsed() > READY_REPEAT {
                // Until the clock starts, say "ready" again: the world may have missed it.
                last_ready = Instant::now();
                self.report(0, None)?;
            }
            // Woken by the world's clock event; the timeout bounds the wait for a dead world.
            // Before the first tick the world notifies it while the swarm joins: it is alive.
            if wait_for_event(&self.ports.clock_event, CLOCK_WAIT)? {
                last_heard = Instant::now();
            }
            while let Some(tick) = self
                .ports
                .clock
                .receive()
                .map_err(|e| TransportError::receive("clock", e))?
            {
                last_heard = Instant::now();
                if tick.command == ClockCommand::Stop as u32 {
                    return Ok(AgentExit::Stopped);
                }
                // The window from the first tick not stepped yet (a replacement starts at the
                // window's first) to its last; a step that asked the world for something ends
                // it early, and the world's tick after it says when to go on. A tick the
                // vehicle has stepped already is the world's answer to another vehicle, which
                // asked earlier in the window: one that asked later still waits for its own.
                if tick.tick <= last_tick {
                    continue;
                }
                let from = tick.tick;
                for t in from..=tick.until {
                    self.refresh_mission()?;
                    self.step(t)?;
                    last_tick = t;
                    if self.requests.asked {
                        break;
                    }
                }
                if from <= tick.until {
                    self.wake_world()?;
                }
            }
            // Before the first tick the world is waiting for the rest of the swarm to join, and
            // says so every JOIN_HEARTBEAT.
            let patience = if last_tick == 0 {
                self.args.join_timeout
            } else {
                self.args.world_timeout
            };
            if last_heard.elapsed() > patience {
                tracing::warn!(
                    id = self.args.id,
                    "world silent for {patience:?}: holding position and exiting"
                );
                return Ok(AgentExit::WorldLost);
            }
        }
    }

    /// Waits for the world's first tick; `Some(exit)` when the run ends before it.
    fn wait_for_start(&mut self, stop: &AtomicBool) -> Result<Option<AgentExit>, AgentRunError> {
        let mut go = Instant::now();
        let mut last_ready = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(Some(AgentExit::Interrupted));
            }
            if last_ready.elapsed() > READY_REPEAT {
                last_ready = Instant::now();
                self.report(0, None)?;
            }
            if wait_for_event(&self.ports.clock_event, CLOCK_WAIT)? {
                // The world's clock event: a tick, or its word that the swarm is still joining.
                go = Instant::now();
            }
            if let Some(tick) = self
                .ports
                .clock
                .receive()
                .map_err(|e| TransportError::receive("clock", e))?
            {
                if tick.command == ClockCommand::Stop as u32 {
                    return Ok(Some(AgentExit::Stopped));
                }
                self.cadence.joined_late = tick.tick > 1;
                return Ok(None);
            }
            // The world starts the clock once the whole swarm has joined; until then it
            // notifies the clock event every JOIN_HEARTBEAT.
            if go.elapsed() > self.args.join_timeout {
                return Ok(Some(AgentExit::WorldLost));
            }
        }
    }

    /// Steps on its own monotonic clock from the world's first tick, until the world says stop
    /// or goes silent; counts the steps that overran their deadline.
    pub(super) fn run_wall(&mut self, stop: &AtomicBool) -> Result<AgentExit, AgentRunError> {
        // The world's first tick is the common start signal; from then on the agent paces
        // itself on the monotonic clock, as flight software would.
        if let Some(exit) = self.wait_for_start(stop)? {
            return Ok(exit);
        }
        let start = Instant::now();
        let tick_period = Duration::from_secs_f64(self.cadence.tick_s);
        let mut tick = 0u64;
        let mut last_heard = Instant::now();
        loop {
            tick += 1;
            if stop.load(Ordering::Relaxed) {
                return Ok(AgentExit::Interrupted);
            }
            while let Some(t) = self
                .ports
                .clock
                .receive()
                .map_err(|e| TransportError::receive("clock", e))?
            {
                last_heard = Instant::now();
                if t.command == ClockCommand::Stop as u32 {
                    return Ok(AgentExit::Stopped);
                }
            }
            // How late this step starts against its schedule: the loop's jitter.
            let scheduled = start + tick_period * (tick - 1) as u32;
            self.health
                .lateness
                .record(Instant::now().saturating_duration_since(scheduled));
            self.refresh_mission()?;
            self.step(tick)?;
            self.wake_world()?;
            let deadline = start + tick_period * tick as u32;
            let now = Instant::now();
            if now > deadline {
                self.health.deadline_misses += 1;
            } else {
                std::thread::sleep(deadline - now);
            }
            if last_heard.elapsed() > self.args.world_timeout {
                return Ok(AgentExit::WorldLost);
            }
        }
    }
}
