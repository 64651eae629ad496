//! Bring your own city: a scenario from building footprints in a GeoJSON file.
//!
//! The footprints (Polygon and MultiPolygon features, in WGS 84 degrees as GeoJSON has them)
//! are projected onto the local tangent plane at an origin, simplified, repaired and cut free
//! of holes ([`footprint`]); heights come from `height`, else `building:levels` × a storey
//! height, else a default ([`height`]); the scenario around them is [`layout`]'s. The file is
//! streamed one feature at a time ([`read`]), so memory is bounded by what is kept.

mod footprint;
mod height;
mod layout;
mod osm;
mod read;
mod written;

use std::path::Path;

use config::Scenario;
use config::scenario::BuildingSpec;
use geo::{BoundingRect, Coord, Rect};

pub use footprint::{Repairs, TangentPlane};
pub use height::HeightFrom;
pub use osm::OsmFormat;
use read::{RawBuilding, read_buildings};
pub use written::imported_toml;

/// The most vertices one feature may have before simplification.
pub const MAX_FEATURE_VERTICES: usize = 2_000_000;
/// The most building features an import keeps.
pub const MAX_BUILDINGS: usize = 20_000;

/// How to import: where the local frame's origin is, what to keep, how many vehicles fly.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// Origin of the local frame, latitude and longitude (degrees); the centre of the
    /// buildings when `None`.
    pub origin_deg: Option<[f64; 2]>,
    /// Keep only what lies within this many metres of the origin (east and north): a square.
    pub radius_m: Option<f64>,
    /// Vehicles of the scenario.
    pub agents: u32,
    /// The scenario's seed (it draws the cells).
    pub seed: u64,
    /// Height of one storey (m), for `building:levels`.
    pub storey_m: f64,
    /// Height of a building without a height or levels (m).
    pub default_height_m: f64,
    /// Vehicle radius (m): parts of a footprint thinner than it are grown to it.
    pub vehicle_radius_m: f64,
    /// Roofs above this height (m) are lowered to it; `None` keeps every height.
    pub max_height_m: Option<f64>,
    /// A line of attribution for the data, written at the top of the scenario.
    pub attribution: Option<String>,
    /// The scenario's name; "imported_" and the file's stem when `None`.
    pub name: Option<String>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            origin_deg: None,
            radius_m: None,
            agents: 16,
            seed: config::scenario_defaults::DEFAULT_SEED,
            storey_m: 3.0,
            default_height_m: 10.0,
            vehicle_radius_m: 1.0,
            max_height_m: None,
            attribution: None,
            name: None,
        }
    }
}

/// Why an import was refused; each says what and, for one feature, which.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// An option is out of its range.
    #[error("{0}")]
    Options(String),
    /// The file cannot be read.
    #[error("cannot read: {0}")]
    Read(String),
    /// The file is not JSON.
    #[error("not JSON: {0}")]
    NotJson(String),
    /// The file is JSON but not GeoJSON.
    #[error("not GeoJSON: {0}")]
    NotGeoJson(String),
    /// The file is not OpenStreetMap XML or PBF, or is cut off.
    #[error("not OpenStreetMap data: {0}")]
    NotOsm(String),
    /// One feature is malformed.
    #[error("{label}: {reason}")]
    Feature {
        /// "feature 17 (way/12345)".
        label: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Nothing to fly among.
    #[error("no buildings: {0}")]
    NoBuildings(String),
    /// More buildings than an import keeps.
    #[error(
        "more than {MAX_BUILDINGS} buildings (at {0}): keep a smaller area with --origin LAT,LON and --radius-m"
    )]
    TooManyBuildings(String),
    /// The area is more than a scenario may hold.
    #[error("{0}; keep a smaller area with --origin LAT,LON and --radius-m")]
    Area(String),
    /// No cells for the teams.
    #[error("{0}")]
    Layout(String),
    /// The global planner cannot plan the mission.
    #[error("the imported scenario cannot be planned: {0}")]
    Plan(String),
}

/// What an import did, for its report and the scenario's header.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportReport {
    /// Features in the file.
    pub features: usize,
    /// Features without polygons (points, lines, no geometry), skipped.
    pub not_polygons: usize,
    /// Building features outside the kept area, skipped.
    pub outside: usize,
    /// Building features kept.
    pub buildings: usize,
    /// Footprints written (a building with a courtyard becomes several).
    pub footprints: usize,
    /// Buildings by where their height came from: height, levels, default.
    pub heights: [usize; 3],
    /// Footprints whose roofs were lowered to `--max-height-m`.
    pub capped: usize,
    /// What the repairs did.
    pub repairs: Repairs,
    /// The origin used, latitude and longitude (degrees).
    pub origin_deg: [f64; 2],
    /// Largest difference between a plane distance from the origin and the geodesic one (m).
    pub projection_error_m: f64,
    /// Largest drop of the ground below the tangent plane over the buildings (m).
    pub plane_drop_m: f64,
    /// Lines for the user: unreadable heights, fallbacks.
    pub warnings: Vec<String>,
}

/// An imported scenario and what the import did.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The scenario (valid, planned).
    pub scenario: Scenario,
    /// What was done to get it.
    pub report: ImportReport,
}

/// Imports the GeoJSON file at `path`.
pub fn import_geojson(path: &Path, options: &ImportOptions) -> Result<Imported, ImportError> {
    import(
        path,
        options,
        "none a Polygon or MultiPolygon",
        |options, keep| {
            let file = std::fs::File::open(path).map_err(|e| ImportError::Read(e.to_string()))?;
            read_buildings(std::io::BufReader::with_capacity(1 << 16, file), options, keep)
        },
    )
}

/// Imports the OpenStreetMap file at `path`, `.osm` XML or `.osm.pbf` (told by its content).
pub fn import_osm(path: &Path, options: &ImportOptions) -> Result<Imported, ImportError> {
    let none_kept = "none a closed way or a multipolygon relation tagged building";
    import(path, options, none_kept, |options, keep| {
        osm::read_osm_buildings(path, options, keep)
    })
}

/// A reader of a file's buildings: hands each to the keeper, returns what it saw.
type ReadFile<'k> = &'k mut dyn FnMut(RawBuilding) -> Result<(), ImportError>;

/// Imports what `read` reads from `path`: the same cut, repair, layout and checks whatever
/// the file's format; `none_kept` says what no feature was when none is kept.
fn import(
    path: &Path,
    options: &ImportOptions,
    none_kept: &str,
    read: impl FnOnce(&ImportOptions, ReadFile) -> Result<read::ReadCounts, ImportError>,
) -> Result<Imported, ImportError> {
    check_options(options)?;
    let mut keeper = Keeper {
        plane: options.origin_deg.map(|[lat, lon]| TangentPlane::new(lat, lon)),
        area: options
            .radius_m
            .map(|r| Rect::new(Coord { x: -r, y: -r }, Coord { x: r, y: r })),
        kept: Vec::new(),
        outside: 0,
        errors: (0.0, 0.0),
    };
    let counts = read(options, &mut |raw| keeper.keep(raw))?;
    let Keeper {
        plane,
        area,
        mut kept,
        outside,
        mut errors,
    } = keeper;
    if kept.is_empty() {
        return Err(nothing_kept(&counts, outside, none_kept));
    }
    let origin_deg = options.origin_deg.unwrap_or_else(|| centre_deg(&kept));
    let plane = plane.unwrap_or_else(|| TangentPlane::new(origin_deg[0], origin_deg[1]));
    // Without a square to cut, the buildings were kept in degrees: onto the plane now.
    if area.is_none() {
        errors = project_all(&plane, &mut kept, errors);
    }
    let mut report = ImportReport {
        features: counts.features,
        not_polygons: counts.not_polygons,
        outside,
        buildings: 0,
        footprints: 0,
        heights: [0; 3],
        capped: 0,
        repairs: Repairs::default(),
        origin_deg,
        projection_error_m: errors.0,
        plane_drop_m: errors.1,
        warnings: counts.warnings,
    };
    let buildings = footprints_of(kept, area.as_ref(), options, &mut report);
    if buildings.is_empty() {
        return Err(ImportError::NoBuildings(format!(
            "none of the {} building features has any area left",
            report.buildings
        )));
    }
    let name = options.name.clone().unwrap_or_else(|| default_name(path));
    let (scenario, warnings) = layout::scenario_around(name, buildings, options.agents, options.seed)?;
    report.warnings.extend(warnings);
    config::check_scenario(&scenario, Path::new("the imported scenario")).map_err(refused)?;
    let map = config::Map::from_spec(&scenario.map);
    crate::planner::plan_scenario(&scenario, &map).map_err(|e| ImportError::Plan(e.to_string()))?;
    Ok(Imported { scenario, report })
}

/// The refusal when no building was kept: what the features were, and the first skipped.
fn nothing_kept(counts: &read::ReadCounts, outside: usize, none_kept: &str) -> ImportError {
    let within = if outside > 0 {
        format!(" within the area ({outside} outside it)")
    } else {
        String::new()
    };
    let skipped = match &counts.first_skipped {
        Some(first) => format!("; {} skipped, the first {first}", counts.not_polygons),
        None => String::new(),
    };
    ImportError::NoBuildings(format!(
        "{} features, {none_kept}{within}{skipped}",
        counts.features
    ))
}

/// "imported_" and the file's stem: `city.osm.pbf` is `city`, as `city.geojson` is.
fn default_name(path: &Path) -> String {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("imported");
    let stem = stem.strip_suffix(".osm").unwrap_or(stem);
    format!(
        "imported_{}",
        stem.replace(|c: char| !c.is_ascii_alphanumeric(), "_")
    )
}

/// What the reading keeps: every building (in degrees, the origin not yet known), or with a
/// square to cut, those touching it (already on the plane, so a large file costs only what
/// lies in the square).
struct Keeper {
    plane: Option<TangentPlane>,
    area: Option<Rect<f64>>,
    kept: Vec<RawBuilding>,
    outside: usize,
    /// Largest projection error and plane drop so far (m).
    errors: (f64, f64),
}

impl Keeper {
    fn keep(&mut self, mut raw: RawBuilding) -> Result<(), ImportError> {
        if let (Some(plane), Some(area)) = (&self.plane, &self.area) {
            let (error, drop) = projection_error(plane, &raw.polygons);
            raw.polygons = raw
                .polygons
                .iter()
                .map(|p| footprint::project(plane, p))
                .collect();
            let touches = raw.polygons.iter().any(|p| {
                p.bounding_rect().is_some_and(|b| {
                    b.min().x <= area.max().x
                        && b.max().x >= area.min().x
                        && b.min().y <= area.max().y
                        && b.max().y >= area.min().y
                })
            });
            if !touches {
                self.outside += 1;
                return Ok(());
            }
            self.errors = (self.errors.0.max(error), self.errors.1.max(drop));
        }
        self.kept.push(raw);
        if self.kept.len() > MAX_BUILDINGS {
            return Err(ImportError::TooManyBuildings(
                self.kept[MAX_BUILDINGS].label.clone(),
            ));
        }
        Ok(())
    }
}

/// The validator's word on an imported scenario: a map too large is the area's fault.
pub(crate) fn refused(e: config::ScenarioError) -> ImportError {
    let text = e.to_string().replace(" (with the command-line overrides)", "");
    if text.contains("map.max_m") {
        ImportError::Area(text)
    } else {
        ImportError::Layout(format!("refused by the validator: {text}"))
    }
}

fn check_options(o: &ImportOptions) -> Result<(), ImportError> {
    let bad = |s: String| Err(ImportError::Options(s));
    if let Some([lat, lon]) = o.origin_deg
        && !(lat.is_finite() && lon.is_finite() && lat.abs() <= 85.0 && lon.abs() <= 180.0)
    {
        return bad(format!(
            "--origin {lat},{lon}: a latitude within ±85° and a longitude within ±180°"
        ));
    }
    if let Some(r) = o.radius_m {
        if !((10.0..=5_000.0).contains(&r)) {
            return bad(format!("--radius-m {r}: must be 10 to 5000 m"));
        }
        if o.origin_deg.is_none() {
            return bad("--radius-m needs --origin LAT,LON: the square is cut around it".into());
        }
    }
    if o.agents == 0 || o.agents > config::MAX_VEHICLES {
        return bad(format!(
            "--agents {}: must be 1 to {}",
            o.agents,
            config::MAX_VEHICLES
        ));
    }
    if let Some(h) = o.max_height_m
        && !((3.0..=900.0).contains(&h))
    {
        return bad(format!("--max-height-m {h}: must be 3 to 900 m"));
    }
    for (flag, v) in [
        ("--storey-m", o.storey_m),
        ("--default-height-m", o.default_height_m),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= 100.0) {
            return bad(format!("{flag} {v}: must be more than 0 and at most 100 m"));
        }
    }
    Ok(())
}

/// Projects every building onto `plane`; returns the largest projection error and plane drop,
/// `errors` included.
fn project_all(plane: &TangentPlane, kept: &mut [RawBuilding], mut errors: (f64, f64)) -> (f64, f64) {
    for raw in kept {
        let (error, drop) = projection_error(plane, &raw.polygons);
        errors = (errors.0.max(error), errors.1.max(drop));
        raw.polygons = raw
            .polygons
            .iter()
            .map(|p| footprint::project(plane, p))
            .collect();
    }
    errors
}

/// The centre of the kept buildings' longitudes and latitudes.
fn centre_deg(kept: &[RawBuilding]) -> [f64; 2] {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for b in kept
        .iter()
        .flat_map(|k| k.polygons.iter().filter_map(|p| p.bounding_rect()))
    {
        lo = [lo[0].min(b.min().y), lo[1].min(b.min().x)];
        hi = [hi[0].max(b.max().y), hi[1].max(b.max().x)];
    }
    [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0]
}

/// The projection's largest distance error and plane drop over `polygons` in degrees, at the
/// corners of their extents (the points farthest from the origin).
fn projection_error(plane: &TangentPlane, polygons: &[geo::Polygon<f64>]) -> (f64, f64) {
    let mut error: f64 = 0.0;
    let mut drop: f64 = 0.0;
    for b in polygons.iter().filter_map(|p| p.bounding_rect()) {
        let (lo, hi) = (b.min(), b.max());
        for (x, y) in [(lo.x, lo.y), (hi.x, hi.y), (lo.x, hi.y), (hi.x, lo.y)] {
            error = error.max(plane.distance_error_m(x, y));
            drop = drop.max(-plane.enu(x, y)[2]);
        }
    }
    (error, drop)
}

/// Every kept building's footprints (its polygons on the plane), named uniquely, with the
/// report's counts.
fn footprints_of(
    kept: Vec<RawBuilding>,
    area: Option<&Rect<f64>>,
    options: &ImportOptions,
    report: &mut ImportReport,
) -> Vec<BuildingSpec> {
    let mut names = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    for k in kept {
        report.buildings += 1;
        report.heights[match k.height_from {
            HeightFrom::Height => 0,
            HeightFrom::Levels => 1,
            HeightFrom::Default => 2,
        }] += 1;
        let mut rings = Vec::new();
        for p in &k.polygons {
            let (r, repairs) = footprint::footprints(p, area, options.vehicle_radius_m);
            report.repairs += repairs;
            rings.extend(r);
        }
        let pieces = rings.len();
        for (i, ring) in rings.into_iter().enumerate() {
            let mut name = if pieces > 1 {
                format!("{} #{}", k.name, i + 1)
            } else {
                k.name.clone()
            };
            while !names.insert(name.clone()) {
                name.push('\'');
            }
            let mut height_m = (k.height_m * 100.0).round() / 100.0;
            if let Some(cap) = options.max_height_m.filter(|&cap| height_m > cap) {
                height_m = cap;
                report.capped += 1;
            }
            out.push(BuildingSpec {
                name,
                height_m,
                footprint_m: Some(ring),
                center_m: None,
                size_m: None,
            });
        }
    }
    report.footprints = out.len();
    out
}

#[cfg(test)]
mod tests;
