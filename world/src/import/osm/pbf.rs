//! OSM PBF, streamed block by block with `osmpbf`.

use std::path::Path;

use super::{Element, Pass};
use crate::import::ImportError;

/// Streams an OSM PBF file, handing on the elements `pass` looks at.
pub(super) fn scan_pbf(path: &Path, pass: Pass, take: &mut dyn FnMut(Element)) -> Result<(), ImportError> {
    let reader = osmpbf::ElementReader::from_path(path).map_err(|e| ImportError::Read(e.to_string()))?;
    // osmpbf unwraps a few values it reads (an unknown member type, say): a malformed block
    // must be a refusal in one line, not a panic, so one is caught and said as such, with the
    // default hook's report silenced for the scan.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let scanned = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        scan_pbf_elements(reader, pass, take)
    }));
    std::panic::set_hook(hook);
    scanned.unwrap_or_else(|_| {
        Err(ImportError::NotOsm(
            "not a readable OSM PBF file: a block holds values the format does not allow".into(),
        ))
    })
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
            (Pass::Nodes, Pbf::Node(n)) => take(Element::Node {
                id: n.id(),
                lat_e7: n.decimicro_lat(),
                lon_e7: n.decimicro_lon(),
            }),
            (Pass::Nodes, Pbf::DenseNode(n)) => take(Element::Node {
                id: n.id(),
                lat_e7: n.decimicro_lat(),
                lon_e7: n.decimicro_lon(),
            }),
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
