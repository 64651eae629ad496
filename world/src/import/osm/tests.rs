//! The OSM reader on small documents of our own: rings, buildings, skips and refusals.
use super::*;
use crate::import::ImportOptions;

#[test]
fn ways_join_into_rings_either_way_round() {
    let (a, b, c): (&[i64], &[i64], &[i64]) = (&[1, 2, 3], &[5, 4, 3], &[5, 6, 1]);
    let rings = join_rings(&[a, b, c]).expect("one ring");
    assert_eq!(rings.len(), 1);
    let ring = &rings[0];
    assert_eq!(ring.first(), ring.last());
    let mut nodes = ring[..ring.len() - 1].to_vec();
    nodes.sort_unstable();
    assert_eq!(nodes, vec![1, 2, 3, 4, 5, 6]);
    let closed: &[i64] = &[7, 8, 9, 7];
    assert_eq!(join_rings(&[closed]).expect("a ring"), vec![vec![7, 8, 9, 7]]);
    let gap: &[i64] = &[1, 2, 3];
    assert!(join_rings(&[gap]).expect_err("open").contains("node/3"));
}

fn xml_buildings(xml: &str) -> Result<(Vec<RawBuilding>, ReadCounts), ImportError> {
    let mut collector = Collector::default();
    for pass in [Pass::Relations, Pass::Ways, Pass::Nodes] {
        let length = Some(xml.len() as u64);
        xml::scan_xml(xml.as_bytes(), length, pass, &mut |e| collector.take(pass, e))?;
        match pass {
            Pass::Relations => collector.relations_read(),
            Pass::Ways => collector.ways_read(),
            Pass::Nodes => {}
        }
    }
    let mut kept = Vec::new();
    let counts = collector.buildings(&ImportOptions::default(), &mut |b| {
        kept.push(b);
        Ok(())
    })?;
    Ok((kept, counts))
}

/// Nodes 1–4 a square, 5–8 a smaller one inside it.
const SQUARES: &str = r#"
  <node id="1" lat="0.0" lon="0.0"/><node id="2" lat="0.0" lon="0.001"/>
  <node id="3" lat="0.001" lon="0.001"/><node id="4" lat="0.001" lon="0.0"/>
  <node id="5" lat="0.0004" lon="0.0004"/><node id="6" lat="0.0004" lon="0.0006"/>
  <node id="7" lat="0.0006" lon="0.0006"/><node id="8" lat="0.0006" lon="0.0004"/>"#;

#[test]
fn a_closed_way_and_a_multipolygon_with_a_courtyard_are_buildings() {
    let xml = format!(
        r#"<?xml version="1.0"?><osm version="0.6">{SQUARES}
          <way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><nd ref="4"/><nd ref="1"/>
            <tag k="building" v="yes"/><tag k="building:levels" v="4"/></way>
          <way id="11"><nd ref="1"/><nd ref="2"/><nd ref="3"/></way>
          <way id="12"><nd ref="3"/><nd ref="4"/><nd ref="1"/></way>
          <way id="13"><nd ref="5"/><nd ref="6"/><nd ref="7"/><nd ref="8"/><nd ref="5"/></way>
          <way id="14"><nd ref="5"/><nd ref="6"/><nd ref="7"/><nd ref="5"/><tag k="building" v="no"/></way>
          <relation id="20"><member type="way" ref="11" role="outer"/><member type="way" ref="12" role="outer"/>
            <member type="way" ref="13" role="inner"/><tag k="type" v="multipolygon"/>
            <tag k="building" v="apartments"/><tag k="height" v="21 m"/></relation>
        </osm>"#
    );
    let (kept, counts) = xml_buildings(&xml).expect("read");
    assert_eq!(counts.features, 2);
    let way = kept.iter().find(|b| b.label == "way/10").expect("the way");
    assert_eq!(way.height_m, 12.0);
    let relation = kept
        .iter()
        .find(|b| b.label == "relation/20")
        .expect("the relation");
    assert_eq!(relation.height_m, 21.0);
    assert_eq!(relation.polygons.len(), 1);
    assert_eq!(relation.polygons[0].interiors().len(), 1, "the courtyard");
}

#[test]
fn broken_buildings_are_skipped_and_broken_files_refused() {
    let xml = format!(
        r#"<osm>{SQUARES}<way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><tag k="building" v="yes"/></way>
          <way id="11"><nd ref="1"/><nd ref="2"/><nd ref="99"/><nd ref="1"/><tag k="building" v="yes"/></way></osm>"#
    );
    let (kept, counts) = xml_buildings(&xml).expect("read");
    assert!(kept.is_empty());
    assert_eq!(counts.not_polygons, 2);
    assert!(counts.warnings[0].contains("way/10") && counts.warnings[0].contains("not closed"));
    assert!(counts.warnings[1].contains("1 of its 4 nodes"));
    for (bad, says) in [
        (
            "<osm><node id=\"1\" lat=\"91\" lon=\"0\"/></osm>",
            "node/1: lat=\"91\"",
        ),
        (
            "<osm><node id=\"x\" lat=\"1\" lon=\"0\"/></osm>",
            "id=\"x\" is not a number",
        ),
        ("<osm><way id=\"3\"><nd ref=\"1\"/>", "cut off"),
        ("<gpx></gpx>", "not <osm>"),
        ("<osm><way id=\"3\"></node></osm>", "not well-formed"),
    ] {
        let e = xml_buildings(bad).err().expect(bad).to_string();
        assert!(e.contains(says), "{bad}: {e}");
    }
}

#[test]
fn an_inner_ring_goes_to_the_innermost_outer_ring_around_it() {
    // A block with a courtyard, and in the courtyard a second block with its own courtyard.
    let square = |first: i64, lo: f64, hi: f64| {
        let corners = [(lo, lo), (lo, hi), (hi, hi), (hi, lo)];
        let mut text = String::new();
        for (k, (lat, lon)) in corners.iter().enumerate() {
            text.push_str(&format!(
                "<node id=\"{}\" lat=\"{lat}\" lon=\"{lon}\"/>",
                first + k as i64
            ));
        }
        let refs: String = [0, 1, 2, 3, 0]
            .iter()
            .map(|k| format!("<nd ref=\"{}\"/>", first + k))
            .collect();
        (text, format!("<way id=\"{first}\">{refs}</way>"))
    };
    let rings = [
        (100, 0.0, 0.001),
        (200, 0.0002, 0.0008),
        (300, 0.0003, 0.0007),
        (400, 0.0004, 0.0006),
    ]
    .map(|(first, lo, hi)| square(first, lo, hi));
    let nodes: String = rings.iter().map(|r| r.0.clone()).collect();
    let ways: String = rings.iter().map(|r| r.1.clone()).collect();
    let xml = format!(
        r#"<osm>{nodes}{ways}<relation id="9"><member type="way" ref="400" role="inner"/>
          <member type="way" ref="100" role="outer"/><member type="way" ref="300" role="outer"/>
          <member type="way" ref="200" role="inner"/><tag k="type" v="multipolygon"/><tag k="building" v="yes"/></relation></osm>"#
    );
    let (kept, _) = xml_buildings(&xml).expect("read");
    let polygons = &kept[0].polygons;
    assert_eq!(polygons.len(), 2);
    for p in polygons {
        assert_eq!(
            p.interiors().len(),
            1,
            "each block holds its own courtyard: {p:?}"
        );
    }
}
