//! `swarm scenario`: check, show, plot and generate scenario files.

use std::path::PathBuf;

use clap::Subcommand;

use crate::outcome::{CliError, describe, load_scenario_file, write_file};

/// What `swarm scenario` does.
#[derive(Debug, Subcommand)]
pub enum ScenarioAction {
    /// Validate a scenario file: exit 0, or one line naming the file, field and reason and exit 2.
    Check {
        /// The scenario file (TOML).
        file: PathBuf,
    },
    /// Print the scenario as tables: buildings, cells, teams, vehicles.
    Show {
        /// The scenario file (TOML).
        file: PathBuf,
    },
    /// Draw the scenario's top view as SVG.
    Plot {
        /// The scenario file (TOML).
        file: PathBuf,
        /// Where to write the picture.
        #[arg(long, default_value = "map.svg")]
        out: PathBuf,
    },
    /// Write a generated urban-grid scenario of N vehicles at Fort Benning's vehicle density.
    Generate {
        /// Number of vehicles (1 to 1024, the scenario limit).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(config::MAX_VEHICLES)))]
        agents: u32,
        /// Seed of the town and the cell draw (also the scenario's seed).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Width of the streets between buildings, 8 to 20 m; the 40 m blocks keep their pitch,
        /// so a narrower street makes wider buildings.
        #[arg(long, value_name = "M", default_value_t = world::generate::DEFAULT_STREET_M)]
        street_m: f64,
        /// Cut a 5 m alley through about one building in three (north-south or east-west);
        /// every team below the roofs sends one member down an alley of its region.
        #[arg(long)]
        alleys: bool,
        /// Raise about one building in five (at least one) to a tower 30–60 m tall; the
        /// above-roofs bands and the map's ceiling rise over the tallest.
        #[arg(long)]
        towers: bool,
        /// Give the buildings seeded sizes and offsets within their blocks: about half the walls
        /// move inwards, up to a fifth of the building's side (streets only widen).
        #[arg(long)]
        irregular: bool,
        /// Put the split points of teams below the roofs between two streets, so each team
        /// turns into its street at the town's edge instead of flying straight down it.
        #[arg(long)]
        corner_entry: bool,
        /// Where to write the scenario file (TOML).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write a scenario around the building footprints of a GeoJSON or OpenStreetMap file
    /// (docs/SCENARIO.md).
    Import(ImportFlags),
}

/// `swarm scenario import`'s flags.
#[derive(Debug, clap::Args)]
pub struct ImportFlags {
    /// The GeoJSON file: Polygon and MultiPolygon features in longitude and latitude (WGS 84).
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present = "osm",
        conflicts_with = "osm"
    )]
    geojson: Option<PathBuf>,
    /// The OpenStreetMap file, `.osm` XML or `.osm.pbf`: closed ways and multipolygon relations
    /// tagged `building`.
    #[arg(long, value_name = "FILE")]
    osm: Option<PathBuf>,
    /// Origin of the local east-north frame; the centre of the buildings by default.
    #[arg(long, value_name = "LAT,LON", value_parser = parse_origin, allow_hyphen_values = true)]
    origin: Option<[f64; 2]>,
    /// Keep only the buildings within this many metres east and north of --origin (a square;
    /// footprints crossing its edge are cut there).
    #[arg(long, value_name = "M")]
    radius_m: Option<f64>,
    /// Number of vehicles.
    #[arg(long, default_value_t = 16)]
    agents: u32,
    /// The scenario's seed (it draws the cells).
    #[arg(long, default_value_t = config::scenario_defaults::DEFAULT_SEED)]
    seed: u64,
    /// Height of one storey, for buildings with building:levels and no height (m).
    #[arg(long, value_name = "M", default_value_t = 3.0)]
    storey_m: f64,
    /// Height of buildings with neither height nor building:levels (m).
    #[arg(long, value_name = "M", default_value_t = 10.0)]
    default_height_m: f64,
    /// Lower every roof above this height to it (m).
    #[arg(long, value_name = "M")]
    max_height_m: Option<f64>,
    /// A line crediting the data (its licence), written at the top of the scenario.
    #[arg(long, value_name = "TEXT")]
    attribution: Option<String>,
    /// The scenario's name (default: "imported_" and the file's stem).
    #[arg(long)]
    name: Option<String>,
    /// Where to write the scenario file (TOML).
    #[arg(long)]
    out: PathBuf,
}

/// "LAT,LON" in degrees.
fn parse_origin(text: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [lat, lon] => match (lat.parse::<f64>(), lon.parse::<f64>()) {
            (Ok(lat), Ok(lon)) => Ok([lat, lon]),
            _ => Err(format!("'{text}' is not two numbers LAT,LON in degrees")),
        },
        _ => Err(format!("'{text}' is not LAT,LON (two numbers, one comma)")),
    }
}

/// Runs one `swarm scenario` action.
pub fn run(action: ScenarioAction) -> Result<(), CliError> {
    match action {
        ScenarioAction::Check { file } => {
            let s = load_scenario_file(&file)?;
            println!("{}: ok — {}", file.display(), describe(&s));
            Ok(())
        }
        ScenarioAction::Show { file } => {
            let s = load_scenario_file(&file)?;
            print!("{}", crate::scenario_table::scenario_tables(&s));
            // The file was just read; a second read that fails only loses the sources.
            let text = std::fs::read_to_string(&file).unwrap_or_default();
            print!("{}", settings_table(&text, &s));
            Ok(())
        }
        ScenarioAction::Plot { file, out } => {
            let s = load_scenario_file(&file)?;
            let svg = report::map_plot::scenario_svg(&s);
            write_file(&out, svg.as_bytes())?;
            println!("wrote {}", out.display());
            Ok(())
        }
        ScenarioAction::Generate {
            agents,
            seed,
            street_m,
            alleys,
            towers,
            irregular,
            corner_entry,
            out,
        } => {
            use world::generate::{TownOptions, TownOptionsError, generate_scenario_with};
            let options = TownOptions {
                street_m,
                alleys,
                towers,
                irregular,
                corner_entry,
            };
            let s = generate_scenario_with(agents, seed, &options).map_err(|e| match e {
                TownOptionsError::StreetWidth(_) => CliError::bad_input(format!("--street-m: {e}")),
            })?;
            config::check_scenario(&s, &out).map_err(|e| CliError::bad_input(e.to_string()))?;
            let text = world::generate::scenario_toml(&s)
                .map_err(|e| CliError::bad_input(format!("{}: cannot serialise: {e}", out.display())))?;
            write_file(&out, text.as_bytes())?;
            println!("wrote {}: {}", out.display(), describe(&s));
            Ok(())
        }
        ScenarioAction::Import(flags) => import(&flags),
    }
}

/// Most warnings printed one per line; the rest are counted.
const SHOWN_WARNINGS: usize = 10;

/// `swarm scenario import`: one line per refusal naming the file, the feature and the reason.
fn import(f: &ImportFlags) -> Result<(), CliError> {
    use world::import::{ImportOptions, import_geojson, import_osm, imported_toml};
    let options = ImportOptions {
        origin_deg: f.origin,
        radius_m: f.radius_m,
        agents: f.agents,
        seed: f.seed,
        storey_m: f.storey_m,
        default_height_m: f.default_height_m,
        max_height_m: f.max_height_m,
        attribution: f.attribution.clone(),
        name: f.name.clone(),
        ..ImportOptions::default()
    };
    let (source, imported) = match (&f.geojson, &f.osm) {
        (Some(file), _) => (file, import_geojson(file, &options)),
        (None, Some(file)) => (file, import_osm(file, &options)),
        (None, None) => return Err(CliError::bad_input("give --geojson FILE or --osm FILE")),
    };
    let imported = imported.map_err(|e| CliError::bad_input(format!("{}: {e}", source.display())))?;
    let r = &imported.report;
    for w in r.warnings.iter().take(SHOWN_WARNINGS) {
        eprintln!("warning: {}: {w}", source.display());
    }
    if r.warnings.len() > SHOWN_WARNINGS {
        eprintln!(
            "warning: {}: {} more like these (the scenario's header counts them)",
            source.display(),
            r.warnings.len() - SHOWN_WARNINGS
        );
    }
    let text = imported_toml(&imported, source, &options)
        .map_err(|e| CliError::bad_input(format!("{}: cannot serialise: {e}", f.out.display())))?;
    write_file(&f.out, text.as_bytes())?;
    let rp = &r.repairs;
    println!(
        "read {}: {} features, {} buildings kept as {} footprints ({} outside the area, {} not polygons); \
         repaired {} self-intersecting, thickened {}, dropped {} without area, {} courtyards kept open, {} cut at the edge; \
         projection error at most {:.3} m",
        source.display(),
        r.features,
        r.buildings,
        r.footprints,
        r.outside,
        r.not_polygons,
        rp.self_intersecting,
        rp.thickened,
        rp.dropped,
        rp.holes,
        rp.clipped,
        r.projection_error_m
    );
    println!("wrote {}: {}", f.out.display(), describe(&imported.scenario));
    Ok(())
}

/// The effective settings (seed, radio, replanner, clock, mission) and where each came from.
fn settings_table(text: &str, s: &config::Scenario) -> String {
    use config::scenario_defaults::{Source, settings};
    let rows = settings(text, s);
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let defaults = rows.iter().filter(|r| r.2 == Source::Default).count();
    let mut out = format!(
        "\nsettings ({} from the file, {defaults} from the defaults)\n",
        rows.len() - defaults
    );
    for (key, value, source) in rows {
        let from = match source {
            Source::File => "file",
            Source::Default => "default",
        };
        out.push_str(&format!("  {key:width$}  {value:<24}  {from}\n"));
    }
    out
}
