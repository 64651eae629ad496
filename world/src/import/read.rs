//! Streams a GeoJSON file's building polygons: one feature in memory at a time, so the memory an
//! import needs is bounded by its largest feature and the buildings it keeps, not by the file.

use std::cell::RefCell;
use std::fmt;
use std::io::Read;

use geo::{Coord, LineString, Polygon};
use geojson::{Feature, GeometryValue, JsonObject, JsonValue};
use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};

use super::height::{HeightFrom, feature_height};
use super::{ImportError, ImportOptions, MAX_FEATURE_VERTICES};

/// One building feature as read: its polygons in longitude and latitude (degrees).
pub(super) struct RawBuilding {
    /// How the feature is named in messages: "feature 17 (way/12345)".
    pub label: String,
    /// A name for the scenario: the feature's id, else its index.
    pub name: String,
    /// The feature's polygons: x = longitude, y = latitude (degrees) as read, east and north
    /// (m) once projected.
    pub polygons: Vec<Polygon<f64>>,
    /// Roof height (m) and where it came from.
    pub height_m: f64,
    pub height_from: HeightFrom,
}

/// What the reader saw besides the buildings it handed on.
#[derive(Debug, Default, Clone, PartialEq)]
pub(super) struct ReadCounts {
    pub features: usize,
    /// Features without a geometry, or with points or lines only.
    pub not_polygons: usize,
    /// Lines for the user: heights that could not be read, and what was used instead.
    pub warnings: Vec<String>,
    /// The first building that could not be made and why (OpenStreetMap: an open way, a node
    /// or member the file lacks), for the refusal when none can.
    pub first_skipped: Option<String>,
}

/// Reads every feature of `reader` (a FeatureCollection, a Feature or a bare geometry) and hands
/// each building to `keep`, which may refuse the import by returning an error.
pub(super) fn read_buildings(
    reader: impl Read,
    options: &ImportOptions,
    keep: &mut dyn FnMut(RawBuilding) -> Result<(), ImportError>,
) -> Result<ReadCounts, ImportError> {
    let state = RefCell::new(ReaderState {
        options,
        keep,
        counts: ReadCounts::default(),
        failure: None,
    });
    let mut de = serde_json::Deserializer::from_reader(reader);
    let outcome = TopLevel { state: &state }
        .deserialize(&mut de)
        .and_then(|()| de.end());
    let mut state = state.into_inner();
    if let Some(failure) = state.failure.take() {
        return Err(failure);
    }
    outcome.map_err(|e| not_json(&e))?;
    Ok(state.counts)
}

fn not_json(e: &serde_json::Error) -> ImportError {
    use serde_json::error::Category;
    match e.classify() {
        Category::Io => ImportError::Read(e.to_string()),
        Category::Data => ImportError::NotGeoJson(e.to_string()),
        Category::Syntax | Category::Eof => ImportError::NotJson(e.to_string()),
    }
}

struct ReaderState<'a> {
    options: &'a ImportOptions,
    keep: &'a mut dyn FnMut(RawBuilding) -> Result<(), ImportError>,
    counts: ReadCounts,
    /// The import's own error, kept here while serde unwinds with a placeholder.
    failure: Option<ImportError>,
}

impl ReaderState<'_> {
    /// Takes one feature; `Err` stops the reading.
    fn feature(&mut self, value: JsonValue) -> Result<(), ()> {
        let index = self.counts.features;
        self.counts.features += 1;
        let outcome = match serde_json::from_value::<Feature>(value) {
            Ok(feature) => self.building(index, feature),
            Err(e) => Err(ImportError::Feature {
                label: format!("feature {index}"),
                reason: e.to_string(),
            }),
        };
        outcome.map_err(|e| self.failure = Some(e))
    }

    fn building(&mut self, index: usize, feature: Feature) -> Result<(), ImportError> {
        let id = feature.id.as_ref().map(|id| match id {
            geojson::feature::Id::String(s) => s.clone(),
            geojson::feature::Id::Number(n) => n.to_string(),
        });
        let id = id.or_else(|| osm_id(feature.properties.as_ref()));
        let label = match &id {
            Some(id) => format!("feature {index} ({id})"),
            None => format!("feature {index}"),
        };
        let polygons = match feature.geometry.as_ref().map(|g| &g.value) {
            Some(value) => polygons_of(value, &label)?,
            None => Vec::new(),
        };
        if polygons.is_empty() {
            self.counts.not_polygons += 1;
            return Ok(());
        }
        let (height_m, height_from, warning) = feature_height(feature.properties.as_ref(), self.options);
        if let Some(w) = warning {
            self.counts.warnings.push(format!("{label}: {w}"));
        }
        (self.keep)(RawBuilding {
            label,
            name: id.unwrap_or_else(|| format!("feature {index}")),
            polygons,
            height_m,
            height_from,
        })
    }
}

/// OpenStreetMap exports name the element in the properties.
fn osm_id(properties: Option<&JsonObject>) -> Option<String> {
    let p = properties?;
    ["@id", "osm_id", "id"].iter().find_map(|k| match p.get(*k)? {
        JsonValue::String(s) if !s.trim().is_empty() => Some(s.clone()),
        JsonValue::Number(n) => Some(n.to_string()),
        _ => None,
    })
}

/// The polygons of a geometry (inside a collection too); points and lines give none.
fn polygons_of(value: &GeometryValue, label: &str) -> Result<Vec<Polygon<f64>>, ImportError> {
    let mut out = Vec::new();
    let mut vertices = 0;
    collect(value, label, &mut out, &mut vertices)?;
    Ok(out)
}

fn collect(
    value: &GeometryValue,
    label: &str,
    out: &mut Vec<Polygon<f64>>,
    vertices: &mut usize,
) -> Result<(), ImportError> {
    match value {
        GeometryValue::Polygon { coordinates } => out.push(polygon(coordinates, label, vertices)?),
        GeometryValue::MultiPolygon { coordinates } => {
            for rings in coordinates {
                out.push(polygon(rings, label, vertices)?);
            }
        }
        GeometryValue::GeometryCollection { geometries } => {
            for g in geometries {
                collect(&g.value, label, out, vertices)?;
            }
        }
        _ => {}
    }
    Ok(())
}

fn polygon(
    rings: &[Vec<geojson::Position>],
    label: &str,
    vertices: &mut usize,
) -> Result<Polygon<f64>, ImportError> {
    let fail = |reason: String| ImportError::Feature {
        label: label.to_string(),
        reason,
    };
    let mut lines = Vec::with_capacity(rings.len());
    for (r, ring) in rings.iter().enumerate() {
        *vertices += ring.len();
        if *vertices > MAX_FEATURE_VERTICES {
            return Err(fail(format!(
                "more than {MAX_FEATURE_VERTICES} vertices; simplify it first (e.g. ogr2ogr -simplify 0.5)"
            )));
        }
        let mut coords = Vec::with_capacity(ring.len());
        for (k, position) in ring.iter().enumerate() {
            let [lon, lat, ..] = position.as_slice() else {
                return Err(fail(format!(
                    "ring {r} position {k} has {} number(s): a position is [longitude, latitude]",
                    position.len()
                )));
            };
            let (lon, lat) = (*lon, *lat);
            if !(lon.is_finite()
                && lat.is_finite()
                && (-180.0..=180.0).contains(&lon)
                && (-90.0..=90.0).contains(&lat))
            {
                return Err(fail(format!(
                    "ring {r} position {k} is [{lon}, {lat}]: not a longitude and latitude in degrees (GeoJSON is WGS 84)"
                )));
            }
            coords.push(Coord { x: lon, y: lat });
        }
        lines.push(LineString::new(coords));
    }
    let mut lines = lines.into_iter();
    let Some(exterior) = lines.next() else {
        return Err(fail("a polygon without rings".into()));
    };
    Ok(Polygon::new(exterior, lines.collect()))
}

/// The document: a FeatureCollection's features are streamed, anything else is small enough
/// to hold.
struct TopLevel<'s, 'a> {
    state: &'s RefCell<ReaderState<'a>>,
}

impl<'de> DeserializeSeed<'de> for TopLevel<'_, '_> {
    type Value = ();

    fn deserialize<D: de::Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for TopLevel<'_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a GeoJSON object (FeatureCollection, Feature or geometry)")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let mut kind: Option<String> = None;
        let mut rest = JsonObject::new();
        let mut streamed = false;
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "type" => kind = Some(map.next_value()?),
                "features" => {
                    map.next_value_seed(Features { state: self.state })?;
                    streamed = true;
                }
                // Metadata a FeatureCollection may carry; a Feature's own keys are small.
                _ => {
                    let value: JsonValue = map.next_value()?;
                    rest.insert(key, value);
                }
            }
        }
        let kind = kind.ok_or_else(|| de::Error::custom("no \"type\" member: not GeoJSON"))?;
        match kind.as_str() {
            "FeatureCollection" if streamed => Ok(()),
            "FeatureCollection" => Err(de::Error::custom("a FeatureCollection without \"features\"")),
            _ if streamed => Err(de::Error::custom(format!(
                "a \"{kind}\" object with \"features\": only a FeatureCollection has them"
            ))),
            "Feature" => {
                rest.insert("type".into(), JsonValue::String(kind));
                self.one(JsonValue::Object(rest))
            }
            "Point" | "MultiPoint" | "LineString" | "MultiLineString" | "Polygon" | "MultiPolygon"
            | "GeometryCollection" => {
                rest.insert("type".into(), JsonValue::String(kind));
                let mut feature = JsonObject::new();
                feature.insert("type".into(), "Feature".into());
                feature.insert("geometry".into(), JsonValue::Object(rest));
                feature.insert("properties".into(), JsonValue::Null);
                self.one(JsonValue::Object(feature))
            }
            other => Err(de::Error::custom(format!(
                "type \"{other}\" is not a GeoJSON FeatureCollection, Feature or geometry"
            ))),
        }
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Err(de::Error::custom("the document is an array: not GeoJSON"))
    }

    fn visit_str<E: de::Error>(self, _: &str) -> Result<(), E> {
        Err(E::custom("the document is a string: not GeoJSON"))
    }

    fn visit_f64<E: de::Error>(self, _: f64) -> Result<(), E> {
        Err(E::custom("the document is a number: not GeoJSON"))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<(), E> {
        self.visit_f64(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<(), E> {
        self.visit_f64(v as f64)
    }

    fn visit_bool<E: de::Error>(self, _: bool) -> Result<(), E> {
        Err(E::custom("the document is a boolean: not GeoJSON"))
    }

    fn visit_unit<E: de::Error>(self) -> Result<(), E> {
        Err(E::custom("the document is null: not GeoJSON"))
    }
}

impl TopLevel<'_, '_> {
    fn one<E: de::Error>(self, feature: JsonValue) -> Result<(), E> {
        self.state
            .borrow_mut()
            .feature(feature)
            .map_err(|()| E::custom("import stopped"))
    }
}

/// The `features` array, one element at a time.
struct Features<'s, 'a> {
    state: &'s RefCell<ReaderState<'a>>,
}

impl<'de> DeserializeSeed<'de> for Features<'_, '_> {
    type Value = ();

    fn deserialize<D: de::Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        deserializer.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for Features<'_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of features")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        while let Some(value) = seq.next_element::<JsonValue>()? {
            self.state
                .borrow_mut()
                .feature(value)
                .map_err(|()| de::Error::custom("import stopped"))?;
        }
        Ok(())
    }
}
