//! Command-line overrides of a scenario's fields, shared by `swarm run` and `swarm world`.

use std::path::Path;

use clap::{Args, ValueEnum};
use config::Scenario;
use config::scenario::ClockMode;

/// The clock flag's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClockFlag {
    /// Deterministic: the world issues ticks, every live agent steps once per tick.
    Lockstep,
    /// Every agent paces itself on the monotonic clock.
    Wall,
}

/// Flags that replace scenario fields for one run.
#[derive(Debug, Clone, Default, Args)]
pub struct Overrides {
    /// Clock mode (default: the scenario's).
    #[arg(long, value_enum)]
    pub clock: Option<ClockFlag>,
    /// State broadcast period in ms, a multiple of the clock tick (default: the scenario's).
    #[arg(long, value_name = "MS")]
    pub broadcast_ms: Option<u32>,
    /// Sensing range in m (default: the scenario's).
    #[arg(long, value_name = "M")]
    pub sensing_m: Option<f64>,
    /// Seed of every random choice (default: the scenario's).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
}

impl Overrides {
    /// The flags as arguments again, to pass to a child process.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(c) = self.clock {
            args.push("--clock".into());
            args.push(match c {
                ClockFlag::Lockstep => "lockstep".into(),
                ClockFlag::Wall => "wall".into(),
            });
        }
        if let Some(b) = self.broadcast_ms {
            args.extend(["--broadcast-ms".into(), b.to_string()]);
        }
        if let Some(r) = self.sensing_m {
            args.extend(["--sensing-m".into(), r.to_string()]);
        }
        if let Some(s) = self.seed {
            args.extend(["--seed".into(), s.to_string()]);
        }
        args
    }
}

/// Loads `path`, applies `overrides` and validates the result.
pub fn effective_scenario(path: &Path, overrides: &Overrides) -> Result<Scenario, config::ScenarioError> {
    let mut s = config::load_scenario(path)?;
    if let Some(c) = overrides.clock {
        s.clock.mode = match c {
            ClockFlag::Lockstep => ClockMode::Lockstep,
            ClockFlag::Wall => ClockMode::Wall,
        };
    }
    if let Some(b) = overrides.broadcast_ms {
        s.radio.broadcast_period_ms = b;
    }
    if let Some(r) = overrides.sensing_m {
        s.radio.sensing_range_m = r;
    }
    if let Some(seed) = overrides.seed {
        s.seed = seed;
    }
    config::check_scenario(&s, path)?;
    Ok(s)
}
