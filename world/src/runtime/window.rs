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

use std::time::{Duration, Instant};

use config::Scenario;
use config::scenario::ClockMode;
use config::wire::{ClockCommand, LOCKSTEP_WINDOW_MAX_TICKS, STEP_ASKED, STEP_HOLDS_OBSTACLES};
use plumbing::transport::TransportError;

use super::faults::FaultSchedule;
use super::{World, WorldError};

/// How many times its speed limits (horizontal plus vertical) a vehicle is assumed never to
/// exceed when the world bounds where it can be before it hears from it: a generous bound, as
/// an obstacle sensed where the bound said none could be would make the window unsound.
const SPEED_BOUND_FACTOR: f64 = 3.0;

/// The lockstep clock: its tick, how long the mission may run, and what it has issued.
pub(super) struct Clock {
    /// Simulated time of one tick (s).
    pub(super) tick_s: f64,
    /// The tick at which the mission's time limit is reached.
    pub(super) max_ticks: u64,
    /// Windows of ticks issued so far.
    pub(super) windows: u64,
    /// Wall time from the world's start to every agent joined (s).
    pub(super) join_s: f64,
}

impl Clock {
    /// The clock of `s`, not started.
    pub(super) fn new(s: &Scenario) -> Clock {
        let tick_s = s.clock.tick_ms as f64 / 1000.0;
        Clock {
            tick_s,
            max_ticks: (s.mission.time_limit_s / tick_s).ceil() as u64,
            windows: 0,
            join_s: 0.0,
        }
    }

    /// Simulated time at the start of tick `tick` (s).
    pub(super) fn start_s(&self, tick: u64) -> f64 {
        (tick - 1) as f64 * self.tick_s
    }
}

impl World<'_> {
    /// Starts the window at `tick` (its faults applied): paces, senses, issues the ticks to
    /// the window's end, which it returns.
    pub(super) fn issue_window(
        &mut self,
        tick: u64,
        faults: &FaultSchedule,
        run_start: &Instant,
    ) -> Result<u64, WorldError> {
        let tick_s = self.clock.tick_s;
        let start_s = self.clock.start_s(tick);
        self.pace(run_start, start_s);
        // A vehicle that senses something at the window's first tick may share it, which its
        // neighbours hear at the next.
        let until = if self.sense(tick, start_s)? > 0 {
            tick
        } else {
            self.window_end(tick, faults)
        };
        self.clock.windows += 1;
        self.ports
            .tick(tick, until, tick as f64 * tick_s, ClockCommand::Step)?;
        Ok(until)
    }

    /// Whether the window at `tick` can be issued before the world has judged the tick before
    /// it: no fault falls due at its start (a fault reads the mission as judged), and its
    /// sensor would see nothing (a detection is an event, and events keep their order).
    pub(super) fn may_issue_early(&self, tick: u64, faults: &FaultSchedule) -> bool {
        let start_s = (tick - 1) as f64 * self.args.scenario.clock.tick_ms as f64 / 1000.0;
        self.args.lookahead
            && self.args.scenario.clock.mode == ClockMode::Lockstep
            && tick <= self.clock.max_ticks
            && !faults.due_by(start_s)
            && !self.may_sense(tick, start_s, 0.0)
    }

    /// The last tick of the window that starts at `tick` (faults applied, sensed): `tick` itself
    /// under the per-tick barrier, in wall mode, or when the world cannot rule out an input
    /// before the next tick; else up to the next broadcast tick, at most
    /// [`LOCKSTEP_WINDOW_MAX_TICKS`] and `max_ticks`.
    pub(super) fn window_end(&self, tick: u64, faults: &FaultSchedule) -> u64 {
        let s = &self.args.scenario;
        if !self.args.lookahead || s.clock.mode != ClockMode::Lockstep || self.may_hold_obstacles(tick) {
            return tick;
        }
        let (tick_s, max_ticks) = (self.clock.tick_s, self.clock.max_ticks);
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
        self.fleet.agents.iter().any(|a| {
            !a.lost
                && a.last_report
                    .is_none_or(|r| r.tick + 1 < tick || r.flags & STEP_HOLDS_OBSTACLES != 0)
        })
    }

    /// Whether a live vehicle, last seen at tick `tick` − 1, could have an obstacle in sensor
    /// range at `time_s`, `ahead_s` of flight later.
    fn may_sense(&self, tick: u64, time_s: f64, ahead_s: f64) -> bool {
        let tracker = &self.sensing.tracker;
        if tracker.is_empty() {
            return false;
        }
        let v = &self.args.scenario.vehicles;
        let slack_m = SPEED_BOUND_FACTOR * (v.max_speed_mps + v.max_climb_mps) * ahead_s;
        let fleet = &self.fleet;
        fleet.agents.iter().zip(&fleet.last_sample).any(|(a, sample)| {
            !a.lost
                && sample
                    .filter(|x| x.tick + 1 == tick)
                    .is_none_or(|x| tracker.may_sense(time_s, x.position_m, slack_m))
        })
    }

    /// After tick `tick` of a window that runs to `until`: lets the vehicles that asked the
    /// world for something at `tick` step on, now that the world has answered.
    pub(super) fn resume_askers(&self, tick: u64, until: u64) -> Result<(), TransportError> {
        let tick_s = self.clock.tick_s;
        let asked = self.fleet.agents.iter().any(|a| {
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

impl World<'_> {
    /// With `--speed X`, sleeps until `start_s` / X of wall time has passed since `run_start`.
    fn pace(&self, run_start: &Instant, start_s: f64) {
        if let Some(speed) = self.args.speed {
            let due = *run_start + Duration::from_secs_f64(start_s / speed);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clock_counts_ticks_from_one_and_stops_at_the_time_limit() {
        let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../config/scenarios/fort_benning.toml");
        let s = config::load_scenario(&file).expect("scenario");
        let clock = Clock::new(&s);
        assert_eq!(clock.start_s(1), 0.0);
        assert!((clock.start_s(3) - 2.0 * clock.tick_s).abs() < 1e-12);
        let limit_s = clock.max_ticks as f64 * clock.tick_s;
        assert!(limit_s >= s.mission.time_limit_s && limit_s < s.mission.time_limit_s + clock.tick_s);
    }
}
