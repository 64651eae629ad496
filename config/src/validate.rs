//! Semantic checks of a parsed scenario: every number in range, every reference resolvable,
//! every place reachable. The first failure is reported with the field's dotted path.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use crate::load::FieldError;
use crate::map::{Building, Map, segments_cross, signed_area};
use crate::scenario::{AltitudeBand, Scenario};

type Check = Result<(), FieldError>;

fn fail(field: impl Into<String>, reason: impl Into<String>) -> Check {
    Err(FieldError {
        field: field.into(),
        reason: reason.into(),
    })
}

fn positive(field: &str, value: f64) -> Check {
    if !value.is_finite() {
        return fail(field, format!("must be a finite number, got {value}"));
    }
    if value <= 0.0 {
        return fail(field, format!("must be greater than zero, got {value}"));
    }
    Ok(())
}

fn non_negative(field: &str, value: f64) -> Check {
    if !value.is_finite() || value < 0.0 {
        return fail(field, format!("must be a finite number ≥ 0, got {value}"));
    }
    Ok(())
}

fn finite(field: &str, values: &[f64]) -> Check {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => fail(field, format!("must be finite numbers, got {v}")),
        None => Ok(()),
    }
}

fn all_positive(field: &str, values: &[f64]) -> Check {
    for (k, &v) in values.iter().enumerate() {
        positive(&format!("{field}[{k}]"), v)?;
    }
    Ok(())
}

fn nonzero_ms(field: &str, value: u32) -> Check {
    if value == 0 {
        fail(field, "must be greater than zero")
    } else {
        Ok(())
    }
}

/// Checks `s`; `Ok` means every process may rely on it without further checks.
pub fn check(s: &Scenario) -> Check {
    if s.name.trim().is_empty() {
        return fail("name", "must not be empty");
    }
    check_map(s)?;
    check_cells(s)?;
    check_vehicles(s)?;
    check_timing(s)?;
    check_replanner(s)?;
    check_sensing(s)?;
    check_safety(s)?;
    check_obstacles(s)?;
    let map = Map::from_spec(&s.map);
    check_start_positions(s, &map)?;
    check_teams(s, &map)
}

fn check_sensing(s: &Scenario) -> Check {
    let k = &s.sensing;
    positive("sensing.range_m", k.range_m)?;
    positive("sensing.field_of_regard_deg", k.field_of_regard_deg)?;
    if k.field_of_regard_deg > 360.0 {
        return fail(
            "sensing.field_of_regard_deg",
            format!("must be at most 360, got {}", k.field_of_regard_deg),
        );
    }
    non_negative("sensing.noise_m", k.noise_m)
}

fn check_obstacles(s: &Scenario) -> Check {
    use crate::obstacles::MAX_OBSTACLES;
    use crate::scenario::{ObstacleKind, ObstacleShape};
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
        finite(&field("center_m"), &o.center_m)?;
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
    }
    Ok(())
}

fn check_map(s: &Scenario) -> Check {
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

/// The largest map side (m): the map's spatial index and the planner's lattice grow with it.
pub const MAX_MAP_SIDE_M: f64 = 10_000.0;

/// The largest map height (m).
pub const MAX_MAP_HEIGHT_M: f64 = 1_000.0;

/// The largest map volume (m³): the global planner keeps one byte per cubic metre of its 1 m
/// lattice, and builds a lattice for every replan.
pub const MAX_MAP_VOLUME_M3: f64 = 5.0e8;

/// The most cells a grid may have along one side.
pub const MAX_CELLS_PER_SIDE: u32 = 1_000;

/// The most vehicles a scenario may have (one process each; the referee judges every pair).
pub const MAX_VEHICLES: u32 = 1_024;

fn check_cells(s: &Scenario) -> Check {
    let c = &s.cells;
    finite("cells.origin_m", &c.origin_m)?;
    positive("cells.size_m", c.size_m)?;
    if c.columns == 0 {
        return fail("cells.columns", "must be at least 1");
    }
    if c.rows == 0 {
        return fail("cells.rows", "must be at least 1");
    }
    for (field, n) in [("cells.columns", c.columns), ("cells.rows", c.rows)] {
        if n > MAX_CELLS_PER_SIDE {
            return fail(field, format!("at most {MAX_CELLS_PER_SIDE}, got {n}"));
        }
    }
    let (lo, hi) = c.extent_m();
    if lo[0] < s.map.min_m[0] || lo[1] < s.map.min_m[1] || hi[0] > s.map.max_m[0] || hi[1] > s.map.max_m[1] {
        return fail(
            "cells",
            format!("the grid [{:?} .. {:?}] reaches outside the map bounds", lo, hi),
        );
    }
    Ok(())
}

fn check_vehicles(s: &Scenario) -> Check {
    let v = &s.vehicles;
    if v.count == 0 {
        return fail("vehicles.count", "must be at least 1");
    }
    if v.count > MAX_VEHICLES {
        return fail(
            "vehicles.count",
            format!("at most {MAX_VEHICLES} vehicles, got {}", v.count),
        );
    }
    positive("vehicles.radius_m", v.radius_m)?;
    positive("vehicles.cruise_speed_mps", v.cruise_speed_mps)?;
    positive("vehicles.max_speed_mps", v.max_speed_mps)?;
    positive("vehicles.max_climb_mps", v.max_climb_mps)?;
    positive("vehicles.max_accel_mps2", v.max_accel_mps2)?;
    if v.cruise_speed_mps > v.max_speed_mps {
        return fail(
            "vehicles.cruise_speed_mps",
            format!(
                "{} m/s exceeds max_speed_mps {} m/s",
                v.cruise_speed_mps, v.max_speed_mps
            ),
        );
    }
    let f = &v.formation;
    finite("vehicles.formation.center_m", &f.center_m)?;
    finite("vehicles.formation.heading_deg", &[f.heading_deg])?;
    non_negative("vehicles.formation.speed_mps", f.speed_mps)?;
    if f.speed_mps > v.max_speed_mps {
        return fail(
            "vehicles.formation.speed_mps",
            format!(
                "{} m/s exceeds max_speed_mps {} m/s",
                f.speed_mps, v.max_speed_mps
            ),
        );
    }
    if f.columns == 0 || f.rows == 0 {
        return fail("vehicles.formation", "columns and rows must be at least 1");
    }
    if let Some(starts) = &v.starts_m {
        if starts.len() != v.count as usize {
            return fail(
                "vehicles.starts_m",
                format!(
                    "{} starts for {} vehicles: give one per vehicle",
                    starts.len(),
                    v.count
                ),
            );
        }
        for (i, p) in starts.iter().enumerate() {
            finite(&format!("vehicles.starts_m[{i}]"), p)?;
            for (j, q) in starts.iter().enumerate().skip(i + 1) {
                let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                if d <= 2.0 * (v.radius_m + f.position_jitter_m) {
                    return fail(
                        "vehicles.starts_m",
                        format!("vehicles {i} and {j} start {d} m apart: their spheres (and jitter) overlap"),
                    );
                }
            }
        }
    } else if u64::from(f.columns) * u64::from(f.rows) < u64::from(v.count) {
        return fail(
            "vehicles.formation",
            format!("{}×{} places cannot hold {} vehicles", f.rows, f.columns, v.count),
        );
    }
    positive("vehicles.formation.spacing_m", f.spacing_m)?;
    non_negative("vehicles.formation.position_jitter_m", f.position_jitter_m)?;
    if 2.0 * f.position_jitter_m >= f.spacing_m - 2.0 * v.radius_m {
        return fail(
            "vehicles.formation.position_jitter_m",
            format!(
                "{} m lets two neighbours start touching (spacing {} m, diameter {} m): keep it under {} m",
                f.position_jitter_m,
                f.spacing_m,
                2.0 * v.radius_m,
                (f.spacing_m - 2.0 * v.radius_m) / 2.0
            ),
        );
    }
    non_negative("vehicles.formation.speed_jitter_mps", f.speed_jitter_mps)?;
    if f.speed_mps + f.speed_jitter_mps > v.max_speed_mps {
        return fail(
            "vehicles.formation.speed_jitter_mps",
            format!(
                "speed_mps {} + {} m/s exceeds max_speed_mps {} m/s",
                f.speed_mps, f.speed_jitter_mps, v.max_speed_mps
            ),
        );
    }
    if f.spacing_m <= 2.0 * v.radius_m {
        return fail(
            "vehicles.formation.spacing_m",
            format!(
                "{} m makes neighbours touch (vehicle diameter {} m)",
                f.spacing_m,
                2.0 * v.radius_m
            ),
        );
    }
    Ok(())
}

fn check_safety(s: &Scenario) -> Check {
    let f = &s.safety;
    non_negative("safety.margin_m", f.margin_m)?;
    non_negative("safety.lag_s", f.lag_s)?;
    positive("safety.rate_ps", f.rate_ps)?;
    positive("safety.braking_share", f.braking_share)?;
    if f.braking_share > 1.0 {
        return fail(
            "safety.braking_share",
            format!(
                "{} is more than the controller can deliver (at most 1)",
                f.braking_share
            ),
        );
    }
    Ok(())
}

fn check_timing(s: &Scenario) -> Check {
    nonzero_ms("clock.tick_ms", s.clock.tick_ms)?;
    let tick = s.clock.tick_ms;
    nonzero_ms("radio.broadcast_period_ms", s.radio.broadcast_period_ms)?;
    if !s.radio.broadcast_period_ms.is_multiple_of(tick) {
        return fail(
            "radio.broadcast_period_ms",
            format!(
                "{} ms is not a multiple of clock.tick_ms ({tick} ms)",
                s.radio.broadcast_period_ms
            ),
        );
    }
    if !s.radio.latency_ms.is_multiple_of(tick) {
        return fail(
            "radio.latency_ms",
            format!(
                "{} ms is not a multiple of clock.tick_ms ({tick} ms)",
                s.radio.latency_ms
            ),
        );
    }
    positive("radio.sensing_range_m", s.radio.sensing_range_m)?;
    if !s.radio.jitter_ms.is_multiple_of(tick) {
        return fail(
            "radio.jitter_ms",
            format!(
                "{} ms is not a multiple of clock.tick_ms ({tick} ms)",
                s.radio.jitter_ms
            ),
        );
    }
    let burst = s.radio.burst_length;
    if !burst.is_finite() || burst < 0.0 {
        return fail(
            "radio.burst_length",
            format!("must be a finite number ≥ 0, got {burst}"),
        );
    }
    if burst > 1.0 && !(s.radio.loss_probability > 0.0 && s.radio.loss_probability < 1.0) {
        return fail(
            "radio.burst_length",
            "burst losses need radio.loss_probability strictly between 0 and 1",
        );
    }
    // A Gilbert channel with bursts of mean length L reaches a loss rate of at most L/(L+1).
    if burst > 1.0 && s.radio.loss_probability > burst / (burst + 1.0) {
        return fail(
            "radio.loss_probability",
            format!(
                "{} cannot be reached with bursts of mean length {burst} (at most {:.3})",
                s.radio.loss_probability,
                burst / (burst + 1.0)
            ),
        );
    }
    let loss = s.radio.loss_probability;
    if !(0.0..=1.0).contains(&loss) {
        return fail(
            "radio.loss_probability",
            format!("must lie in [0, 1], got {loss}"),
        );
    }
    positive("mission.arrival_radius_m", s.mission.arrival_radius_m)?;
    positive("mission.time_limit_s", s.mission.time_limit_s)?;
    nonzero_ms("replanner.period_ms", s.replanner.period_ms)?;
    if !s.replanner.period_ms.is_multiple_of(tick) {
        return fail(
            "replanner.period_ms",
            format!(
                "{} ms is not a multiple of clock.tick_ms ({tick} ms)",
                s.replanner.period_ms
            ),
        );
    }
    Ok(())
}

fn check_replanner(s: &Scenario) -> Check {
    let r = &s.replanner;
    positive("replanner.dt_s", r.dt_s)?;
    if r.horizon == 0 {
        return fail("replanner.horizon", "must be at least 1 step");
    }
    all_positive("replanner.q_position", &r.q_position)?;
    all_positive("replanner.q_velocity", &r.q_velocity)?;
    all_positive("replanner.r_accel", &r.r_accel)?;
    positive("replanner.s_weight", r.s_weight)?;
    positive("replanner.terminal_weight", r.terminal_weight)?;
    all_positive("replanner.vehicle_g", &r.vehicle_g)?;
    positive("replanner.vehicle_epsilon", r.vehicle_epsilon)?;
    all_positive("replanner.wall_g", &r.wall_g)?;
    positive("replanner.wall_epsilon", r.wall_epsilon)?;
    positive("replanner.wall_influence_m", r.wall_influence_m)?;
    non_negative("replanner.contact_weight", r.contact_weight)?;
    non_negative("replanner.pass_right_bias_m", r.pass_right_bias_m)?;
    // Finite: the brief travels as JSON, which has no infinity (1e6 m or more is the paper's
    // quadratic, see `QUADRATIC_TRACKING_BEYOND_M`).
    if !r.tracking_linear_beyond_m.is_finite() || r.tracking_linear_beyond_m <= 0.0 {
        return fail(
            "replanner.tracking_linear_beyond_m",
            format!(
                "must be a finite number greater than zero (1e6 or more for the paper's quadratic), got {}",
                r.tracking_linear_beyond_m
            ),
        );
    }
    non_negative("replanner.contact_margin_m", r.contact_margin_m)?;
    if r.contact_margin_m > r.wall_influence_m {
        return fail(
            "replanner.contact_margin_m",
            format!(
                "{} m exceeds wall_influence_m ({} m): the contact penalty is the last metre of defence, not the wall term",
                r.contact_margin_m, r.wall_influence_m
            ),
        );
    }
    positive("replanner.sigma_min_m", r.sigma_min_m)?;
    let diameter = 2.0 * s.vehicles.radius_m;
    if r.sigma_min_m <= diameter {
        return fail(
            "replanner.sigma_min_m",
            format!(
                "{} m does not exceed the collision distance (2 × radius = {diameter} m)",
                r.sigma_min_m
            ),
        );
    }
    if r.max_iterations == 0 {
        return fail("replanner.max_iterations", "must be at least 1");
    }
    positive("replanner.time_budget_ms", r.time_budget_ms)
}

/// A point the vehicle sphere may occupy: inside the map and clear of every building.
/// A point as people write it: `(50.0, 70.0, 4.0)`.
fn show_point(p: [f64; 3]) -> String {
    format!("({:.1}, {:.1}, {:.1})", p[0], p[1], p[2])
}

fn check_free_point(field: &str, what: &str, p: [f64; 3], s: &Scenario, map: &Map) -> Check {
    finite(field, &p)?;
    let pv = Vector3::from(p);
    if !map.in_bounds(pv) {
        return fail(
            field,
            format!(
                "{what} {p:?} lies outside the map bounds {:?} .. {:?}",
                map.min_m, map.max_m
            ),
        );
    }
    let radius = s.vehicles.radius_m;
    if p[2] < radius {
        return fail(
            field,
            format!(
                "{what} {} is closer to the ground than the vehicle radius {radius} m",
                show_point(p)
            ),
        );
    }
    if let Some(c) = map.clearance(pv, radius + 1.0)
        && c.distance_m < radius
    {
        let name = &map.buildings[c.building].name;
        let how = if c.distance_m < 0.0 {
            "inside".to_string()
        } else {
            format!("{:.2} m from", c.distance_m)
        };
        return fail(
            field,
            format!(
                "{what} {} is {how} building '{name}' (vehicle radius {radius} m)",
                show_point(p)
            ),
        );
    }
    Ok(())
}

fn check_start_positions(s: &Scenario, map: &Map) -> Check {
    for id in 0..s.vehicles.count {
        let start = s.start_state(id);
        let field = if s.vehicles.starts_m.is_some() {
            "vehicles.starts_m"
        } else {
            "vehicles.formation"
        };
        check_free_point(
            field,
            &format!("the start of vehicle {id}"),
            start.position_m,
            s,
            map,
        )?;
    }
    Ok(())
}

fn check_teams(s: &Scenario, map: &Map) -> Check {
    if s.teams.is_empty() {
        return fail("teams", "at least one team is needed");
    }
    let mut team_of: BTreeMap<u32, usize> = BTreeMap::new();
    let mut cell_of: BTreeMap<u32, (usize, usize)> = BTreeMap::new();
    let mut names = BTreeMap::new();
    let tallest = map.tallest_roof_m();
    let radius = s.vehicles.radius_m;
    for (t, team) in s.teams.iter().enumerate() {
        let field = |f: &str| format!("teams[{t}].{f}");
        if team.name.trim().is_empty() {
            return fail(field("name"), "must not be empty");
        }
        if let Some(first) = names.insert(team.name.as_str(), t) {
            return fail(
                field("name"),
                format!("'{}' is already the name of teams[{first}]", team.name),
            );
        }
        finite(&field("altitude_min_m"), &[team.altitude_min_m])?;
        finite(&field("altitude_max_m"), &[team.altitude_max_m])?;
        if team.altitude_max_m <= team.altitude_min_m {
            return fail(
                field("altitude_max_m"),
                format!(
                    "{} m must exceed altitude_min_m {} m",
                    team.altitude_max_m, team.altitude_min_m
                ),
            );
        }
        if team.altitude_min_m < radius {
            return fail(
                field("altitude_min_m"),
                format!(
                    "{} m puts the vehicle into the ground (radius {radius} m)",
                    team.altitude_min_m
                ),
            );
        }
        if team.altitude_max_m > s.map.max_m[2] - radius {
            return fail(
                field("altitude_max_m"),
                format!(
                    "{} m reaches the top of the map ({} m)",
                    team.altitude_max_m, s.map.max_m[2]
                ),
            );
        }
        match team.band {
            AltitudeBand::AboveRoofs => {
                // Over the roofs means over every roof: a band below one would fly into it.
                let tallest_building = map
                    .buildings
                    .iter()
                    .max_by(|a, b| a.height_m.total_cmp(&b.height_m));
                if let Some(b) = tallest_building.filter(|b| team.altitude_min_m < b.height_m + radius) {
                    return fail(
                        field("altitude_min_m"),
                        format!(
                            "{} m of an above_roofs band does not clear the roof of '{}' ({} m) by the vehicle radius {radius} m",
                            team.altitude_min_m, b.name, b.height_m
                        ),
                    );
                }
            }
            AltitudeBand::BelowRoofLine => {
                if !map.buildings.is_empty() && team.altitude_min_m >= tallest {
                    return fail(
                        field("altitude_min_m"),
                        format!(
                            "{} m of a below_roof_line band lies above every roof (tallest {tallest} m)",
                            team.altitude_min_m
                        ),
                    );
                }
            }
        }
        if team.members.is_empty() {
            return fail(field("members"), "a team needs at least one member");
        }
        if team.members.len() != team.cells.len() {
            return fail(
                field("cells"),
                format!(
                    "{} cells for {} members: give one designated cell per member",
                    team.cells.len(),
                    team.members.len()
                ),
            );
        }
        for (k, &id) in team.members.iter().enumerate() {
            if id >= s.vehicles.count {
                return fail(
                    format!("teams[{t}].members[{k}]"),
                    format!(
                        "vehicle {id} does not exist (vehicles.count = {})",
                        s.vehicles.count
                    ),
                );
            }
            if let Some(other) = team_of.insert(id, t) {
                return fail(
                    format!("teams[{t}].members[{k}]"),
                    format!("vehicle {id} is already in team '{}'", s.teams[other].name),
                );
            }
        }
        for (k, &cell) in team.cells.iter().enumerate() {
            let cfield = format!("teams[{t}].cells[{k}]");
            if !s.cells.contains_cell(cell) {
                return fail(
                    cfield,
                    format!("cell {cell} does not exist (cells are 1..={})", s.cells.count()),
                );
            }
            if let Some((ot, ok)) = cell_of.insert(cell, (t, k)) {
                return fail(
                    cfield,
                    format!(
                        "cell {cell} is already designated to vehicle {} of team '{}'",
                        s.teams[ot].members[ok], s.teams[ot].name
                    ),
                );
            }
            let Some(point) = s.designated_point(team, cell) else {
                return fail(cfield, format!("cell {cell} has no centre"));
            };
            check_free_point(
                &cfield,
                &format!("the designated point of cell {cell}"),
                point,
                s,
                map,
            )?;
        }
        check_free_point(&field("split_m"), "the split point", team.split_m, s, map)?;
    }
    if let Some(id) = (0..s.vehicles.count).find(|id| !team_of.contains_key(id)) {
        return fail("teams", format!("vehicle {id} is in no team"));
    }
    Ok(())
}
