//! `swarm scenario show`: the scenario as readable tables.

use std::fmt::Write as _;

use config::Scenario;
use config::map::Map;
use config::scenario::AltitudeBand;

/// The scenario's buildings, cells, teams and vehicles as plain-text tables.
pub fn scenario_tables(s: &Scenario) -> String {
    let map = Map::from_spec(&s.map);
    let mut out = String::new();
    overview(&mut out, s);
    buildings(&mut out, &map);
    cells(&mut out, s);
    teams(&mut out, s);
    vehicles(&mut out, s);
    out
}

/// The map's extent, radio, replanner, clock and mission in a few lines.
fn overview(out: &mut String, s: &Scenario) {
    let _ = writeln!(out, "Scenario '{}' (seed {})", s.name, s.seed);
    let _ = writeln!(
        out,
        "  map        x {:.0} .. {:.0} m, y {:.0} .. {:.0} m, z {:.0} .. {:.0} m",
        s.map.min_m[0], s.map.max_m[0], s.map.min_m[1], s.map.max_m[1], s.map.min_m[2], s.map.max_m[2]
    );
    let _ = writeln!(
        out,
        "  radio      every {} ms, range {:.0} m, latency {} ms, loss {:.3}",
        s.radio.broadcast_period_ms, s.radio.sensing_range_m, s.radio.latency_ms, s.radio.loss_probability
    );
    let r = &s.replanner;
    let _ = writeln!(
        out,
        "  replanner  {:?}, dt {} s, N {}, every {} ms, σ_min {} m, gate {:?}",
        r.solver, r.dt_s, r.horizon, r.period_ms, r.sigma_min_m, r.gate
    );
    let _ = writeln!(
        out,
        "  clock      {:?}, tick {} ms; mission ends at {} s, arrival within {} m",
        s.clock.mode, s.clock.tick_ms, s.mission.time_limit_s, s.mission.arrival_radius_m
    );
}

/// One row per building: height, area, vertices, bounding box.
fn buildings(out: &mut String, map: &Map) {
    let _ = writeln!(out, "\nBuildings ({})", map.buildings.len());
    let _ = writeln!(
        out,
        "  {:<20} {:>8} {:>10} {:>9}  {:<27}",
        "name", "height_m", "area_m2", "vertices", "bounding box (m)"
    );
    for b in &map.buildings {
        let _ = writeln!(
            out,
            "  {:<20} {:>8.1} {:>10.0} {:>9}  x {:>6.1}..{:<6.1} y {:>6.1}..{:<6.1}",
            b.name,
            b.height_m,
            b.area_m2(),
            b.footprint_m.len(),
            b.bbox_min_m[0],
            b.bbox_max_m[0],
            b.bbox_min_m[1],
            b.bbox_max_m[1]
        );
    }
}

/// The cell grid's size, numbering and extent.
fn cells(out: &mut String, s: &Scenario) {
    let c = &s.cells;
    let (lo, hi) = c.extent_m();
    let _ = writeln!(
        out,
        "\nCells: {} × {} of {:.0} m, numbered 1..={} from the south-west corner, east then north; x {:.0}..{:.0} m, y {:.0}..{:.0} m",
        c.columns,
        c.rows,
        c.size_m,
        c.count(),
        lo[0],
        hi[0],
        lo[1],
        hi[1]
    );
}

/// One row per team: band, altitudes, members, split point and vehicle→cell pairs.
fn teams(out: &mut String, s: &Scenario) {
    let _ = writeln!(out, "\nTeams ({})", s.teams.len());
    let _ = writeln!(
        out,
        "  {:<6} {:<16} {:>12} {:>8}  {:<24} vehicle→cell (priority order)",
        "team", "band", "altitude_m", "members", "split_m"
    );
    for t in &s.teams {
        let band = match t.band {
            AltitudeBand::BelowRoofLine => "below_roof_line",
            AltitudeBand::AboveRoofs => "above_roofs",
        };
        let pairs: Vec<String> = t
            .members
            .iter()
            .zip(&t.cells)
            .map(|(m, c)| format!("{m}→{c}"))
            .collect();
        let _ = writeln!(
            out,
            "  {:<6} {:<16} {:>5.1}..{:<5.1} {:>8}  ({:>6.1}, {:>6.1}, {:>4.1})  {}",
            t.name,
            band,
            t.altitude_min_m,
            t.altitude_max_m,
            t.members.len(),
            t.split_m[0],
            t.split_m[1],
            t.split_m[2],
            pairs.join(" ")
        );
    }
}

/// One row per vehicle: team, start, cell and designated point.
fn vehicles(out: &mut String, s: &Scenario) {
    let v = &s.vehicles;
    let _ = writeln!(
        out,
        "\nVehicles ({}): radius {} m, cruise {} m/s, max {} m/s, climb {} m/s, accel {} m/s²",
        v.count, v.radius_m, v.cruise_speed_mps, v.max_speed_mps, v.max_climb_mps, v.max_accel_mps2
    );
    let _ = writeln!(
        out,
        "  {:>3} {:<5} {:<24} {:>5}  {:<24}",
        "id", "team", "start_m", "cell", "designated point (m)"
    );
    for id in 0..v.count {
        let start = s.start_state(id);
        let p = start.position_m;
        let (team, cell, point) = match s.team_of(id) {
            Some((t, k)) => {
                let team = &s.teams[t];
                let cell = team.cells[k];
                let point = s.designated_point(team, cell).map_or("-".into(), |q| {
                    format!("({:>6.1}, {:>6.1}, {:>4.1})", q[0], q[1], q[2])
                });
                (team.name.clone(), cell.to_string(), point)
            }
            None => ("-".into(), "-".into(), "-".into()),
        };
        let _ = writeln!(
            out,
            "  {:>3} {:<5} ({:>6.1}, {:>6.1}, {:>4.1})  {:>5}  {}",
            id, team, p[0], p[1], p[2], cell, point
        );
    }
}
