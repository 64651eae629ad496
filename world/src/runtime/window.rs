//! Lockstep windows: how far the world lets the clock run ahead of the slowest vehicle, and the
//! messages that arrive for ticks it has not reached yet.
//!
//! A vehicle's step at tick k needs what others sent before k: the radio states (sent at
//! broadcast ticks, heard from the next tick on), its sensor's detections (computed by the world
//! from the ground truth at k − 1), its plan and assignment (sent by the world on a fault, a
//! request, or an obstacle report). Where none of these can arrive between two ticks, vehicles
//! need not wait for each other between them: the world issues a window of ticks at once, up to
//! the next broadcast tick (the lookahead of conservative parallel simulation). A window ends
//! early where the world cannot rule out an input: a fault due, a vehicle that knows an obstacle
//! (it may share one or ask for a plan around one at any tick), a vehicle that could sense one.
//! A vehicle that asks for a plan inside a window waits for the world's answer. Every vehicle
//! therefore steps on exactly the inputs of a per-tick barrier, and `flight.csv` is the same
//! bytes either way (`tests/e2e_swarm.rs`).

use super::*;
use config::wire::{LOCKSTEP_WINDOW_MAX_TICKS, STEP_ASKED, STEP_HOLDS_OBSTACLES};

/// How many times its speed limits (horizontal plus vertical) a vehicle is assumed never to
/// exceed when the world bounds where it can be before it hears from it: a generous bound, as
/// an obstacle sensed where the bound said none could be would make the window unsound.
const SPEED_BOUND_FACTOR: f64 = 3.0;

impl FaultSchedule {
    /// Whether a kill or restart falls due at or before `time_s`.
    pub(super) fn due_by(&self, time_s: f64) -> bool {
        self.kills.due_by(time_s) || self.restarts.due_by(time_s)
    }
}

impl DueOrders {
    fn due_by(&self, time_s: f64) -> bool {
        self.orders
            .get(self.next)
            .is_some_and(|o| o.at_s <= time_s + 1e-9)
    }
}

impl World<'_> {
    /// Starts the window at `tick` (its faults applied): paces, senses, issues the ticks to
    /// the window's end, which it returns.
    pub(super) fn issue_window(
        &mut self,
        tick: u64,
        max_ticks: u64,
        faults: &FaultSchedule,
        run_start: &Instant,
    ) -> Result<u64, WorldError> {
        let tick_s = self.args.scenario.clock.tick_ms as f64 / 1000.0;
        let start_s = (tick - 1) as f64 * tick_s;
        self.pace(run_start, start_s);
        // A vehicle that senses something at the window's first tick may share it, which its
        // neighbours hear at the next.
        let until = if self.sense(tick, start_s)? > 0 {
            tick
        } else {
            self.window_end(tick, max_ticks, faults)
        };
        self.windows += 1;
        self.ports
            .tick(tick, until, tick as f64 * tick_s, ClockCommand::Step)?;
        Ok(until)
    }

    /// Whether the window at `tick` can be issued before the world has judged the tick before
    /// it: no fault falls due at its start (a fault reads the mission as judged), and its
    /// sensor would see nothing (a detection is an event, and events keep their order).
    pub(super) fn may_issue_early(&self, tick: u64, max_ticks: u64, faults: &FaultSchedule) -> bool {
        let s = &self.args.scenario;
        let start_s = (tick - 1) as f64 * s.clock.tick_ms as f64 / 1000.0;
        self.args.lookahead
            && s.clock.mode == ClockMode::Lockstep
            && tick <= max_ticks
            && !faults.due_by(start_s)
            && !self.may_sense(tick, start_s, 0.0)
    }

    /// The last tick of the window that starts at `tick` (faults applied, sensed): `tick` itself
    /// under the per-tick barrier, in wall mode, or when the world cannot rule out an input
    /// before the next tick; else up to the next broadcast tick, at most
    /// [`LOCKSTEP_WINDOW_MAX_TICKS`] and `max_ticks`.
    pub(super) fn window_end(&self, tick: u64, max_ticks: u64, faults: &FaultSchedule) -> u64 {
        let s = &self.args.scenario;
        if !self.args.lookahead || s.clock.mode != ClockMode::Lockstep || self.may_hold_obstacles(tick) {
            return tick;
        }
        let tick_s = s.clock.tick_ms as f64 / 1000.0;
        let every = s.broadcast_every_ticks();
        let mut end = tick;
        // Tick `end + 1` joins the window when nothing its vehicles hear can come from a tick
        // inside it: no broadcast at `end`, no fault due at its start, nothing to sense then.
        while end < max_ticks && end + 1 - tick < LOCKSTEP_WINDOW_MAX_TICKS && !end.is_multiple_of(every) {
            let start_s = end as f64 * tick_s;
            let ahead_s = (end + 1 - tick) as f64 * tick_s;
            if faults.due_by(start_s) || self.may_sense(tick, start_s, ahead_s) {
                break;
            }
            end += 1;
        }
        end
    }

    /// Whether a live vehicle ended tick `tick` − 1 knowing an obstacle (or has not reported it).
    fn may_hold_obstacles(&self, tick: u64) -> bool {
        self.agents.iter().any(|a| {
            !a.lost
                && a.last_report
                    .is_none_or(|r| r.tick + 1 < tick || r.flags & STEP_HOLDS_OBSTACLES != 0)
        })
    }

    /// Whether a live vehicle, last seen at tick `tick` − 1, could have an obstacle in sensor
    /// range at `time_s`, `ahead_s` of flight later.
    fn may_sense(&self, tick: u64, time_s: f64, ahead_s: f64) -> bool {
        if self.obstacles.is_empty() {
            return false;
        }
        let v = &self.args.scenario.vehicles;
        let slack_m = SPEED_BOUND_FACTOR * (v.max_speed_mps + v.max_climb_mps) * ahead_s;
        self.agents.iter().zip(&self.last_sample).any(|(a, sample)| {
            !a.lost
                && sample
                    .filter(|x| x.tick + 1 == tick)
                    .is_none_or(|x| self.obstacles.may_sense(time_s, x.position_m, slack_m))
        })
    }

    /// After tick `tick` of a window that runs to `until`: lets the vehicles that asked the
    /// world for something at `tick` step on, now that the world has answered.
    pub(super) fn resume_askers(&self, tick: u64, until: u64, tick_s: f64) -> Result<(), TransportError> {
        let asked = self.agents.iter().any(|a| {
            !a.lost
                && a.last_report
                    .is_some_and(|r| r.tick == tick && r.flags & STEP_ASKED != 0)
        });
        if tick < until && asked {
            self.ports
                .tick(tick + 1, until, (tick + 1) as f64 * tick_s, ClockCommand::Step)?;
        }
        Ok(())
    }
}
