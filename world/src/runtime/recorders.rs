//! What the world writes as the run goes: `flight.csv` and `events.csv` always, `flight.mcap`
//! (and its live view) unless the run was started with `--no-mcap`.

use std::path::Path;

use config::wire::{PredictionSample, TelemetrySample};
use config::{Map, ReferencePath, Scenario};

use crate::events::Event;
use crate::recorder::recording::McapRecorder;
use crate::recorder::{FlightRecorder, RecorderError, RunSummary};

/// The run's recorders.
pub(super) struct Recorders {
    flight: FlightRecorder,
    /// `flight.mcap`, unless the run was started with `--no-mcap`.
    mcap: Option<McapRecorder>,
}

impl Recorders {
    /// Creates `flight.csv` and `events.csv` in `dir` and, with `mcap`, `flight.mcap` (served
    /// live on `live`) with the map and the first plans.
    pub(super) fn create(
        dir: &Path,
        mcap: bool,
        live: Option<&str>,
        s: &Scenario,
        map: &Map,
        plans: &[Option<ReferencePath>],
    ) -> Result<Recorders, RecorderError> {
        let flight = FlightRecorder::create(dir)?;
        let mcap = if mcap {
            Some(McapRecorder::create(dir, s, map, plans, live)?)
        } else {
            None
        };
        Ok(Recorders { flight, mcap })
    }

    /// Writes one tick: its samples, and in `flight.mcap` the scene (closest pair, unmapped
    /// obstacles' true solids).
    pub(super) fn record_tick<'n>(
        &mut self,
        tick: u64,
        time_s: f64,
        tick_samples: &[TelemetrySample],
        closest: Option<(f64, [u32; 2])>,
        obstacles: impl Iterator<Item = (u32, config::obstacles::Solid, &'n str)>,
    ) -> Result<(), RecorderError> {
        for sample in tick_samples {
            self.flight.record_sample(sample)?;
        }
        if let Some(m) = &mut self.mcap {
            m.record_tick(time_s, tick_samples, closest)?;
            m.record_obstacles(tick, time_s, obstacles)?;
        }
        Ok(())
    }

    /// Writes a vehicle's predicted path (MCAP only).
    pub(super) fn record_prediction(&mut self, p: &PredictionSample) -> Result<(), RecorderError> {
        match &mut self.mcap {
            Some(m) => m.record_prediction(p),
            None => Ok(()),
        }
    }

    /// Writes `events`, in order.
    pub(super) fn record_events(&mut self, events: &[Event]) -> Result<(), RecorderError> {
        for event in events {
            self.flight.record_event(event)?;
            if let Some(m) = &mut self.mcap {
                m.record_event(event)?;
            }
        }
        Ok(())
    }

    /// Writes `summary.json` and closes every file.
    pub(super) fn finish(mut self, summary: &RunSummary) -> Result<(), RecorderError> {
        self.flight.finish(summary)?;
        if let Some(m) = self.mcap.take() {
            m.finish(summary)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::{EventKind, EventLog};
    use crate::referee::{Referee, RefereeSettings};

    #[test]
    fn a_tick_and_its_events_land_in_the_csv_files_and_the_summary_ends_them() {
        let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../config/scenarios/fort_benning.toml");
        let s = config::load_scenario(&file).expect("scenario");
        let map = Map::from_spec(&s.map);
        let dir = std::env::temp_dir().join(format!("world-recorders-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut recorders = Recorders::create(&dir, false, None, &s, &map, &[]).expect("created");
        let sample = |id| TelemetrySample {
            id,
            tick: 1,
            ..TelemetrySample::default()
        };
        recorders
            .record_tick(1, 0.02, &[sample(0), sample(1)], None, std::iter::empty())
            .expect("tick");
        recorders
            .record_prediction(&PredictionSample::default())
            .expect("no MCAP: nothing to write, no error");
        let mut log = EventLog::new();
        log.note(0.02, EventKind::Kill, 1, None, "scheduled kill (SIGKILL)");
        recorders.record_events(log.unwritten()).expect("events");
        let referee = Referee::new(&s, &map, RefereeSettings::default());
        recorders
            .finish(&RunSummary::new(&s, &referee.summary(), 0))
            .expect("finished");
        let lines = |f: &str| std::fs::read_to_string(dir.join(f)).expect(f).lines().count();
        assert_eq!(lines("flight.csv"), 1 + 2, "a header and one row a sample");
        assert_eq!(lines("events.csv"), 1 + 1);
        assert!(dir.join("summary.json").is_file());
        assert!(!dir.join("flight.mcap").exists(), "no MCAP asked for");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
