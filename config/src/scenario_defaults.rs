//! The defaults of a scenario file (docs/SCENARIO.md): the values the project has tuned and
//! tested on Fort Benning (`config/scenarios/fort_benning.toml`), in one place. A file may
//! leave out `seed`, `[radio]`, `[replanner]`, `[clock]`, `[mission]`, `map.buildings` or any
//! field of those tables; unknown keys are still errors.

use crate::scenario::{
    ClockMode, ClockSpec, InputSetKind, MissionSpec, NeighbourPrediction, PenaltyGate, PlanConstraints,
    RadioSpec, ReplannerSpec, Scenario, SolverKind,
};

/// The contact weight every shipped scenario uses (docs/REPLANNER.md, "Contact penalty").
pub const DEFAULT_CONTACT_WEIGHT: f64 = 3.0e4;

/// The contact margin every shipped scenario uses (m).
pub const DEFAULT_CONTACT_MARGIN_M: f64 = 0.3;

/// The pass-right bias every shipped scenario uses (m).
pub const DEFAULT_PASS_RIGHT_BIAS_M: f64 = 1.0;

/// The tracking term's linear-beyond distance every shipped scenario uses (m).
pub const DEFAULT_TRACKING_LINEAR_BEYOND_M: f64 = 3.0;

/// The seed of a file that names none.
pub const DEFAULT_SEED: u64 = 1;

/// [`DEFAULT_SEED`], for serde.
pub fn default_seed() -> u64 {
    DEFAULT_SEED
}

impl Default for RadioSpec {
    /// The paper's radio: a state every 40 ms, heard within 30 m, ideal.
    fn default() -> RadioSpec {
        RadioSpec {
            broadcast_period_ms: 40,
            sensing_range_m: 30.0,
            latency_ms: 0,
            jitter_ms: 0,
            loss_probability: 0.0,
            burst_length: 0.0,
            cell_capacity: None,
        }
    }
}

impl Default for ReplannerSpec {
    /// Fort Benning's replanner (docs/REPLANNER.md).
    fn default() -> ReplannerSpec {
        ReplannerSpec {
            dt_s: 0.1,
            horizon: 30,
            period_ms: 100,
            q_position: [0.5, 0.5, 1.0],
            q_velocity: [0.2, 0.2, 0.2],
            r_accel: [0.5, 0.5, 0.5],
            s_weight: 100.0,
            terminal_weight: 5.0,
            vehicle_g: [0.0005, 0.0005, 0.001],
            vehicle_epsilon: 0.0001,
            wall_g: [0.0005, 0.0005, 0.0005],
            wall_epsilon: 0.0001,
            wall_influence_m: 2.5,
            contact_weight: DEFAULT_CONTACT_WEIGHT,
            contact_margin_m: DEFAULT_CONTACT_MARGIN_M,
            sigma_min_m: 4.0,
            gate: PenaltyGate::SigmaMin,
            prediction: NeighbourPrediction::ConstantVelocity,
            solver: SolverKind::GaussNewton,
            input_set: InputSetKind::default(),
            constraints: PlanConstraints::default(),
            pass_right_bias_m: DEFAULT_PASS_RIGHT_BIAS_M,
            pass_right_sight_mps: 0.0,
            tracking_linear_beyond_m: DEFAULT_TRACKING_LINEAR_BEYOND_M,
            catch_up_mps: None,
            corridor_order: false,
            resume_capped_solves: false,
            walls_from_step_start: false,
            max_iterations: 50,
            time_budget_ms: 5.0,
        }
    }
}

impl Default for ClockSpec {
    /// Lockstep (deterministic) at 50 Hz.
    fn default() -> ClockSpec {
        ClockSpec {
            mode: ClockMode::Lockstep,
            tick_ms: 20,
        }
    }
}

impl Default for MissionSpec {
    /// Arrival within 2 m; 150 s, about three times Fort Benning's straight-line flight.
    fn default() -> MissionSpec {
        MissionSpec {
            arrival_radius_m: 2.0,
            time_limit_s: 150.0,
        }
    }
}

/// The keys of `text` (a scenario file) that its effective `scenario` took from the defaults:
/// top-level keys and the fields of the tables above, dotted (`replanner`, `clock.tick_ms`).
pub fn defaulted_keys(text: &str, scenario: &Scenario) -> Vec<String> {
    let Ok(raw) = text.parse::<toml::Table>() else {
        return Vec::new();
    };
    let Ok(toml::Value::Table(effective)) = toml::Value::try_from(scenario) else {
        return Vec::new();
    };
    let mut keys = Vec::new();
    for (key, value) in &effective {
        match (raw.get(key), value) {
            (None, _) => keys.push(key.clone()),
            (Some(toml::Value::Table(given)), toml::Value::Table(full)) if key != "map" => {
                keys.extend(
                    full.keys()
                        .filter(|k| !given.contains_key(*k))
                        .map(|k| format!("{key}.{k}")),
                );
            }
            _ => {}
        }
    }
    if raw.get("map").and_then(|m| m.get("buildings")).is_none() {
        keys.push("map.buildings".into());
    }
    keys
}

/// Where a setting's value came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// Written in the file.
    File,
    /// Taken from the defaults.
    Default,
}

/// Every setting of `seed`, `[radio]`, `[replanner]`, `[clock]` and `[mission]` of the effective
/// `scenario` read from `text`: (dotted key, value as TOML, where it came from).
pub fn settings(text: &str, scenario: &Scenario) -> Vec<(String, String, Source)> {
    let defaulted = defaulted_keys(text, scenario);
    let from = |key: &str| {
        let table = key.split('.').next().unwrap_or(key);
        if defaulted.iter().any(|d| d == key || d == table) {
            Source::Default
        } else {
            Source::File
        }
    };
    let Ok(toml::Value::Table(effective)) = toml::Value::try_from(scenario) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for table in ["seed", "radio", "replanner", "clock", "mission"] {
        match effective.get(table) {
            Some(toml::Value::Table(fields)) => {
                for (k, v) in fields {
                    let key = format!("{table}.{k}");
                    out.push((key.clone(), v.to_string(), from(&key)));
                }
            }
            Some(v) => out.push((table.to_string(), v.to_string(), from(table))),
            None => {}
        }
    }
    out
}

/// Whether a switch is off: such a key is left out of a written scenario.
pub(crate) fn is_false(b: &bool) -> bool {
    !*b
}

/// Whether a weight is zero: such a key is left out of a written scenario.
pub(crate) fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    const SHIPPED: &str = include_str!("../scenarios/fort_benning.toml");

    /// Fort Benning without `seed`, `[radio]`, `[replanner]`, `[clock]` and `[mission]`.
    fn short() -> String {
        let mut out = String::new();
        let mut skipping = false;
        for line in SHIPPED.lines() {
            if line.starts_with('[') {
                let table = line.trim_start_matches('[').split(']').next().unwrap_or("");
                skipping = ["radio", "replanner", "clock", "mission"].contains(&table);
            }
            if !skipping && !line.starts_with("seed") {
                out.push_str(line);
                out.push('\n');
            }
        }
        out
    }

    #[test]
    fn the_defaults_are_the_shipped_scenarios_values() {
        let full = crate::load::parse_scenario(SHIPPED, Path::new("fort_benning.toml")).expect("shipped");
        let short = crate::load::parse_scenario(&short(), Path::new("short.toml")).expect("short file");
        assert_eq!(short, full, "left-out tables take Fort Benning's tuned values");
        let defaulted = defaulted_keys(&self::short(), &short);
        for key in ["seed", "radio", "replanner", "clock", "mission"] {
            assert!(defaulted.contains(&key.to_string()), "{key}: {defaulted:?}");
        }
        let shipped = defaulted_keys(SHIPPED, &full);
        assert!(
            !shipped.contains(&"replanner.horizon".to_string()),
            "written in the file"
        );
        assert!(
            shipped.contains(&"replanner.prediction".to_string()),
            "left out of the file"
        );
    }

    #[test]
    fn a_partial_table_takes_the_rest_and_unknown_keys_stay_errors() {
        let text = short() + "[clock]\nmode = \"wall\"\n";
        let s = crate::load::parse_scenario(&text, Path::new("partial.toml")).expect("partial");
        assert_eq!(s.clock.tick_ms, 20);
        let listed = settings(&text, &s);
        let source = |key: &str| listed.iter().find(|(k, _, _)| k == key).map(|e| e.2);
        assert_eq!(source("clock.mode"), Some(Source::File));
        assert_eq!(source("clock.tick_ms"), Some(Source::Default));
        assert_eq!(source("replanner.horizon"), Some(Source::Default));
        let bad = short() + "[clock]\nmode = \"wall\"\ntick = 20\n";
        let e = crate::load::parse_scenario(&bad, Path::new("bad.toml")).expect_err("unknown key");
        assert!(e.to_string().contains("tick"), "{e}");
    }
}
