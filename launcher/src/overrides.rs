//! Command-line overrides of a scenario's fields, shared by `swarm run` and `swarm world`.

use std::path::Path;

use clap::{Args, ValueEnum};
use config::Scenario;
use config::scenario::{ClockMode, NeighbourPrediction};

/// The clock flag's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClockFlag {
    /// Deterministic: the world issues ticks, every live agent steps once per tick.
    Lockstep,
    /// Every agent paces itself on the monotonic clock.
    Wall,
}

impl From<ClockFlag> for ClockMode {
    fn from(flag: ClockFlag) -> ClockMode {
        match flag {
            ClockFlag::Lockstep => ClockMode::Lockstep,
            ClockFlag::Wall => ClockMode::Wall,
        }
    }
}

/// The prediction flag's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PredictFlag {
    /// Constant velocity from the last report (paper Eq. 8).
    Cv,
    /// A constant-velocity Kalman filter on the reports.
    Kalman,
    /// The last reported position, held still.
    Hold,
    /// The neighbours' shared intent (their plans ahead), constant velocity beyond it.
    Intent,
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
    /// Radio latency in ms, a multiple of the clock tick (default: the scenario's).
    #[arg(long, value_name = "MS")]
    pub latency_ms: Option<u32>,
    /// Radio jitter in ms: extra delay drawn uniformly up to this (default: the scenario's).
    #[arg(long, value_name = "MS")]
    pub jitter_ms: Option<u32>,
    /// Probability that a broadcast is lost, 0..1 (default: the scenario's).
    #[arg(long, value_name = "P")]
    pub loss: Option<f64>,
    /// Mean length of a loss burst in messages (Gilbert–Elliott); 0 or 1: independent losses.
    #[arg(long, value_name = "L")]
    pub burst_length: Option<f64>,
    /// How agents predict their neighbours (default: the scenario's).
    #[arg(long, value_enum)]
    pub predict: Option<PredictFlag>,
    /// Seed of every random choice (default: the scenario's).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Whether vehicles share sensed obstacles with neighbours and the world: on, a
    /// cooperative map; off, every vehicle for itself (default: the scenario's `sensing.share`).
    #[arg(long, value_enum)]
    pub sharing: Option<OnOff>,
    /// Whether the safety filter acts (default: the scenario's `safety.enabled`; off only
    /// for ablations).
    #[arg(long, value_enum)]
    pub safety: Option<OnOff>,
    /// Coordination among neighbours: a vehicle paces its way to a corridor mouth so that it
    /// enters a headway after the neighbours due there before it (with any `--predict`); under
    /// `--predict intent` it also plans around the intents of those ranked before it only
    /// (default: the scenario's `replanner.corridor_order`).
    #[arg(long, value_enum)]
    pub corridor_order: Option<OnOff>,
    /// Each vehicle starts up to this far from its formation slot, drawn from the seed (m;
    /// default: the scenario's `vehicles.formation.position_jitter_m`).
    #[arg(long, value_name = "M")]
    pub start_jitter_m: Option<f64>,
    /// Each vehicle's start speed differs by up to ± this, drawn from the seed (m/s; default:
    /// the scenario's `vehicles.formation.speed_jitter_mps`).
    #[arg(long, value_name = "MPS")]
    pub speed_jitter_mps: Option<f64>,
}

/// The values of an on/off flag (`--sharing`, `--safety`, `--corridor-order`). The variants
/// carry no doc comment on purpose: clap would print it as each value's help, and one text
/// cannot describe three flags; each flag's own help says what on and off mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

impl Overrides {
    /// The flags as arguments again, to pass to a child process.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(c) = self.clock {
            args.push("--clock".into());
            args.push(ClockMode::from(c).name().into());
        }
        if let Some(b) = self.broadcast_ms {
            args.extend(["--broadcast-ms".into(), b.to_string()]);
        }
        if let Some(r) = self.sensing_m {
            args.extend(["--sensing-m".into(), r.to_string()]);
        }
        if let Some(v) = self.latency_ms {
            args.extend(["--latency-ms".into(), v.to_string()]);
        }
        if let Some(v) = self.jitter_ms {
            args.extend(["--jitter-ms".into(), v.to_string()]);
        }
        if let Some(v) = self.loss {
            args.extend(["--loss".into(), v.to_string()]);
        }
        if let Some(v) = self.burst_length {
            args.extend(["--burst-length".into(), v.to_string()]);
        }
        if let Some(p) = self.predict {
            let name = match p {
                PredictFlag::Cv => "cv",
                PredictFlag::Kalman => "kalman",
                PredictFlag::Hold => "hold",
                PredictFlag::Intent => "intent",
            };
            args.extend(["--predict".into(), name.into()]);
        }
        if let Some(s) = self.seed {
            args.extend(["--seed".into(), s.to_string()]);
        }
        let on_off = |f: OnOff| match f {
            OnOff::On => "on".to_string(),
            OnOff::Off => "off".to_string(),
        };
        if let Some(s) = self.sharing {
            args.extend(["--sharing".into(), on_off(s)]);
        }
        if let Some(s) = self.safety {
            args.extend(["--safety".into(), on_off(s)]);
        }
        if let Some(s) = self.corridor_order {
            args.extend(["--corridor-order".into(), on_off(s)]);
        }
        if let Some(v) = self.start_jitter_m {
            args.extend(["--start-jitter-m".into(), v.to_string()]);
        }
        if let Some(v) = self.speed_jitter_mps {
            args.extend(["--speed-jitter-mps".into(), v.to_string()]);
        }
        args
    }
}

/// Loads `path`, applies `overrides` and validates the result.
pub fn effective_scenario(path: &Path, overrides: &Overrides) -> Result<Scenario, config::ScenarioError> {
    let mut s = config::load_scenario(path)?;
    if let Some(c) = overrides.clock {
        s.clock.mode = c.into();
    }
    if let Some(b) = overrides.broadcast_ms {
        s.radio.broadcast_period_ms = b;
    }
    if let Some(r) = overrides.sensing_m {
        s.radio.sensing_range_m = r;
    }
    if let Some(v) = overrides.latency_ms {
        s.radio.latency_ms = v;
    }
    if let Some(v) = overrides.jitter_ms {
        s.radio.jitter_ms = v;
    }
    if let Some(v) = overrides.loss {
        s.radio.loss_probability = v;
    }
    if let Some(v) = overrides.burst_length {
        s.radio.burst_length = v;
    }
    if let Some(p) = overrides.predict {
        s.replanner.prediction = match p {
            PredictFlag::Cv => NeighbourPrediction::ConstantVelocity,
            PredictFlag::Kalman => NeighbourPrediction::Kalman,
            PredictFlag::Hold => NeighbourPrediction::HoldLast,
            PredictFlag::Intent => NeighbourPrediction::Intent,
        };
    }
    if let Some(seed) = overrides.seed {
        s.seed = seed;
    }
    if let Some(share) = overrides.sharing {
        s.sensing.share = share == OnOff::On;
    }
    if let Some(safety) = overrides.safety {
        s.safety.enabled = safety == OnOff::On;
    }
    if let Some(order) = overrides.corridor_order {
        s.replanner.corridor_order = order == OnOff::On;
    }
    if let Some(v) = overrides.start_jitter_m {
        s.vehicles.formation.position_jitter_m = v;
    }
    if let Some(v) = overrides.speed_jitter_mps {
        s.vehicles.formation.speed_jitter_mps = v;
    }
    config::check_scenario(&s, path)?;
    Ok(s)
}
