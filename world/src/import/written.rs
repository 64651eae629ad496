//! The imported scenario as a file: a header saying what the import did, then the parts of the
//! scenario that are the import's own.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::{ImportOptions, Imported};

/// The parts of a scenario an imported file writes; the rest take their defaults.
#[derive(Serialize)]
struct ShortFile<'a> {
    name: &'a str,
    seed: u64,
    mission: &'a config::scenario::MissionSpec,
    cells: &'a config::scenario::CellGrid,
    vehicles: &'a config::scenario::VehicleSpec,
    teams: &'a [config::scenario::TeamSpec],
    map: &'a config::scenario::MapSpec,
}

/// The imported scenario as a commented scenario file.
pub fn imported_toml(
    imported: &Imported,
    source: &Path,
    options: &ImportOptions,
) -> Result<String, toml::ser::Error> {
    let s = &imported.scenario;
    let r = &imported.report;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# {}: imported by `swarm scenario import` from {}.",
        s.name,
        source.display()
    );
    if let Some(a) = &options.attribution {
        let _ = writeln!(out, "# Data: {a}");
    }
    let _ = writeln!(
        out,
        "# Features read {}: not polygons {}, outside the area {}; buildings kept: {}, as footprints: {}.",
        r.features, r.not_polygons, r.outside, r.buildings, r.footprints
    );
    let _ = writeln!(
        out,
        "# Heights: from height {}, from building:levels x {} m {}, default {} m {}, lowered to --max-height-m {}.",
        r.heights[0], options.storey_m, r.heights[1], options.default_height_m, r.heights[2], r.capped
    );
    let rp = &r.repairs;
    let _ = writeln!(
        out,
        "# Repairs: self-intersecting made valid {}, thin parts grown to {} m {}, without area dropped {}, courtyards kept open {}, cut at the area's edge {}.",
        rp.self_intersecting, options.vehicle_radius_m, rp.thickened, rp.dropped, rp.holes, rp.clipped
    );
    let _ = writeln!(
        out,
        "# Frame: east-north-up on the WGS 84 tangent plane at {:.7}, {:.7} (lat, lon); over these buildings the plane's",
        r.origin_deg[0], r.origin_deg[1]
    );
    let _ = writeln!(
        out,
        "# distances differ from geodesic ones by at most {:.3} m, and the ground falls at most {:.3} m below it.",
        r.projection_error_m, r.plane_drop_m
    );
    out.push_str(
        "# The vehicles start west of the buildings flying east; teams alternate below and above the roofs, their\n\
         # cells drawn from each team's region among the cells its band can reach. [radio], [replanner], [clock] and\n\
         # the rest take the project's defaults: `swarm scenario show` lists every value and its source.\n\n",
    );
    out.push_str(&toml::to_string(&ShortFile {
        name: &s.name,
        seed: s.seed,
        mission: &s.mission,
        cells: &s.cells,
        vehicles: &s.vehicles,
        teams: &s.teams,
        map: &s.map,
    })?);
    Ok(out)
}
