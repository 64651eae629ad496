//! The referee of the run with its event log: the ground truth judged every tick (collisions,
//! conflicts, arrivals, the mob at corridor mouths), and every event of the run, the referee's
//! judgments and the world's actions, in the order they happened.

use config::wire::TelemetrySample;
use config::{Map, ReferencePath, Scenario};

use crate::events::{EventKind, EventLog};
use crate::mob::{MobEvent, MobMeter, MobSettings, log_mob_event};
use crate::referee::{Referee, RefereeSettings, RefereeSummary};

/// Judges the run and keeps its events.
pub(super) struct Judge {
    pub(super) referee: Referee,
    /// Every event of the run, in order.
    pub(super) events: EventLog,
    /// The mob at corridor mouths (docs/COORDINATION.md).
    pub(super) mob: MobMeter,
    /// The mob's events of the tick (a buffer reused every tick).
    mob_events: Vec<MobEvent>,
}

impl Judge {
    /// A judge of `s` on `map`, its mob meter following `plans` from the start.
    pub(super) fn new(s: &Scenario, map: &Map, plans: &[Option<ReferencePath>]) -> Judge {
        let n = s.vehicles.count as usize;
        let mut mob = MobMeter::new(n, MobSettings::default());
        for (id, reference) in plans.iter().enumerate() {
            if let Some(reference) = reference {
                mob.set_reference(id as u32, reference, 0.0, map);
            }
        }
        Judge {
            referee: Referee::new(s, map, RefereeSettings::default()),
            events: EventLog::new(),
            mob,
            mob_events: Vec::with_capacity(n),
        }
    }

    /// Judges one tick's telemetry against each other, the buildings and the unmapped
    /// obstacles' true solids, and logs what it found; the summary so far.
    pub(super) fn judge_tick<'n>(
        &mut self,
        time_s: f64,
        tick_samples: &[TelemetrySample],
        obstacles: impl Iterator<Item = (u32, config::obstacles::Solid, &'n str)>,
    ) -> RefereeSummary {
        self.referee.observe_tick(tick_samples);
        self.referee.observe_obstacles(obstacles);
        self.events.extend(self.referee.new_events());
        self.mob_events.clear();
        let mob_events = &mut self.mob_events;
        self.mob.observe_tick(tick_samples, |e| mob_events.push(e));
        for &e in &self.mob_events {
            log_mob_event(&mut self.events, self.mob.mouths(), time_s, e);
        }
        self.referee.summary()
    }

    /// Stops judging vehicle `id`, which is lost (`detail` says how it was found out).
    pub(super) fn lose(&mut self, id: u32, time_s: f64, detail: &str) {
        self.mob.mark_lost(id);
        if self.referee.mark_lost(id) {
            self.events.note(time_s, EventKind::Lost, id, None, detail);
        }
    }

    /// Judges vehicle `id` again, a replacement flying to `target_m`.
    pub(super) fn revive(&mut self, id: u32, target_m: [f64; 3], time_s: f64, detail: &str) {
        self.mob.revive(id);
        if self.referee.revive(id, target_m) {
            self.events.note(time_s, EventKind::Restart, id, None, detail);
        }
    }

    /// Follows vehicle `id`'s new reference from its start.
    pub(super) fn follow(&mut self, id: u32, reference: &ReferencePath, map: &Map) {
        self.mob.set_reference(id, reference, reference.start_time_s, map);
    }

    /// Whether vehicle `id` has arrived.
    pub(super) fn arrived(&self, id: u32) -> bool {
        self.referee.arrival_time_s(id).is_some()
    }

    /// The last judgments of the run, after its last tick.
    pub(super) fn conclude(&mut self) {
        self.events.extend(self.referee.new_events());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../config/scenarios/fort_benning.toml");
        config::load_scenario(&file).expect("scenario")
    }

    #[test]
    fn two_vehicles_too_close_are_a_conflict_event_and_a_lost_one_is_judged_no_more() {
        let s = scenario();
        let map = Map::from_spec(&s.map);
        let mut judge = Judge::new(&s, &map, &[]);
        let at = |id: u32, x: f64| TelemetrySample {
            id,
            tick: 1,
            time_s: 0.02,
            position_m: [x, -150.0, 20.0],
            ..TelemetrySample::default()
        };
        let summary = judge.judge_tick(0.02, &[at(0, 0.0), at(1, 3.0)], std::iter::empty());
        assert!(summary.min_separation_m < 3.1, "{summary:?}");
        let kinds: Vec<EventKind> = judge.events.events().iter().map(|e| e.kind).collect();
        assert!(kinds.contains(&EventKind::Conflict), "{kinds:?}");
        judge.lose(1, 0.04, "killed");
        judge.lose(1, 0.06, "killed again");
        let lost = judge
            .events
            .events()
            .iter()
            .filter(|e| e.kind == EventKind::Lost)
            .count();
        assert_eq!(lost, 1, "a vehicle is lost once");
        assert!(!judge.arrived(0));
    }
}
