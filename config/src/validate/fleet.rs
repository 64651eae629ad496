//! Checks of the vehicles, their start states and the teams: every start and designated point
//! free, every vehicle in exactly one team, every cell designated once.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::{Check, MAX_VEHICLES, fail, finite, non_negative, positive};
use crate::map::Map;
use crate::scenario::{AltitudeBand, Scenario, TeamSpec, VehicleSpec};

pub(super) fn check_vehicles(s: &Scenario) -> Check {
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
    check_starts(v)?;
    check_spacing(v)
}

/// Explicit starts, one per vehicle and apart, or a formation with a place for each.
fn check_starts(v: &VehicleSpec) -> Check {
    let f = &v.formation;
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
    Ok(())
}

/// Formation spacing and jitter that keep neighbours from starting in contact.
fn check_spacing(v: &VehicleSpec) -> Check {
    let f = &v.formation;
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

/// A point as people write it: `(50.0, 70.0, 4.0)`.
fn show_point(p: [f64; 3]) -> String {
    format!("({:.1}, {:.1}, {:.1})", p[0], p[1], p[2])
}

/// A point the vehicle sphere may occupy: inside the map and clear of every building.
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

pub(super) fn check_start_positions(s: &Scenario, map: &Map) -> Check {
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

pub(super) fn check_teams(s: &Scenario, map: &Map) -> Check {
    if s.teams.is_empty() {
        return fail("teams", "at least one team is needed");
    }
    let mut team_of: BTreeMap<u32, usize> = BTreeMap::new();
    let mut cell_of: BTreeMap<u32, (usize, usize)> = BTreeMap::new();
    let mut names = BTreeMap::new();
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
        check_team_band(s, map, t, team)?;
        check_team_members(s, t, team, &mut team_of)?;
        check_team_cells(s, map, t, team, &mut cell_of)?;
        check_free_point(&field("split_m"), "the split point", team.split_m, s, map)?;
    }
    if let Some(id) = (0..s.vehicles.count).find(|id| !team_of.contains_key(id)) {
        return fail("teams", format!("vehicle {id} is in no team"));
    }
    Ok(())
}

/// Team `t`'s altitude band: inside the map, clear of the ground, and above or below the roofs
/// as its kind says.
fn check_team_band(s: &Scenario, map: &Map, t: usize, team: &TeamSpec) -> Check {
    let field = |f: &str| format!("teams[{t}].{f}");
    let tallest = map.tallest_roof_m();
    let radius = s.vehicles.radius_m;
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
            // Over the roofs means over the roof line; the towers above it (at most a tenth of
            // the built area) stand in the band like walls, and the planner goes around them.
            let roof_line_m = map.roof_line_m();
            if !map.buildings.is_empty() && team.altitude_min_m < roof_line_m + radius {
                return fail(
                    field("altitude_min_m"),
                    format!(
                        "{} m of an above_roofs band does not clear the roof line ({roof_line_m} m, the roofs of all but the towers) by the vehicle radius {radius} m",
                        team.altitude_min_m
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
    Ok(())
}

/// Team `t`'s members: existing vehicles, each in no other team, one cell each.
fn check_team_members(s: &Scenario, t: usize, team: &TeamSpec, team_of: &mut BTreeMap<u32, usize>) -> Check {
    let field = |f: &str| format!("teams[{t}].{f}");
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
    Ok(())
}

/// Team `t`'s designated cells: existing, designated once, with a free designated point.
fn check_team_cells(
    s: &Scenario,
    map: &Map,
    t: usize,
    team: &TeamSpec,
    cell_of: &mut BTreeMap<u32, (usize, usize)>,
) -> Check {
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
    Ok(())
}
