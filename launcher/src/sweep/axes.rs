//! The flags a sweep can vary, the values each accepts, and their canonical text.

use std::collections::BTreeSet;

use super::SweepError;

/// What values an axis accepts, and how they are written back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// A whole number of milliseconds, zero allowed.
    Milliseconds,
    /// A whole number of milliseconds greater than zero.
    PositiveMilliseconds,
    /// A probability in 0..=1.
    Probability,
    /// A mean burst length in messages: 0 (off) or at least 1.
    BurstLength,
    /// A distance greater than zero (m).
    PositiveMetres,
    /// A neighbour predictor name.
    Predictor,
}

/// A `swarm run` flag the sweep can vary.
#[derive(Debug, PartialEq, Eq)]
pub struct AxisSpec {
    /// The flag without its dashes, as `swarm run` and `swarm sweep` spell it.
    pub flag: &'static str,
    /// Its column in `sweep.csv`.
    pub column: &'static str,
    /// Prefix of its value in a run's key (`b40`).
    pub key_prefix: &'static str,
    /// Name in legends and tables.
    pub label: &'static str,
    /// Unit written after a value in legends ("" for none).
    pub unit: &'static str,
    /// Accepted values.
    pub kind: ValueKind,
}

/// The broadcast period: the x axis of every plot, always the first axis.
pub const BROADCAST: AxisSpec = AxisSpec {
    flag: "broadcast-ms",
    column: "broadcast_ms",
    key_prefix: "b",
    label: "broadcast",
    unit: " ms",
    kind: ValueKind::PositiveMilliseconds,
};

/// Every axis in grid order (the first varies slowest); the seed comes after them all.
pub const AXES: [AxisSpec; 7] = [
    BROADCAST,
    AxisSpec {
        flag: "latency-ms",
        column: "latency_ms",
        key_prefix: "l",
        label: "latency",
        unit: " ms",
        kind: ValueKind::Milliseconds,
    },
    AxisSpec {
        flag: "jitter-ms",
        column: "jitter_ms",
        key_prefix: "j",
        label: "jitter",
        unit: " ms",
        kind: ValueKind::Milliseconds,
    },
    AxisSpec {
        flag: "loss",
        column: "loss",
        key_prefix: "p",
        label: "loss",
        unit: "",
        kind: ValueKind::Probability,
    },
    AxisSpec {
        flag: "burst-length",
        column: "burst_length",
        key_prefix: "g",
        label: "burst",
        unit: "",
        kind: ValueKind::BurstLength,
    },
    AxisSpec {
        flag: "sensing-m",
        column: "sensing_m",
        key_prefix: "r",
        label: "range",
        unit: " m",
        kind: ValueKind::PositiveMetres,
    },
    AxisSpec {
        flag: "predict",
        column: "predict",
        key_prefix: "",
        label: "predict",
        unit: "",
        kind: ValueKind::Predictor,
    },
];

/// Names `--predict` accepts.
pub const PREDICTORS: [&str; 4] = ["cv", "kalman", "hold", "intent"];

/// One value of an axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisValue {
    /// Canonical text: passed to `swarm run` and used in keys (`40`, `0.1`, `kalman`).
    pub text: String,
    /// The number, for numeric axes.
    pub number: Option<f64>,
}

/// A flag and the values the sweep gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Which flag.
    pub spec: &'static AxisSpec,
    /// Its values, in the order given.
    pub values: Vec<AxisValue>,
}

/// A [`SweepError::BadValue`] for `flag`.
pub(super) fn bad(flag: &str, reason: String) -> SweepError {
    SweepError::BadValue {
        flag: flag.to_string(),
        reason,
    }
}

/// Parses the values of one axis: canonical text, range checks, no empty list, no duplicates.
pub fn parse_axis(spec: &'static AxisSpec, raw: &[String]) -> Result<Axis, SweepError> {
    if raw.is_empty() {
        return Err(bad(spec.flag, "needs at least one value".into()));
    }
    let mut seen = BTreeSet::new();
    let mut values = Vec::with_capacity(raw.len());
    for item in raw {
        let item = item.trim();
        if item.is_empty() {
            return Err(bad(spec.flag, "an empty value in the list".into()));
        }
        let value = parse_value(spec, item)?;
        if !seen.insert(value.text.clone()) {
            return Err(bad(spec.flag, format!("'{item}' is given twice")));
        }
        values.push(value);
    }
    Ok(Axis { spec, values })
}

fn parse_value(spec: &AxisSpec, item: &str) -> Result<AxisValue, SweepError> {
    let number = |v: f64| AxisValue {
        // Rust's shortest round-trip form: 30.0 → "30", 0.10 → "0.1".
        text: format!("{v}"),
        number: Some(v),
    };
    let float = || {
        item.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(spec.flag, format!("'{item}' is not a number")))
    };
    match spec.kind {
        ValueKind::Milliseconds | ValueKind::PositiveMilliseconds => {
            let ms: u32 = item.parse().map_err(|_| {
                bad(
                    spec.flag,
                    format!("'{item}' is not a whole number of milliseconds"),
                )
            })?;
            if spec.kind == ValueKind::PositiveMilliseconds && ms == 0 {
                return Err(bad(spec.flag, "0 ms: must be greater than zero".into()));
            }
            Ok(number(f64::from(ms)))
        }
        ValueKind::Probability => {
            let p = float()?;
            if !(0.0..=1.0).contains(&p) {
                return Err(bad(spec.flag, format!("{item}: must be between 0 and 1")));
            }
            Ok(number(p + 0.0))
        }
        ValueKind::BurstLength => {
            let l = float()?;
            if !(l == 0.0 || l >= 1.0) {
                return Err(bad(
                    spec.flag,
                    format!("{item}: must be 0 (off) or a mean burst of at least 1 message"),
                ));
            }
            Ok(number(l + 0.0))
        }
        ValueKind::PositiveMetres => {
            let m = float()?;
            if m <= 0.0 {
                return Err(bad(spec.flag, format!("{item}: must be greater than zero")));
            }
            Ok(number(m))
        }
        ValueKind::Predictor => {
            if PREDICTORS.contains(&item) {
                Ok(AxisValue {
                    text: item.to_string(),
                    number: None,
                })
            } else {
                Err(bad(
                    spec.flag,
                    format!("'{item}' is not one of {}", PREDICTORS.join(", ")),
                ))
            }
        }
    }
}
