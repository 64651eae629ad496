//! Checks of the map, its buildings and the unmapped obstacles: geometry inside the bounds,
//! names unique, every solid non-empty.

use std::collections::BTreeMap;

use super::{
    Check, MAX_MAP_HEIGHT_M, MAX_MAP_SIDE_M, MAX_MAP_VOLUME_M3, all_positive, fail, finite, non_negative,
    positive,
};
use crate::map::{Building, segments_cross, signed_area};
use crate::scenario::{BuildingSpec, MapSpec, ObstacleKind, ObstacleShape, ObstacleSpec, Scenario};

pub(super) fn check_obstacles(s: &Scenario) -> Check {
    use crate::obstacles::MAX_OBSTACLES;
    if s.obstacles.len() > MAX_OBSTACLES {
        return fail(
            "obstacles",
            format!("at most {MAX_OBSTACLES} obstacles, got {}", s.obstacles.len()),
        );
    }
    let mut names = BTreeMap::new();
    for (i, o) in s.obstacles.iter().enumerate() {
        let field = |f: &str| format!("obstacles[{i}].{f}");
        if o.name.trim().is_empty() {
            return fail(field("name"), "must not be empty");
        }
        if let Some(first) = names.insert(o.name.as_str(), i) {
            return fail(
                field("name"),
                format!("'{}' is already the name of obstacles[{first}]", o.name),
            );
        }
        check_obstacle(s, i, o)?;
    }
    Ok(())
}

/// Obstacle `i`'s shape, extent, appearance time and motion.
fn check_obstacle(s: &Scenario, i: usize, o: &ObstacleSpec) -> Check {
    let field = |f: &str| format!("obstacles[{i}].{f}");
    finite(&field("center_m"), &o.center_m)?;
    check_obstacle_shape(i, o)?;
    non_negative(&field("base_m"), o.base_m)?;
    positive(&field("height_m"), o.height_m)?;
    if o.height_m <= o.base_m {
        return fail(
            field("height_m"),
            format!("must exceed base_m ({} ≤ {})", o.height_m, o.base_m),
        );
    }
    non_negative(&field("appear_s"), o.appear_s)?;
    if o.appear_s >= s.mission.time_limit_s {
        return fail(
            field("appear_s"),
            format!(
                "{} s is not before the time limit {} s",
                o.appear_s, s.mission.time_limit_s
            ),
        );
    }
    let inside = |p: [f64; 2]| (0..2).all(|k| p[k] >= s.map.min_m[k] && p[k] <= s.map.max_m[k]);
    if !inside(o.center_m) {
        return fail(field("center_m"), "lies outside the map");
    }
    match o.kind {
        ObstacleKind::Moving => {
            if o.path_m.is_empty() {
                return fail(field("path_m"), "a moving obstacle needs at least one waypoint");
            }
            positive(&field("speed_mps"), o.speed_mps)?;
            for (k, p) in o.path_m.iter().enumerate() {
                finite(&format!("obstacles[{i}].path_m[{k}]"), p)?;
                if !inside(*p) {
                    return fail(format!("obstacles[{i}].path_m[{k}]"), "lies outside the map");
                }
            }
        }
        ObstacleKind::Static | ObstacleKind::Popup => {
            if !o.path_m.is_empty() {
                return fail(field("path_m"), "only a moving obstacle has a path");
            }
            if o.speed_mps != 0.0 {
                return fail(field("speed_mps"), "only a moving obstacle has a speed");
            }
        }
    }
    Ok(())
}

/// A box has a size, a cylinder a radius (a pop-up box may carry a radius too).
fn check_obstacle_shape(i: usize, o: &ObstacleSpec) -> Check {
    let field = |f: &str| format!("obstacles[{i}].{f}");
    match o.shape {
        ObstacleShape::Box => {
            let Some(size) = o.size_m else {
                return fail(field("size_m"), "a box needs size_m = [east-west, north-south]");
            };
            all_positive(&field("size_m"), &size)?;
            if o.radius_m.is_some() && o.kind != ObstacleKind::Popup {
                return fail(field("radius_m"), "a box has size_m, not radius_m");
            }
        }
        ObstacleShape::Cylinder => {
            let Some(r) = o.radius_m else {
                return fail(field("radius_m"), "a cylinder needs radius_m");
            };
            positive(&field("radius_m"), r)?;
            if o.size_m.is_some() {
                return fail(field("size_m"), "a cylinder has radius_m, not size_m");
            }
        }
    }
    Ok(())
}

pub(super) fn check_map(s: &Scenario) -> Check {
    let m = &s.map;
    finite("map.min_m", &m.min_m)?;
    finite("map.max_m", &m.max_m)?;
    for k in 0..3 {
        if m.max_m[k] <= m.min_m[k] {
            return fail(
                "map.max_m",
                format!(
                    "must exceed map.min_m on every axis (axis {k}: {} ≤ {})",
                    m.max_m[k], m.min_m[k]
                ),
            );
        }
    }
    if m.min_m[2] != 0.0 {
        return fail("map.min_m", "the volume must start at the ground: min_m[2] = 0");
    }
    for k in 0..3 {
        let limit = if k == 2 { MAX_MAP_HEIGHT_M } else { MAX_MAP_SIDE_M };
        let side = m.max_m[k] - m.min_m[k];
        if side > limit {
            return fail(
                "map.max_m",
                format!("the map is {side} m along axis {k}; at most {limit} m"),
            );
        }
    }
    let volume: f64 = (0..3).map(|k| m.max_m[k] - m.min_m[k]).product();
    if volume > MAX_MAP_VOLUME_M3 {
        return fail(
            "map.max_m",
            format!(
                "the map holds {volume:.3e} m³; at most {MAX_MAP_VOLUME_M3:.1e} m³ (the planner's 1 m lattice)"
            ),
        );
    }
    let mut names = BTreeMap::new();
    for (i, b) in m.buildings.iter().enumerate() {
        let field = |f: &str| format!("map.buildings[{i}].{f}");
        if b.name.trim().is_empty() {
            return fail(field("name"), "must not be empty");
        }
        if let Some(first) = names.insert(b.name.as_str(), i) {
            return fail(
                field("name"),
                format!("'{}' is already the name of map.buildings[{first}]", b.name),
            );
        }
        check_building(m, i, b)?;
    }
    Ok(())
}

/// Building `i`: a height under the map's top, one footprint form, inside the bounds.
fn check_building(m: &MapSpec, i: usize, b: &BuildingSpec) -> Check {
    let field = |f: &str| format!("map.buildings[{i}].{f}");
    positive(&field("height_m"), b.height_m)?;
    if b.height_m >= m.max_m[2] {
        return fail(
            field("height_m"),
            format!("{} m reaches the top of the map ({} m)", b.height_m, m.max_m[2]),
        );
    }
    match (&b.footprint_m, b.center_m, b.size_m) {
        (Some(poly), None, None) => check_polygon(&field("footprint_m"), poly)?,
        (None, Some(c), Some(size)) => {
            finite(&field("center_m"), &c)?;
            all_positive(&field("size_m"), &size)?;
        }
        (Some(_), _, _) => {
            return fail(
                field("footprint_m"),
                "give either footprint_m or center_m + size_m, not both",
            );
        }
        (None, None, _) => {
            return fail(
                field("center_m"),
                "missing: give footprint_m, or center_m with size_m",
            );
        }
        (None, Some(_), None) => {
            return fail(field("size_m"), "missing: a box needs size_m beside center_m");
        }
    }
    // Validated above, so the footprint form is known to be valid.
    let Some(building) = Building::from_spec(b) else {
        return fail(field("footprint_m"), "no valid footprint");
    };
    let inside = building
        .footprint_m
        .iter()
        .all(|v| v[0] >= m.min_m[0] && v[0] <= m.max_m[0] && v[1] >= m.min_m[1] && v[1] <= m.max_m[1]);
    if !inside {
        return fail(
            field("footprint_m"),
            format!("building '{}' reaches outside the map bounds", b.name),
        );
    }
    Ok(())
}

fn check_polygon(field: &str, poly: &[[f64; 2]]) -> Check {
    if poly.len() < 3 {
        return fail(
            field,
            format!("a footprint needs at least 3 vertices, got {}", poly.len()),
        );
    }
    for v in poly {
        finite(field, v)?;
    }
    let n = poly.len();
    for i in 0..n {
        for j in i + 1..n {
            if segments_cross(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n]) {
                return fail(
                    field,
                    format!("edges {i} and {j} cross: the footprint must be a simple polygon"),
                );
            }
        }
    }
    if signed_area(poly).abs() < 1e-6 {
        return fail(field, "the footprint has zero area");
    }
    Ok(())
}
