//! OpenStreetMap's own formats, as users download them: `.osm` XML (the website's export of an
//! area) and `.osm.pbf` (regional extracts). A building is a closed way tagged `building`, or a
//! `type=multipolygon` relation tagged `building` whose outer and inner rings are joined from
//! its member ways.
//!
//! The file is read three times, each pass keeping only what the buildings need: the relations
//! (which ways they are made of), then the ways (which nodes), then the nodes (where they are).
//! Memory is bounded by the buildings of the whole file, not by the rest of it: 16 bytes a node,
//! 8 a way's reference, about 300 bytes a house. The cut to a square (`--radius-m`) comes after
//! the reading, so it does not lower that. The elements are streamed by `quick-xml` and
//! `osmpbf`.

mod pbf;
mod xml;

use std::io::{BufReader, Read};
use std::path::Path;

use geo::{Area, Coord, Intersects, LineString, Polygon};
use geojson::{JsonObject, JsonValue};

use super::height::{HEIGHT_KEYS, LEVEL_KEYS, feature_height};
use super::read::{RawBuilding, ReadCounts};
use super::{ImportError, ImportOptions, MAX_FEATURE_VERTICES};

/// Which of OpenStreetMap's encodings a file is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OsmFormat {
    /// OSM XML (`.osm`).
    Xml,
    /// The protocol-buffer format (`.osm.pbf`).
    Pbf,
}

impl OsmFormat {
    /// The format of the file at `path`, by its first bytes: XML starts with `<` (after any
    /// byte-order mark or blank), PBF with a block header naming `OSMHeader`.
    pub fn of(path: &Path) -> Result<OsmFormat, ImportError> {
        let mut head = [0u8; 64];
        let mut file = std::fs::File::open(path).map_err(|e| ImportError::Read(e.to_string()))?;
        // Three passes need a file to read again: a pipe would be empty after the first.
        let regular = file.metadata().map(|m| m.is_file());
        if !regular.map_err(|e| ImportError::Read(e.to_string()))? {
            return Err(ImportError::Read(
                "not a regular file: the import reads it three times, so save the data to a file first"
                    .into(),
            ));
        }
        let mut n = 0;
        while n < head.len() {
            match file.read(&mut head[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(e) => return Err(ImportError::Read(e.to_string())),
            }
        }
        let head = &head[..n];
        let text = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
        if text.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'<') {
            return Ok(OsmFormat::Xml);
        }
        if head.windows(9).any(|w| w == b"OSMHeader") {
            return Ok(OsmFormat::Pbf);
        }
        let what = match head {
            [] => "an empty file".to_string(),
            [0x1f, 0x8b, ..] => "gzip-compressed: unpack it first (gunzip)".to_string(),
            [b'B', b'Z', b'h', ..] => "bzip2-compressed: unpack it first (bunzip2)".to_string(),
            [b'{', ..] | [b'[', ..] => "JSON: use --geojson for GeoJSON".to_string(),
            _ => "neither OSM XML (it does not start with '<') nor OSM PBF (no OSMHeader block)".to_string(),
        };
        Err(ImportError::NotOsm(what))
    }
}

/// What one pass over the file looks at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pass {
    Relations,
    Ways,
    Nodes,
}

/// One element as a parser hands it on, borrowed from the parser's buffers.
enum Element<'e> {
    Node {
        id: i64,
        lat_e7: i32,
        lon_e7: i32,
    },
    Way {
        id: i64,
        refs: &'e [i64],
        tags: &'e [(String, String)],
    },
    Relation {
        id: i64,
        /// Member ways only (nodes and relations are no part of a ring): (way id, whether its
        /// role is `inner`).
        ways: &'e [(i64, bool)],
        tags: &'e [(String, String)],
    },
}

/// A building relation as the first pass keeps it.
struct RelationBuilding {
    id: i64,
    tags: HeightTags,
    ways: Vec<(i64, bool)>,
}

/// A building way as the second pass keeps it.
struct WayBuilding {
    id: i64,
    tags: HeightTags,
    refs: Box<[i64]>,
}

/// Everything the passes keep, and how it ends up as buildings.
#[derive(Default)]
struct Collector {
    relations: Vec<RelationBuilding>,
    /// Ways the relations are made of, sorted.
    member_ids: Vec<i64>,
    /// Their nodes, by the index of their id in `member_ids`.
    member_refs: Vec<Option<Vec<i64>>>,
    ways: Vec<WayBuilding>,
    /// Nodes any building needs, sorted, and where each is (1e-7 degrees; [`NOT_SEEN`] until
    /// the node pass finds it): 16 bytes a node.
    node_ids: Vec<i64>,
    node_at: Vec<[i32; 2]>,
    counts: ReadCounts,
}

/// The place of a node the file has not shown (no latitude is this far south).
const NOT_SEEN: [i32; 2] = [i32::MIN, i32::MIN];

/// Whether a `building` tag makes a building: any value but `no`.
fn is_building(tags: &[(String, String)]) -> bool {
    tags.iter().any(|(k, v)| k == "building" && v != "no")
}

/// The tags the height reads, kept as a list: a map per building would cost more than the
/// building's nodes.
type HeightTags = Box<[(String, String)]>;

/// The tags of `tags` the height reads.
fn height_tags(tags: &[(String, String)]) -> HeightTags {
    tags.iter()
        .filter(|(k, _)| HEIGHT_KEYS.contains(&k.as_str()) || LEVEL_KEYS.contains(&k.as_str()))
        .cloned()
        .collect()
}

impl Collector {
    fn take(&mut self, pass: Pass, element: Element) {
        match (pass, element) {
            (Pass::Relations, Element::Relation { id, ways, tags, .. }) => {
                let multipolygon = tags.iter().any(|(k, v)| k == "type" && v == "multipolygon");
                if multipolygon && is_building(tags) {
                    self.relations.push(RelationBuilding {
                        id,
                        tags: height_tags(tags),
                        ways: ways.to_vec(),
                    });
                }
            }
            (Pass::Ways, Element::Way { id, refs, tags }) => {
                if let Ok(k) = self.member_ids.binary_search(&id) {
                    self.member_refs[k] = Some(refs.to_vec());
                }
                if is_building(tags) {
                    self.ways.push(WayBuilding {
                        id,
                        tags: height_tags(tags),
                        refs: refs.into(),
                    });
                }
            }
            (Pass::Nodes, Element::Node { id, lat_e7, lon_e7 }) => {
                if let Ok(k) = self.node_ids.binary_search(&id) {
                    self.node_at[k] = [lat_e7, lon_e7];
                }
            }
            _ => {}
        }
    }

    /// After the relations: which ways to keep the nodes of.
    fn relations_read(&mut self) {
        self.member_ids = self
            .relations
            .iter()
            .flat_map(|r| r.ways.iter().map(|w| w.0))
            .collect();
        self.member_ids.sort_unstable();
        self.member_ids.dedup();
        self.member_refs = vec![None; self.member_ids.len()];
    }

    /// After the ways: which nodes to keep the places of.
    fn ways_read(&mut self) {
        let members = self.member_refs.iter().flatten().flatten();
        self.node_ids = self
            .ways
            .iter()
            .flat_map(|w| w.refs.iter())
            .chain(members)
            .copied()
            .collect();
        self.node_ids.sort_unstable();
        self.node_ids.dedup();
        self.node_at = vec![NOT_SEEN; self.node_ids.len()];
    }

    /// Where node `id` is, longitude and latitude (degrees).
    fn coord(&self, id: i64) -> Option<Coord<f64>> {
        let k = self.node_ids.binary_search(&id).ok()?;
        let [lat, lon] = self.node_at[k];
        if [lat, lon] == NOT_SEEN {
            return None;
        }
        Some(Coord {
            x: f64::from(lon) * 1e-7,
            y: f64::from(lat) * 1e-7,
        })
    }

    /// A ring of node ids as a line string, or how many of its nodes are missing.
    fn ring(&self, refs: &[i64]) -> Result<LineString<f64>, usize> {
        let coords: Vec<_> = refs.iter().filter_map(|&id| self.coord(id)).collect();
        match refs.len() - coords.len() {
            0 => Ok(LineString::new(coords)),
            missing => Err(missing),
        }
    }

    /// Hands every building to `keep`; a building that cannot be made (open, or with nodes or
    /// ways the file does not hold) is skipped with a warning.
    fn buildings(
        self,
        options: &ImportOptions,
        keep: &mut dyn FnMut(RawBuilding) -> Result<(), ImportError>,
    ) -> Result<ReadCounts, ImportError> {
        let mut counts = self.counts.clone();
        let skip = |counts: &mut ReadCounts, label: &str, why: String| {
            counts.not_polygons += 1;
            let line = format!("{label}: {why}");
            counts.first_skipped.get_or_insert_with(|| line.clone());
            counts.warnings.push(format!("{line}; skipped"));
        };
        for way in &self.ways {
            counts.features += 1;
            let label = format!("way/{}", way.id);
            if way.refs.len() > MAX_FEATURE_VERTICES {
                return Err(too_many(&label));
            }
            if way.refs.len() < 4 || way.refs.first() != way.refs.last() {
                skip(
                    &mut counts,
                    &label,
                    format!("a building way that is not closed ({} nodes)", way.refs.len()),
                );
                continue;
            }
            match self.ring(&way.refs) {
                Ok(ring) => hand_on(
                    keep,
                    &mut counts,
                    options,
                    label,
                    vec![Polygon::new(ring, Vec::new())],
                    &way.tags,
                )?,
                Err(missing) => skip(
                    &mut counts,
                    &label,
                    format!("{missing} of its {} nodes are not in the file", way.refs.len()),
                ),
            }
        }
        for relation in &self.relations {
            counts.features += 1;
            let label = format!("relation/{}", relation.id);
            match self.polygons(relation) {
                Ok(polygons) => hand_on(keep, &mut counts, options, label, polygons, &relation.tags)?,
                Err(why) => skip(&mut counts, &label, why),
            }
        }
        Ok(counts)
    }

    /// A multipolygon's polygons: its outer and inner rings joined from its ways, each inner
    /// ring given to the outer ring that holds it.
    fn polygons(&self, relation: &RelationBuilding) -> Result<Vec<Polygon<f64>>, String> {
        let mut outer = Vec::new();
        let mut inner = Vec::new();
        let mut vertices = 0;
        for &(way, is_inner) in &relation.ways {
            let refs = self
                .member_ids
                .binary_search(&way)
                .ok()
                .and_then(|k| self.member_refs[k].as_ref())
                .ok_or_else(|| format!("its member way/{way} is not in the file"))?;
            vertices += refs.len();
            if vertices > MAX_FEATURE_VERTICES {
                return Err(format!("more than {MAX_FEATURE_VERTICES} vertices"));
            }
            if is_inner { &mut inner } else { &mut outer }.push(refs.as_slice());
        }
        let line = |ring: Vec<i64>| {
            self.ring(&ring)
                .map_err(|missing| format!("{missing} nodes of its rings are not in the file"))
        };
        let mut polygons = Vec::new();
        for ring in join_rings(&outer)? {
            polygons.push(Polygon::new(line(ring)?, Vec::new()));
        }
        if polygons.is_empty() {
            return Err("a multipolygon without an outer ring".into());
        }
        for ring in join_rings(&inner)? {
            let ring = line(ring)?;
            // The innermost outer ring holding every vertex of this one (on its edge too: rings
            // may touch at a vertex); an outer ring may stand in another's courtyard.
            let area = Polygon::new(ring.clone(), Vec::new()).unsigned_area();
            let holder = polygons
                .iter_mut()
                .filter(|p| {
                    let outer = Polygon::new(p.exterior().clone(), Vec::new());
                    outer.unsigned_area() > area && ring.0.iter().all(|c| outer.intersects(c))
                })
                .min_by(|a, b| a.exterior_area().total_cmp(&b.exterior_area()));
            // An inner ring outside every outer one is a tagging error; it holds nothing.
            if let Some(p) = holder {
                p.interiors_push(ring);
            }
        }
        Ok(polygons)
    }
}

/// The area a polygon's outer ring encloses (its holes not taken away).
trait ExteriorArea {
    fn exterior_area(&self) -> f64;
}

impl ExteriorArea for Polygon<f64> {
    fn exterior_area(&self) -> f64 {
        Polygon::new(self.exterior().clone(), Vec::new()).unsigned_area()
    }
}

fn too_many(label: &str) -> ImportError {
    ImportError::Feature {
        label: label.to_string(),
        reason: format!("more than {MAX_FEATURE_VERTICES} vertices; simplify it first"),
    }
}

/// Hands one building on with its height.
fn hand_on(
    keep: &mut dyn FnMut(RawBuilding) -> Result<(), ImportError>,
    counts: &mut ReadCounts,
    options: &ImportOptions,
    label: String,
    polygons: Vec<Polygon<f64>>,
    tags: &[(String, String)],
) -> Result<(), ImportError> {
    // As the GeoJSON path's properties, so that both read heights alike.
    let properties: JsonObject = tags
        .iter()
        .map(|(k, v)| (k.clone(), JsonValue::String(v.clone())))
        .collect();
    let (height_m, height_from, warning) = feature_height(Some(&properties), options);
    if let Some(w) = warning {
        counts.warnings.push(format!("{label}: {w}"));
    }
    keep(RawBuilding {
        name: label.clone(),
        label,
        polygons,
        height_m,
        height_from,
    })
}

/// Joins ways (lists of node ids) into closed rings end to end, either way round, as a
/// multipolygon's ways are drawn; a way that closes on itself is a ring of its own.
fn join_rings(ways: &[&[i64]]) -> Result<Vec<Vec<i64>>, String> {
    let mut open: Vec<&[i64]> = Vec::new();
    let mut rings = Vec::new();
    for &w in ways {
        match w {
            [] | [_] => return Err("a member way with fewer than two nodes".into()),
            [first, .., last] if first == last => rings.push(w.to_vec()),
            _ => open.push(w),
        }
    }
    while let Some(start) = open.pop() {
        let mut ring = start.to_vec();
        while ring.first() != ring.last() {
            let end = *ring.last().unwrap_or(&0);
            let next = open
                .iter()
                .position(|w| w.first() == Some(&end) || w.last() == Some(&end));
            let Some(k) = next else {
                return Err(format!(
                    "its ring is not closed: it ends at node/{end}, where no other member way goes on"
                ));
            };
            let w = open.swap_remove(k);
            if w.first() == Some(&end) {
                ring.extend_from_slice(&w[1..]);
            } else {
                ring.extend(w.iter().rev().skip(1));
            }
        }
        if ring.len() < 4 {
            return Err("a ring of fewer than three nodes".into());
        }
        rings.push(ring);
    }
    Ok(rings)
}

/// Reads the buildings of the OSM file at `path` and hands each to `keep`.
pub(super) fn read_osm_buildings(
    path: &Path,
    options: &ImportOptions,
    keep: &mut dyn FnMut(RawBuilding) -> Result<(), ImportError>,
) -> Result<ReadCounts, ImportError> {
    let format = OsmFormat::of(path)?;
    let mut collector = Collector::default();
    for pass in [Pass::Relations, Pass::Ways, Pass::Nodes] {
        let mut take = |e: Element| collector.take(pass, e);
        match format {
            OsmFormat::Xml => {
                let file = std::fs::File::open(path).map_err(|e| ImportError::Read(e.to_string()))?;
                let length = file.metadata().ok().map(|m| m.len());
                xml::scan_xml(BufReader::with_capacity(1 << 16, file), length, pass, &mut take)?;
            }
            OsmFormat::Pbf => pbf::scan_pbf(path, pass, &mut take)?,
        }
        match pass {
            Pass::Relations => collector.relations_read(),
            Pass::Ways => collector.ways_read(),
            Pass::Nodes => {}
        }
    }
    collector.buildings(options, keep)
}

#[cfg(test)]
mod tests;
