//! A building's roof height from its properties: `height` (OpenStreetMap's key, with a unit or
//! without), else `building:levels` × a storey height, else a stated default.

use geojson::{JsonObject, JsonValue};

use super::ImportOptions;

/// Where a building's height came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeightFrom {
    /// A height property.
    Height,
    /// A levels property times the storey height.
    Levels,
    /// Neither: the default height.
    Default,
}

/// Keys read as a height, in order.
pub(super) const HEIGHT_KEYS: [&str; 3] = ["height", "building:height", "render_height"];
/// Keys read as a number of storeys, in order.
pub(super) const LEVEL_KEYS: [&str; 3] = ["building:levels", "levels", "building_levels"];
/// Metres per foot.
const FOOT_M: f64 = 0.3048;

/// The height (m), its source, and a warning when a property was there but unreadable.
pub(super) fn feature_height(
    properties: Option<&JsonObject>,
    options: &ImportOptions,
) -> (f64, HeightFrom, Option<String>) {
    let mut warning = None;
    if let Some(p) = properties {
        for key in HEIGHT_KEYS {
            if let Some(value) = p.get(key).filter(|v| !v.is_null()) {
                match metres(value) {
                    Some(h) => return (h, HeightFrom::Height, None),
                    None => warning = Some(format!("{key} {value} is not a height in metres or feet")),
                }
            }
        }
        for key in LEVEL_KEYS {
            if let Some(value) = p.get(key).filter(|v| !v.is_null()) {
                match number(value).filter(|n| *n >= 1.0) {
                    Some(levels) => {
                        let said = warning.take().map(|w| format!("{w}; used {key} = {levels}"));
                        return (levels * options.storey_m, HeightFrom::Levels, said);
                    }
                    None => warning = Some(format!("{key} {value} is not a number of storeys")),
                }
            }
        }
    }
    let said = warning.map(|w| format!("{w}; used the default {} m", options.default_height_m));
    (options.default_height_m, HeightFrom::Default, said)
}

/// A positive finite height: a number (m) or a string such as "12", "12.5 m", "40 ft", "40'".
fn metres(value: &JsonValue) -> Option<f64> {
    let h = match value {
        JsonValue::Number(n) => n.as_f64()?,
        JsonValue::String(s) => {
            let s = s.trim().to_ascii_lowercase().replace(',', ".");
            let split = s
                .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+'))
                .unwrap_or(s.len());
            let (number, unit) = s.split_at(split);
            let n: f64 = number.trim().parse().ok()?;
            match unit.trim() {
                "" | "m" | "metre" | "metres" | "meter" | "meters" => n,
                "ft" | "feet" | "foot" | "'" => n * FOOT_M,
                _ => return None,
            }
        }
        _ => return None,
    };
    (h.is_finite() && h > 0.0).then_some(h)
}

/// A finite number, or a string holding one.
fn number(value: &JsonValue) -> Option<f64> {
    let n = match value {
        JsonValue::Number(n) => n.as_f64()?,
        JsonValue::String(s) => s.trim().parse().ok()?,
        _ => return None,
    };
    n.is_finite().then_some(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn height_of(properties: serde_json::Value) -> (f64, HeightFrom, Option<String>) {
        let options = ImportOptions::default();
        feature_height(properties.as_object(), &options)
    }

    #[test]
    fn heights_with_units_levels_and_defaults() {
        use serde_json::json;
        assert_eq!(height_of(json!({"height": 12.5})).0, 12.5);
        assert_eq!(height_of(json!({"height": "12 m"})).0, 12.0);
        assert_eq!(height_of(json!({"height": "7,5"})).0, 7.5);
        assert!((height_of(json!({"height": "40 ft"})).0 - 12.192).abs() < 1e-9);
        let levels = height_of(json!({"building:levels": "4"}));
        assert_eq!((levels.0, levels.1), (12.0, HeightFrom::Levels));
        let bad = height_of(json!({"height": "tall", "building:levels": 2}));
        assert_eq!((bad.0, bad.1), (6.0, HeightFrom::Levels));
        assert!(bad.2.is_some_and(|w| w.contains("tall")));
        let none = height_of(json!({"name": "shed"}));
        assert_eq!((none.0, none.1, none.2), (10.0, HeightFrom::Default, None));
        assert_eq!(height_of(json!({"height": -3})).1, HeightFrom::Default);
    }
}
