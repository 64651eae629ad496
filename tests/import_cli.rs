//! `swarm scenario import` as a user meets it: the shipped Berlin example imports to the shipped
//! scenario and flies; a corpus of malformed and awkward GeoJSON files each gives a valid
//! scenario or one line naming the file, the feature and the reason, exit 2, never a panic,
//! within bounded memory.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

#[path = "common.rs"]
mod common;
use common::{ROOT, scratch, swarm_at_root};

#[test]
fn the_shipped_example_imports_to_the_shipped_scenario_and_flies() {
    let scratch = scratch("import-berlin");
    let written = scratch.0.join("berlin.toml");
    let out = swarm_at_root(&[
        "scenario",
        "import",
        "--geojson",
        "data/berlin_potsdamer_platz/buildings.geojson",
        "--origin",
        "52.5095,13.3740",
        "--radius-m",
        "150",
        "--name",
        "berlin_potsdamer_platz",
        "--attribution",
        "© OpenStreetMap contributors, ODbL 1.0 (data/berlin_potsdamer_platz/README.md)",
        "--out",
        written.to_str().expect("utf-8 path"),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let shipped = Path::new(ROOT).join("config/scenarios/berlin_potsdamer_platz.toml");
    let (written_text, shipped_text) = (
        std::fs::read_to_string(&written).expect("written"),
        std::fs::read_to_string(&shipped).expect("shipped"),
    );
    let first_difference = written_text
        .lines()
        .zip(shipped_text.lines())
        .find(|(a, b)| a != b)
        .map(|(a, b)| format!("import: {a}\nshipped: {b}"));
    assert!(
        written_text == shipped_text,
        "the shipped scenario is not the import's output (remake it with the command in data/berlin_potsdamer_platz/README.md): {first_difference:?}"
    );
    common::checks_and_flies_clean(&shipped, "import-berlin-run");
}

/// Degrees of latitude per metre, about.
const DEG_PER_M: f64 = 1.0 / 111_000.0;
const LAT0: f64 = 52.5;
const LON0: f64 = 13.4;

/// A ring of `(east, north)` offsets (m) from (LAT0, LON0) as GeoJSON positions, closed.
fn ring(points: &[(f64, f64)]) -> String {
    let lon_per_m = DEG_PER_M / LAT0.to_radians().cos();
    let mut all: Vec<(f64, f64)> = points.to_vec();
    all.push(points[0]);
    let items: Vec<String> = all
        .iter()
        .map(|(x, y)| format!("[{:.8}, {:.8}]", LON0 + x * lon_per_m, LAT0 + y * DEG_PER_M))
        .collect();
    format!("[{}]", items.join(", "))
}

fn square(x: f64, y: f64, side: f64) -> Vec<(f64, f64)> {
    vec![(x, y), (x + side, y), (x + side, y + side), (x, y + side)]
}

fn feature(geometry: &str, properties: &str) -> String {
    format!(r#"{{"type": "Feature", "properties": {properties}, "geometry": {geometry}}}"#)
}

fn polygon(rings: &[String]) -> String {
    format!(r#"{{"type": "Polygon", "coordinates": [{}]}}"#, rings.join(", "))
}

/// Nine plain buildings on a 40 m pitch: enough town for four vehicles, beside the awkward one.
fn town() -> Vec<String> {
    let mut out = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            let r = ring(&square(i as f64 * 40.0, j as f64 * 40.0, 20.0));
            out.push(feature(&polygon(&[r]), r#"{"height": 12}"#));
        }
    }
    out
}

fn collection(features: &[String]) -> String {
    format!(
        r#"{{"type": "FeatureCollection", "features": [{}]}}"#,
        features.join(",\n")
    )
}

fn town_with(extra: &str) -> String {
    let mut f = town();
    f.push(extra.to_string());
    collection(&f)
}

/// What a case should give.
enum Want {
    /// A scenario that `swarm scenario check` accepts, its header holding this text.
    Scenario(&'static str),
    /// Exit 2 and one line holding this text.
    Error(&'static str),
}

struct Case {
    name: &'static str,
    text: String,
    args: Vec<&'static str>,
    want: Want,
}

fn case(name: &'static str, text: String, want: Want) -> Case {
    Case {
        name,
        text,
        args: Vec::new(),
        want,
    }
}

/// A circle of `n` vertices, radius 15 m, centred 200 m east of the town.
fn circle(n: usize) -> String {
    let lon_per_m = DEG_PER_M / LAT0.to_radians().cos();
    let mut s = String::with_capacity(n * 30);
    s.push('[');
    for k in 0..=n {
        let a = std::f64::consts::TAU * (k % n) as f64 / n as f64;
        let (x, y) = (200.0 + 15.0 * a.cos(), 40.0 + 15.0 * a.sin());
        if k > 0 {
            s.push(',');
        }
        let _ = write!(s, "[{:.9},{:.9}]", LON0 + x * lon_per_m, LAT0 + y * DEG_PER_M);
    }
    s.push(']');
    feature(&polygon(&[s]), r#"{"height": 20}"#)
}

fn corpus() -> Vec<Case> {
    let bowtie = ring(&[(200.0, 0.0), (220.0, 20.0), (220.0, 0.0), (200.0, 20.0)]);
    let courtyard = polygon(&[ring(&square(200.0, 0.0, 40.0)), ring(&square(212.0, 12.0, 16.0))]);
    let multi = format!(
        r#"{{"type": "MultiPolygon", "coordinates": [[{}], [{}]]}}"#,
        ring(&square(200.0, 0.0, 15.0)),
        ring(&square(230.0, 0.0, 15.0))
    );
    let far = ring(&square(30_000.0, 0.0, 20.0));
    let mut cases = vec![
        case(
            "not_json",
            "these are not the buildings you are looking for".into(),
            Want::Error("not JSON"),
        ),
        case("empty_file", String::new(), Want::Error("not JSON")),
        case(
            "truncated",
            town_with(&circle(8))[..300].to_string(),
            Want::Error("not JSON"),
        ),
        case(
            "nan_coordinates",
            town_with(&feature(
                &polygon(&["[[NaN, 52.5], [13.4, 52.5], [13.4, 52.6], [NaN, 52.5]]".into()]),
                "{}",
            )),
            Want::Error("not JSON"),
        ),
        case("json_array", "[1, 2, 3]".into(), Want::Error("not GeoJSON")),
        case(
            "json_without_type",
            r#"{"features": []}"#.into(),
            Want::Error("not GeoJSON"),
        ),
        case(
            "topojson",
            r#"{"type": "Topology", "objects": {}, "arcs": []}"#.into(),
            Want::Error("Topology"),
        ),
        case("no_features", collection(&[]), Want::Error("no buildings")),
        case(
            "points_and_lines_only",
            collection(&[
                feature(r#"{"type": "Point", "coordinates": [13.4, 52.5]}"#, "{}"),
                feature(
                    r#"{"type": "LineString", "coordinates": [[13.4, 52.5], [13.41, 52.5]]}"#,
                    "{}",
                ),
                r#"{"type": "Feature", "properties": {}, "geometry": null}"#.into(),
            ]),
            Want::Error("no buildings"),
        ),
        case(
            "position_too_short",
            town_with(&feature(
                &polygon(&["[[13.4], [13.4, 52.5], [13.41, 52.5], [13.4], [13.4]]".into()]),
                "{}",
            )),
            Want::Error("feature 9"),
        ),
        case(
            "geometry_without_coordinates",
            town_with(&feature(r#"{"type": "Polygon"}"#, "{}")),
            Want::Error("feature 9"),
        ),
        case(
            "projected_metres_not_degrees",
            town_with(&feature(
                &polygon(&[
                    "[[390000, 5820000], [390020, 5820000], [390020, 5820020], [390000, 5820000]]".into(),
                ]),
                "{}",
            )),
            Want::Error("not a longitude and latitude"),
        ),
        case(
            "self_intersecting_bowtie",
            town_with(&feature(&polygon(&[bowtie]), "{}")),
            Want::Scenario("self-intersecting made valid 1,"),
        ),
        case(
            "polygon_with_a_hole",
            town_with(&feature(&courtyard, r#"{"height": 15}"#)),
            Want::Scenario("courtyards kept open 1,"),
        ),
        case(
            "multipolygon",
            town_with(&feature(&multi, r#"{"building:levels": 2}"#)),
            Want::Scenario("from building:levels x 3 m 1,"),
        ),
        case(
            "missing_heights",
            town_with(&feature(
                &polygon(&[ring(&square(200.0, 0.0, 20.0))]),
                r#"{"building": "yes"}"#,
            )),
            Want::Scenario("default 10 m 1,"),
        ),
        case(
            "heights_as_strings_with_units",
            collection(&[
                feature(
                    &polygon(&[ring(&square(0.0, 0.0, 20.0))]),
                    r#"{"height": "12 m"}"#,
                ),
                feature(
                    &polygon(&[ring(&square(40.0, 0.0, 20.0))]),
                    r#"{"height": "40 ft"}"#,
                ),
                feature(
                    &polygon(&[ring(&square(80.0, 0.0, 20.0))]),
                    r#"{"height": "7,5"}"#,
                ),
                feature(
                    &polygon(&[ring(&square(0.0, 40.0, 20.0))]),
                    r#"{"height": "tall", "building:levels": "3"}"#,
                ),
                feature(
                    &polygon(&[ring(&square(40.0, 40.0, 20.0))]),
                    r#"{"height": "unknown"}"#,
                ),
            ]),
            Want::Scenario("from height 3, from building:levels x 3 m 1, default 10 m 1,"),
        ),
        case(
            "a_thin_wall_and_a_collapsed_ring",
            town_with(&format!(
                "{},\n{}",
                feature(
                    &polygon(&[ring(&[(200.0, 0.0), (240.0, 0.0), (240.0, 0.4), (200.0, 0.4)])]),
                    "{}"
                ),
                feature(
                    &polygon(&[ring(&[(200.0, 50.0), (210.0, 50.0), (220.0, 50.0)])]),
                    "{}"
                )
            )),
            Want::Scenario("thin parts grown to 1 m 1, without area dropped 1,"),
        ),
        case(
            "a_bare_polygon",
            polygon(&[ring(&square(0.0, 0.0, 30.0))]),
            Want::Scenario("buildings kept: 1,"),
        ),
        case(
            "a_bare_feature",
            feature(&polygon(&[ring(&square(0.0, 0.0, 30.0))]), r#"{"height": 9}"#),
            Want::Scenario("from height 1,"),
        ),
        case(
            "members_before_features",
            format!(
                r#"{{"type": "FeatureCollection", "bbox": [13.4, 52.5, 13.5, 52.6], "crs": {{"type": "name", "properties": {{"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}}}}, "features": [{}]}}"#,
                town().join(",")
            ),
            Want::Scenario("buildings kept: 9,"),
        ),
        case(
            "buildings_thirty_km_apart",
            town_with(&feature(&polygon(&[far]), "{}")),
            Want::Error("keep a smaller area"),
        ),
        case(
            "a_building_taller_than_any_map",
            town_with(&feature(
                &polygon(&[ring(&square(200.0, 0.0, 20.0))]),
                r#"{"height": 1500}"#,
            )),
            Want::Error("--max-height-m"),
        ),
        case(
            "a_million_vertex_polygon",
            town_with(&circle(1_000_000)),
            Want::Scenario("buildings kept: 10,"),
        ),
    ];
    let mut capped = case(
        "a_building_taller_than_any_map_capped",
        town_with(&feature(
            &polygon(&[ring(&square(200.0, 0.0, 20.0))]),
            r#"{"height": 1500}"#,
        )),
        Want::Scenario("lowered to --max-height-m 1."),
    );
    capped.args = vec!["--max-height-m", "60"];
    cases.push(capped);
    let mut edge = case(
        "a_footprint_crossing_the_edge",
        town_with(&feature(&polygon(&[ring(&square(60.0, 60.0, 60.0))]), "{}")),
        Want::Scenario("cut at the area's edge 1."),
    );
    edge.args = vec!["--origin", "52.5004,13.4007", "--radius-m", "70"];
    cases.push(edge);
    cases
}

fn assert_case(dir: &Path, c: &Case) {
    let input = dir.join(format!("{}.geojson", c.name));
    std::fs::write(&input, &c.text).expect("write case");
    let out_file = dir.join(format!("{}.toml", c.name));
    let input_s = input.to_str().expect("utf-8");
    let mut args = vec!["scenario", "import", "--geojson", input_s, "--agents", "4"];
    args.extend(&c.args);
    args.extend(["--out", out_file.to_str().expect("utf-8")]);
    let out = swarm_at_root(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{}: panicked: {stderr}", c.name);
    match c.want {
        Want::Scenario(header) => {
            assert_eq!(out.status.code(), Some(0), "{}: {stderr}", c.name);
            let text = std::fs::read_to_string(&out_file).expect("scenario written");
            assert!(
                text.contains(header),
                "{}: want '{header}' in the header:\n{text}",
                c.name
            );
            let check = swarm_at_root(&["scenario", "check", out_file.to_str().expect("utf-8")]);
            assert_eq!(
                check.status.code(),
                Some(0),
                "{}: {}",
                c.name,
                String::from_utf8_lossy(&check.stderr)
            );
        }
        Want::Error(expect) => {
            assert_eq!(
                out.status.code(),
                Some(2),
                "{}: exit code (stderr: {stderr})",
                c.name
            );
            let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
            assert_eq!(lines.len(), 1, "{}: want one line, got: {stderr}", c.name);
            assert!(
                lines[0].starts_with("error: ") && lines[0].contains(input_s),
                "{}: {stderr}",
                c.name
            );
            assert!(
                lines[0].contains(expect),
                "{}: want '{expect}' in: {stderr}",
                c.name
            );
            assert!(!out_file.exists(), "{}: nothing is written on a refusal", c.name);
        }
    }
}

/// The largest resident set of any child this process has waited for (bytes).
fn children_peak_rss_bytes() -> u64 {
    // SAFETY: getrusage fills the struct it is given and touches nothing else.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: as above; RUSAGE_CHILDREN is a valid selector.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    assert_eq!(rc, 0, "getrusage");
    usage.ru_maxrss as u64 * 1024
}

#[test]
fn malformed_and_awkward_geojson_gives_a_scenario_or_one_clear_line() {
    let scratch = scratch("import-corpus");
    let cases = corpus();
    assert!(cases.len() >= 20, "the corpus has {} cases", cases.len());
    for c in &cases {
        assert_case(&scratch.0, c);
    }
    // A 100 MB file: refused at the building limit without a cut, streamed with one.
    let big = scratch.0.join("hundred_megabytes.geojson");
    write_big_town(&big, 100 << 20);
    let big_s = big.to_str().expect("utf-8");
    let out_file = scratch.0.join("big.toml");
    let out_s = out_file.to_str().expect("utf-8");
    let refused = swarm_at_root(&["scenario", "import", "--geojson", big_s, "--out", out_s]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("more than 20000 buildings") && stderr.lines().count() == 1,
        "{stderr}"
    );
    let cut = swarm_at_root(&[
        "scenario",
        "import",
        "--geojson",
        big_s,
        "--origin",
        "52.5003,13.4005",
        "--radius-m",
        "100",
        "--agents",
        "4",
        "--out",
        out_s,
    ]);
    assert_eq!(
        cut.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&cut.stderr)
    );
    let text = std::fs::read_to_string(&out_file).expect("written");
    assert!(text.contains("outside the area"), "{text}");
    // Every import above, the 10⁶-vertex polygon and the 100 MB file among them, stayed under
    // this (the file alone is 100 MB; a parse into one tree would take several times that).
    let peak = children_peak_rss_bytes();
    assert!(
        peak < 400 << 20,
        "peak resident set of an import: {} MB",
        peak >> 20
    );
}

/// A FeatureCollection of small buildings on a 25 m pitch, `bytes` long or a little more.
fn write_big_town(path: &Path, bytes: u64) {
    let file = std::fs::File::create(path).expect("create");
    let mut w = std::io::BufWriter::new(file);
    let lon_per_m = DEG_PER_M / LAT0.to_radians().cos();
    write!(w, r#"{{"type": "FeatureCollection", "features": ["#).expect("write");
    let mut written = 0u64;
    let per_row = 2_000;
    let mut k = 0u64;
    while written < bytes {
        let (x, y) = ((k % per_row) as f64 * 25.0, (k / per_row) as f64 * 25.0);
        let p = |dx: f64, dy: f64| {
            format!(
                "[{:.8},{:.8}]",
                LON0 + (x + dx) * lon_per_m,
                LAT0 + (y + dy) * DEG_PER_M
            )
        };
        let f = format!(
            r#"{}{{"type":"Feature","id":"b{k}","properties":{{"height":9}},"geometry":{{"type":"Polygon","coordinates":[[{},{},{},{},{}]]}}}}"#,
            if k == 0 { "" } else { "," },
            p(0.0, 0.0),
            p(12.0, 0.0),
            p(12.0, 12.0),
            p(0.0, 12.0),
            p(0.0, 0.0)
        );
        w.write_all(f.as_bytes()).expect("write");
        written += f.len() as u64;
        k += 1;
    }
    write!(w, "]}}").expect("write");
    w.flush().expect("flush");
}
