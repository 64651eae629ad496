//! OSM XML, streamed with `quick-xml`: one reused buffer, the elements a pass looks at handed
//! on as they end.

use std::io::BufRead;

use quick_xml::events::{BytesStart, Event};

use super::{Element, Pass};
use crate::import::ImportError;

/// One element being read from XML: its kind, id and what it holds so far.
#[derive(Default)]
struct Open {
    kind: Option<Kind>,
    id: i64,
    lat_e7: i32,
    lon_e7: i32,
    refs: Vec<i64>,
    ways: Vec<(i64, bool)>,
    tags: Vec<(String, String)>,
    /// Deleted in an editor's file (`action="delete"`) or not visible: not part of the map.
    gone: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Node,
    Way,
    Relation,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Node => "node",
            Kind::Way => "way",
            Kind::Relation => "relation",
        }
    }
}

impl Open {
    /// A node, way or relation starts at byte `at`: kept when `pass` looks at its kind.
    fn begin(&mut self, e: &BytesStart, name: &str, pass: Pass, at: u64) -> Result<(), ImportError> {
        let kind = match name {
            "node" => Some(Kind::Node),
            "way" => Some(Kind::Way),
            "relation" => Some(Kind::Relation),
            _ => None,
        };
        self.kind = kind.filter(|k| {
            matches!(
                (k, pass),
                (Kind::Node, Pass::Nodes) | (Kind::Way, Pass::Ways) | (Kind::Relation, Pass::Relations)
            )
        });
        let Some(kind) = self.kind else { return Ok(()) };
        self.id = number(e, "id", kind.name(), at)?;
        let label = format!("{}/{}", kind.name(), self.id);
        self.refs.clear();
        self.ways.clear();
        self.tags.clear();
        self.gone = attribute(e, "action", &label, at)?.as_deref() == Some("delete")
            || attribute(e, "visible", &label, at)?.as_deref() == Some("false");
        // A deleted node of a history file or an editor's file may have no place.
        if kind == Kind::Node && !self.gone {
            self.lat_e7 = degrees_e7(e, "lat", 90.0, &label, at)?;
            self.lon_e7 = degrees_e7(e, "lon", 180.0, &label, at)?;
        }
        Ok(())
    }

    /// A child of the element being read: a way's node, a relation's member, a tag.
    fn child(&mut self, e: &BytesStart, name: &str, at: u64) -> Result<(), ImportError> {
        let Some(kind) = self.kind else { return Ok(()) };
        let label = || format!("{}/{}", kind.name(), self.id);
        match (kind, name) {
            (Kind::Way, "nd") => self.refs.push(number(e, "ref", &label(), at)?),
            (Kind::Relation, "member") if attribute(e, "type", &label(), at)?.as_deref() == Some("way") => {
                let way = number(e, "ref", &label(), at)?;
                let inner = attribute(e, "role", &label(), at)?.as_deref() == Some("inner");
                self.ways.push((way, inner));
            }
            (_, "tag") => {
                let (k, v) = (attribute(e, "k", &label(), at)?, attribute(e, "v", &label(), at)?);
                if let (Some(k), Some(v)) = (k, v) {
                    self.tags.push((k, v));
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// An element ended with `depth` elements still open: a node, way or relation when that
    /// leaves only `<osm>`, handed on if kept.
    fn ended(&mut self, depth: usize, take: &mut dyn FnMut(Element)) {
        if depth == 1
            && let Some(element) = self.element()
        {
            take(element);
        }
        if depth <= 1 {
            self.kind = None;
        }
    }

    fn element(&self) -> Option<Element<'_>> {
        if self.gone {
            return None;
        }
        Some(match self.kind? {
            Kind::Node => Element::Node {
                id: self.id,
                lat_e7: self.lat_e7,
                lon_e7: self.lon_e7,
            },
            Kind::Way => Element::Way {
                id: self.id,
                refs: &self.refs,
                tags: &self.tags,
            },
            Kind::Relation => Element::Relation {
                id: self.id,
                ways: &self.ways,
                tags: &self.tags,
            },
        })
    }
}

/// The text of attribute `name` of `e`, if it has one.
fn attribute(e: &BytesStart, name: &str, label: &str, at: u64) -> Result<Option<String>, ImportError> {
    let fail = |err: &dyn std::fmt::Display| ImportError::Feature {
        label: label.to_string(),
        reason: format!("attribute {name} cannot be read: {err} (byte {at})"),
    };
    match e.try_get_attribute(name) {
        Ok(Some(a)) => a
            .normalized_value(quick_xml::XmlVersion::Implicit1_0)
            .map(|v| Some(v.into_owned()))
            .map_err(|err| fail(&err)),
        Ok(None) => Ok(None),
        Err(err) => Err(fail(&err)),
    }
}

/// Attribute `name` of `e`, which it must have, as a number.
fn number<T: std::str::FromStr>(e: &BytesStart, name: &str, label: &str, at: u64) -> Result<T, ImportError> {
    let text = attribute(e, name, label, at)?.ok_or_else(|| ImportError::Feature {
        label: label.to_string(),
        reason: format!("no {name} attribute (byte {at})"),
    })?;
    text.trim().parse().map_err(|_| ImportError::Feature {
        label: label.to_string(),
        reason: format!("{name}=\"{text}\" is not a number (byte {at})"),
    })
}

/// A latitude or longitude attribute in 1e-7 degrees, OpenStreetMap's own precision.
fn degrees_e7(e: &BytesStart, name: &str, limit: f64, label: &str, at: u64) -> Result<i32, ImportError> {
    let v: f64 = number(e, name, label, at)?;
    if !(v.is_finite() && v.abs() <= limit) {
        return Err(ImportError::Feature {
            label: label.to_string(),
            reason: format!("{name}=\"{v}\" is not within ±{limit}° (byte {at})"),
        });
    }
    Ok((v * 1e7).round() as i32)
}

/// Streams an OSM XML document of `length` bytes (when known), handing on the elements `pass`
/// looks at.
pub(super) fn scan_xml(
    reader: impl BufRead,
    length: Option<u64>,
    pass: Pass,
    take: &mut dyn FnMut(Element),
) -> Result<(), ImportError> {
    let mut xml = quick_xml::Reader::from_reader(reader);
    let mut buf = Vec::new();
    let mut open = Open::default();
    let mut depth = 0usize;
    let mut root = false;
    loop {
        let at = xml.buffer_position();
        buf.clear();
        let event = xml.read_event_into(&mut buf).map_err(|e| {
            let at = xml.error_position();
            // An error that reaches the end of the file is a file cut off mid-element.
            if length.is_some_and(|n| at + 1 >= n || xml.buffer_position() >= n) {
                ImportError::NotOsm(format!(
                    "the file ends inside an element (at byte {at}): it is cut off"
                ))
            } else {
                ImportError::NotOsm(format!("not well-formed XML at byte {at}: {e}"))
            }
        })?;
        let (e, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                depth = depth.saturating_sub(1);
                // The end of a node, way or relation (depth 1 is inside <osm>).
                open.ended(depth, take);
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let name = e.local_name();
        let name = name.as_ref();
        match depth {
            _ if !root => {
                if name != "osm" {
                    return Err(ImportError::NotOsm(format!(
                        "the document is <{name}>, not <osm> (OSM XML)"
                    )));
                }
                root = true;
            }
            1 => open.begin(e, name, pass, at)?,
            2 => open.child(e, name, at)?,
            _ => {}
        }
        if empty {
            open.ended(depth, take);
        } else {
            depth += 1;
        }
    }
    if !root {
        return Err(ImportError::NotOsm(
            "no <osm> element: the file holds no OSM XML".into(),
        ));
    }
    if depth > 0 {
        return Err(ImportError::NotOsm(format!(
            "the file ends before </osm> (at byte {}): it is cut off",
            xml.buffer_position()
        )));
    }
    Ok(())
}
