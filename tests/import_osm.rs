//! `swarm scenario import --osm` on OpenStreetMap files as users download them: a real extract
//! (data/nuremberg_laufamholz) as `.osm` XML and as `.osm.pbf` gives the same buildings as the
//! GeoJSON that libosmium's area assembler makes of it, and the scenario flies; a corpus of
//! malformed and truncated files is each refused in one line naming the file and the element,
//! exit 2, never a panic.

use std::path::{Path, PathBuf};

#[path = "common.rs"]
mod common;
use common::{ROOT, scratch, swarm_at_root};

const DATA: &str = "data/nuremberg_laufamholz";

/// Imports `input` (`--osm` or `--geojson`) into `out`; the scenario's buildings and their
/// total footprint area (m²).
fn import(flag: &str, input: &str, out: &Path) -> (usize, f64) {
    let r = swarm_at_root(&[
        "scenario",
        "import",
        flag,
        input,
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{input}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let s = config::load_scenario(out).expect("the written scenario loads");
    let area: f64 = s
        .map
        .buildings
        .iter()
        .map(|b| config::map::polygon_area_m2(b.footprint_m.as_ref().expect("a footprint")))
        .sum();
    (s.map.buildings.len(), area)
}

#[test]
fn a_real_extract_as_xml_and_pbf_gives_the_geojson_buildings_and_flies() {
    let dir = scratch("import-osm");
    let xml = dir.0.join("xml.toml");
    let (xml_n, xml_area) = import("--osm", &format!("{DATA}/laufamholzstrasse.osm"), &xml);
    let (pbf_n, pbf_area) = import(
        "--osm",
        &format!("{DATA}/laufamholzstrasse.osm.pbf"),
        &dir.0.join("pbf.toml"),
    );
    let (geo_n, geo_area) = import(
        "--geojson",
        &format!("{DATA}/buildings.geojson"),
        &dir.0.join("geo.toml"),
    );
    // 117 building ways and one multipolygon with a courtyard, cut in two around it.
    assert_eq!((xml_n, pbf_n), (119, 119));
    assert_eq!(geo_n, xml_n, "the GeoJSON path's buildings");
    assert!((xml_area - pbf_area).abs() < 1e-6, "{xml_area} {pbf_area}");
    assert!(
        (xml_area - geo_area).abs() / geo_area < 0.01,
        "{xml_area} against {geo_area}"
    );

    common::checks_and_flies_clean(&xml, "import-osm-run");
}

/// Nodes of a 20 m square near Nuremberg and a building way round them, inside `<osm>`.
const SQUARE: &str = r#"<node id="1" lat="49.4660" lon="11.1550"/><node id="2" lat="49.4660" lon="11.15528"/>
<node id="3" lat="49.46618" lon="11.15528"/><node id="4" lat="49.46618" lon="11.1550"/>"#;

fn osm(body: &str) -> Vec<u8> {
    format!("<?xml version=\"1.0\"?>\n<osm version=\"0.6\">\n{body}\n</osm>\n").into_bytes()
}

/// Each file of the corpus, and what its one line of refusal must say.
fn corpus() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let real_xml = std::fs::read(Path::new(ROOT).join(DATA).join("laufamholzstrasse.osm")).expect("extract");
    let real_pbf =
        std::fs::read(Path::new(ROOT).join(DATA).join("laufamholzstrasse.osm.pbf")).expect("extract");
    let mut corrupt_pbf = real_pbf.clone();
    for b in &mut corrupt_pbf[2000..2400] {
        *b ^= 0x5a;
    }
    let header_len = u32::from_be_bytes(real_pbf[..4].try_into().expect("4 bytes")) as usize;
    let mut huge_header = vec![0xff, 0xff, 0xff, 0xff];
    huge_header.extend_from_slice(&real_pbf[4..64]);
    let mut garbage_after = real_pbf.clone();
    garbage_after.extend(std::iter::repeat_n(0x7e, 100));
    let way = r#"<way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><nd ref="4"/><nd ref="1"/><tag k="building" v="yes"/></way>"#;
    vec![
        ("empty.osm", Vec::new(), "an empty file"),
        ("text.osm", b"hello, map".to_vec(), "neither OSM XML"),
        ("gzip.osm.gz", vec![0x1f, 0x8b, 8, 0, 0, 0, 0, 0], "gunzip"),
        (
            "json.osm",
            b"{\"type\": \"FeatureCollection\"}".to_vec(),
            "--geojson",
        ),
        ("gpx.osm", b"<gpx version=\"1.1\"></gpx>".to_vec(), "not <osm>"),
        ("cut.osm", real_xml[..real_xml.len() / 2].to_vec(), "cut off"),
        (
            "cut.osm.pbf",
            real_pbf[..real_pbf.len() / 2].to_vec(),
            "not a readable OSM PBF file",
        ),
        ("corrupt.osm.pbf", corrupt_pbf, "not a readable OSM PBF file"),
        ("huge-header.osm.pbf", huge_header, "not a readable OSM PBF file"),
        (
            "garbage-after.osm.pbf",
            garbage_after,
            "not a readable OSM PBF file",
        ),
        (
            "blob-cut.osm.pbf",
            real_pbf[..4 + header_len + 8].to_vec(),
            "not a readable OSM PBF file",
        ),
        (
            "mismatched.osm",
            osm("<way id=\"3\"></node>"),
            "not well-formed XML",
        ),
        (
            "latitude.osm",
            osm("<node id=\"7\" lat=\"91.5\" lon=\"11\"/>"),
            "node/7: lat=\"91.5\"",
        ),
        (
            "no-lon.osm",
            osm("<node id=\"7\" lat=\"49\"/>"),
            "node/7: no lon attribute",
        ),
        (
            "id.osm",
            osm("<way id=\"ten\"></way>"),
            "way: id=\"ten\" is not a number",
        ),
        (
            "nd-ref.osm",
            osm(&format!("{SQUARE}<way id=\"10\"><nd ref=\"x\"/></way>")),
            "way/10: ref=\"x\"",
        ),
        ("no-buildings.osm", osm(SQUARE), "no buildings"),
        (
            "open-way.osm",
            osm(&format!(
                "{SQUARE}<way id=\"10\"><nd ref=\"1\"/><nd ref=\"2\"/><nd ref=\"3\"/><tag k=\"building\" v=\"yes\"/></way>"
            )),
            "the first way/10: a building way that is not closed",
        ),
        (
            "missing-node.osm",
            osm(&format!("{SQUARE}{}", way.replace("ref=\"3\"", "ref=\"99\""))),
            "way/10: 1 of its 5 nodes are not in the file",
        ),
        (
            "open-ring.osm",
            osm(&format!(
                "{SQUARE}<way id=\"11\"><nd ref=\"1\"/><nd ref=\"2\"/><nd ref=\"3\"/></way>\
                 <relation id=\"20\"><member type=\"way\" ref=\"11\" role=\"outer\"/>\
                 <tag k=\"type\" v=\"multipolygon\"/><tag k=\"building\" v=\"yes\"/></relation>"
            )),
            "relation/20: its ring is not closed",
        ),
        (
            "bad-escape.osm",
            osm(&format!(
                "{SQUARE}<way id=\"10\"><tag k=\"name\" v=\"A &bogus; B\"/></way>"
            )),
            "way/10: attribute v cannot be read",
        ),
    ]
}

#[test]
fn a_file_that_cannot_be_read_again_is_refused_in_one_line() {
    let dir = scratch("import-osm-device");
    let out_file = dir.0.join("device.toml");
    let out = swarm_at_root(&[
        "scenario",
        "import",
        "--osm",
        "/dev/null",
        "--out",
        out_file.to_str().expect("utf-8"),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("/dev/null") && stderr.contains("not a regular file"),
        "{stderr}"
    );
}

#[test]
fn malformed_and_truncated_osm_files_are_refused_in_one_line() {
    let dir = scratch("import-osm-corpus");
    let cases = corpus();
    assert!(cases.len() >= 10);
    for (name, bytes, says) in cases {
        let input: PathBuf = dir.0.join(name);
        std::fs::write(&input, &bytes).expect("write case");
        let out_file = dir.0.join(format!("{name}.toml"));
        let input_s = input.to_str().expect("utf-8");
        let out = swarm_at_root(&[
            "scenario",
            "import",
            "--osm",
            input_s,
            "--out",
            out_file.to_str().expect("utf-8"),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{name}: panicked: {stderr}");
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{name}: want one line, got: {stderr}");
        assert!(
            lines[0].starts_with("error: ") && lines[0].contains(input_s),
            "{name}: {stderr}"
        );
        assert!(lines[0].contains(says), "{name}: want '{says}' in: {stderr}");
        assert!(!out_file.exists(), "{name}: nothing is written on a refusal");
    }
}
