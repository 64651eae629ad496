//! OSM PBF, streamed block by block with `osmpbf`.

use std::path::Path;

use super::{Element, Pass};
use crate::import::ImportError;

/// Streams an OSM PBF file, handing on the elements `pass` looks at.
pub(super) fn scan_pbf(path: &Path, pass: Pass, take: &mut dyn FnMut(Element)) -> Result<(), ImportError> {
    let reader = osmpbf::ElementReader::from_path(path).map_err(|e| ImportError::Read(e.to_string()))?;
    // osmpbf unwraps a few values it reads (an unknown member type, say): a malformed block
    // must be a refusal in one line, not a panic, so one is caught and said as such. The
    // default hook's report is silenced on this thread only, for the scan.
    quiet_panics_hook();
    QUIET.with(|q| q.set(true));
    let scanned = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        scan_pbf_elements(reader, pass, take)
    }));
    QUIET.with(|q| q.set(false));
    scanned.unwrap_or_else(|_| {
        Err(ImportError::NotOsm(
            "not a readable OSM PBF file: a block holds values the format does not allow".into(),
        ))
    })
}

thread_local! {
    /// Whether this thread is scanning a PBF file, whose panics are caught and said otherwise.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Installs, once a process, a panic hook that stays silent on a thread scanning a PBF file
/// and reports as before on every other.
fn quiet_panics_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let before = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(std::cell::Cell::get) {
                before(info);
            }
        }));
    });
}

/// A node's place as the scan hands it on: OpenStreetMap's 1e-7 degrees, refused outside
/// ±90° and ±180° (osmpbf's conversion does not check).
fn node(id: i64, lat_e7: i32, lon_e7: i32) -> Result<(i64, i32, i32), ImportError> {
    if lat_e7.unsigned_abs() > 900_000_000 || lon_e7.unsigned_abs() > 1_800_000_000 {
        return Err(ImportError::Feature {
            label: format!("node/{id}"),
            reason: format!(
                "lat {} lon {} is not within ±90° and ±180°",
                f64::from(lat_e7) * 1e-7,
                f64::from(lon_e7) * 1e-7
            ),
        });
    }
    Ok((id, lat_e7, lon_e7))
}

fn scan_pbf_elements(
    reader: osmpbf::ElementReader<std::io::BufReader<std::fs::File>>,
    pass: Pass,
    take: &mut dyn FnMut(Element),
) -> Result<(), ImportError> {
    use osmpbf::{Element as Pbf, RelMemberType};
    let mut refs = Vec::new();
    let mut ways = Vec::new();
    let mut tags: Vec<(String, String)> = Vec::new();
    let mut failure = None;
    let outcome = reader.for_each(|element| {
        if failure.is_some() {
            return;
        }
        match (pass, element) {
            (Pass::Nodes, Pbf::Node(n)) => match node(n.id(), n.decimicro_lat(), n.decimicro_lon()) {
                Ok((id, lat_e7, lon_e7)) => take(Element::Node { id, lat_e7, lon_e7 }),
                Err(e) => failure = Some(e),
            },
            (Pass::Nodes, Pbf::DenseNode(n)) => match node(n.id(), n.decimicro_lat(), n.decimicro_lon()) {
                Ok((id, lat_e7, lon_e7)) => take(Element::Node { id, lat_e7, lon_e7 }),
                Err(e) => failure = Some(e),
            },
            (Pass::Ways, Pbf::Way(w)) => {
                refs.clear();
                refs.extend(w.refs());
                tags.clear();
                tags.extend(w.tags().map(|(k, v)| (k.to_string(), v.to_string())));
                take(Element::Way {
                    id: w.id(),
                    refs: &refs,
                    tags: &tags,
                });
            }
            (Pass::Relations, Pbf::Relation(r)) => {
                ways.clear();
                for m in r.members() {
                    if m.member_type == RelMemberType::Way {
                        match m.role() {
                            Ok(role) => ways.push((m.member_id, role == "inner")),
                            Err(e) => {
                                failure = Some(ImportError::Feature {
                                    label: format!("relation/{}", r.id()),
                                    reason: format!("a member's role cannot be read: {e}"),
                                });
                                return;
                            }
                        }
                    }
                }
                tags.clear();
                tags.extend(r.tags().map(|(k, v)| (k.to_string(), v.to_string())));
                take(Element::Relation {
                    id: r.id(),
                    ways: &ways,
                    tags: &tags,
                });
            }
            _ => {}
        }
    });
    if let Some(f) = failure {
        return Err(f);
    }
    outcome.map_err(|e| ImportError::NotOsm(format!("not a readable OSM PBF file: {e}")))
}
