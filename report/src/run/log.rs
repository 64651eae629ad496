//! Reading a run's `flight.csv` and `events.csv` back (formats of `world::recorder`).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use super::ReportError;

/// All agents' positions at one telemetry tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Simulated time (s).
    pub time_s: f64,
    /// (vehicle id, position (m)), sorted by id.
    pub positions: Vec<(u32, [f64; 3])>,
}

impl Tick {
    /// Position of vehicle `id` at this tick, if it reported.
    pub fn position(&self, id: u32) -> Option<[f64; 3]> {
        self.positions
            .binary_search_by_key(&id, |(v, _)| *v)
            .ok()
            .map(|k| self.positions[k].1)
    }
}

/// The positions of `flight.csv`, by tick and by vehicle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlightLog {
    /// Ticks in time order; rows with the same `time_s` text form one tick.
    pub ticks: Vec<Tick>,
    /// Each vehicle's (time (s), position (m)) samples in time order.
    pub tracks: BTreeMap<u32, Vec<(f64, [f64; 3])>>,
    /// Where the safety filter changed a vehicle's command: (vehicle, position (m)), in file
    /// order (empty for a log without the `safety` column).
    pub interventions: Vec<(u32, [f64; 3])>,
}

/// One row of `events.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRow {
    /// Simulated time (s).
    pub time_s: f64,
    /// Kind name, e.g. `conflict` (see `world::events::EventKind::as_str`).
    pub kind: String,
    /// The vehicle it happened to.
    pub vehicle: u32,
    /// The other vehicle of a pair event.
    pub other: Option<u32>,
    /// The distance that triggered it (m).
    pub value_m: Option<f64>,
    /// Free text.
    pub detail: String,
}

fn read_text(path: &Path) -> Result<String, ReportError> {
    std::fs::read_to_string(path).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Index of every named column in the header line, or an error naming the missing one.
fn columns<const N: usize>(header: &str, names: [&str; N], path: &Path) -> Result<[usize; N], ReportError> {
    let fields: Vec<&str> = header.trim_end_matches('\r').split(',').collect();
    let mut out = [0; N];
    for (slot, name) in out.iter_mut().zip(names) {
        *slot = fields
            .iter()
            .position(|f| *f == name)
            .ok_or_else(|| ReportError::csv(path, 1, format!("header has no column '{name}'")))?;
    }
    Ok(out)
}

fn number<T: std::str::FromStr>(
    field: Option<&str>,
    name: &str,
    path: &Path,
    line: usize,
) -> Result<T, ReportError> {
    let text = field.ok_or_else(|| ReportError::csv(path, line, format!("missing field '{name}'")))?;
    text.trim()
        .parse()
        .map_err(|_| ReportError::csv(path, line, format!("'{text}' is not a valid {name}")))
}

impl FlightLog {
    /// Reads and parses `path` (a `flight.csv`).
    pub fn read(path: &Path) -> Result<FlightLog, ReportError> {
        FlightLog::parse(&read_text(path)?, path)
    }

    /// Parses the text of a `flight.csv`; `path` only names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<FlightLog, ReportError> {
        let mut lines = text.lines();
        let header = lines
            .next()
            .ok_or_else(|| ReportError::csv(path, 1, "empty file, expected a header".into()))?;
        let [c_t, c_id, c_x, c_y, c_z] = columns(header, ["time_s", "id", "x_m", "y_m", "z_m"], path)?;
        // Older logs have no `safety` column; they simply show no interventions.
        let c_safety = columns(header, ["safety"], path).ok().map(|[c]| c);
        let mut interventions = Vec::new();
        let mut ticks: Vec<Tick> = Vec::new();
        // Only looked up, never iterated, so its order does not reach the output.
        let mut tick_of: HashMap<String, usize> = HashMap::new();
        for (k, line) in lines.enumerate() {
            let line_no = k + 2;
            if line.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = line.trim_end_matches('\r').split(',').collect();
            let time_text = f.get(c_t).copied().unwrap_or("");
            let time_s: f64 = number(Some(time_text), "time_s", path, line_no)?;
            let id: u32 = number(f.get(c_id).copied(), "id", path, line_no)?;
            let p = [
                number(f.get(c_x).copied(), "x_m", path, line_no)?,
                number(f.get(c_y).copied(), "y_m", path, line_no)?,
                number(f.get(c_z).copied(), "z_m", path, line_no)?,
            ];
            if let Some(c) = c_safety {
                let acted: u32 = number(f.get(c).copied(), "safety", path, line_no)?;
                if acted != 0 {
                    interventions.push((id, p));
                }
            }
            let t = *tick_of.entry(time_text.to_string()).or_insert_with(|| {
                ticks.push(Tick {
                    time_s,
                    positions: Vec::new(),
                });
                ticks.len() - 1
            });
            ticks[t].positions.push((id, p));
        }
        ticks.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        let mut tracks: BTreeMap<u32, Vec<(f64, [f64; 3])>> = BTreeMap::new();
        for tick in &mut ticks {
            tick.positions.sort_by_key(|(id, _)| *id);
            // A vehicle sampled twice in one tick keeps its last row.
            tick.positions.dedup_by(|later, earlier| {
                if later.0 == earlier.0 {
                    earlier.1 = later.1;
                    true
                } else {
                    false
                }
            });
            for &(id, p) in &tick.positions {
                tracks.entry(id).or_default().push((tick.time_s, p));
            }
        }
        Ok(FlightLog {
            ticks,
            tracks,
            interventions,
        })
    }

    /// Index of the first tick at or after `time_s`.
    pub fn tick_at_or_after(&self, time_s: f64) -> usize {
        self.ticks.partition_point(|t| t.time_s < time_s - 1e-9)
    }
}

/// Splits one CSV line into fields, honouring double quotes as `world::recorder` writes them.
fn split_csv(line: &str) -> Vec<String> {
    let mut fields = Vec::new();
    let mut current = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                current.push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(std::mem::take(&mut current)),
            _ => current.push(c),
        }
    }
    fields.push(current);
    fields
}

/// Reads and parses `path` (an `events.csv`).
pub fn read_events(path: &Path) -> Result<Vec<EventRow>, ReportError> {
    parse_events(&read_text(path)?, path)
}

/// Parses the text of an `events.csv`; `path` only names the file in errors.
pub fn parse_events(text: &str, path: &Path) -> Result<Vec<EventRow>, ReportError> {
    let mut lines = text.lines();
    let header = lines
        .next()
        .ok_or_else(|| ReportError::csv(path, 1, "empty file, expected a header".into()))?;
    let [c_t, c_kind, c_v, c_o, c_val, c_det] = columns(
        header,
        ["time_s", "kind", "vehicle", "other", "value_m", "detail"],
        path,
    )?;
    let mut events = Vec::new();
    for (k, line) in lines.enumerate() {
        let line_no = k + 2;
        if line.trim().is_empty() {
            continue;
        }
        let f = split_csv(line.trim_end_matches('\r'));
        let field = |c: usize| f.get(c).map(String::as_str);
        let optional = |c: usize| field(c).filter(|s| !s.trim().is_empty());
        events.push(EventRow {
            time_s: number(field(c_t), "time_s", path, line_no)?,
            kind: field(c_kind).unwrap_or("").to_string(),
            vehicle: number(field(c_v), "vehicle", path, line_no)?,
            other: optional(c_o)
                .map(|s| number(Some(s), "other", path, line_no))
                .transpose()?,
            value_m: optional(c_val)
                .map(|s| number(Some(s), "value_m", path, line_no))
                .transpose()?,
            detail: field(c_det).unwrap_or("").to_string(),
        });
    }
    Ok(events)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flight_rows_group_into_ticks_by_time_text_and_sort_by_id() {
        let text = "time_s,id,x_m,y_m,z_m,mode\n0.0200,1,1,0,0,cruise\n0.0200,0,0,0,0,cruise\n0.0400,0,0,1,0,cruise\n";
        let log = FlightLog::parse(text, Path::new("flight.csv")).expect("parses");
        assert_eq!(log.ticks.len(), 2);
        assert_eq!(log.ticks[0].positions, vec![(0, [0.0; 3]), (1, [1.0, 0.0, 0.0])]);
        assert_eq!(log.tracks[&0].len(), 2);
        assert_eq!(log.tick_at_or_after(0.03), 1);
    }

    #[test]
    fn bad_flight_number_names_file_line_and_field() {
        let text = "time_s,id,x_m,y_m,z_m\n0.0,0,abc,0,0\n";
        let err = FlightLog::parse(text, Path::new("run/flight.csv")).expect_err("bad x");
        assert_eq!(err.to_string(), "run/flight.csv:2: 'abc' is not a valid x_m");
    }

    #[test]
    fn events_keep_quoted_details_and_empty_optionals() {
        let text = "time_s,kind,vehicle,other,value_m,detail\n1.5,conflict,3,7,3.2500,\n2.0,lost,4,,,\"no heartbeat, 3 s\"\n";
        let ev = parse_events(text, Path::new("events.csv")).expect("parses");
        assert_eq!(ev[0].other, Some(7));
        assert_eq!(ev[0].value_m, Some(3.25));
        assert_eq!(ev[1].other, None);
        assert_eq!(ev[1].detail, "no heartbeat, 3 s");
    }
}
