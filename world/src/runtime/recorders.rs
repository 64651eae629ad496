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
