//! A run's `summary.json` as a plain-text table for the terminal.

use std::fmt::Write as _;

use serde_json::Value;

/// How a row of the table shows its keys' values.
enum Format {
    /// A count, printed as an integer.
    Count,
    /// A number with this many decimals and a unit.
    Number(usize, &'static str),
    /// Text or a flag, as it is.
    Plain,
}

/// Rows of the table: label, JSON pointers of the values (joined by " / "), format.
const ROWS: [(&str, &[&str], Format); 46] = [
    ("scenario", &["/scenario"], Format::Plain),
    ("seed", &["/seed"], Format::Count),
    ("clock", &["/clock"], Format::Plain),
    ("broadcast period", &["/broadcast_ms"], Format::Number(0, "ms")),
    ("sensing range", &["/sensing_m"], Format::Number(1, "m")),
    ("agents", &["/agents"], Format::Count),
    ("arrived", &["/arrived"], Format::Count),
    ("lost", &["/lost"], Format::Count),
    ("cells covered", &["/cells_covered"], Format::Count),
    ("vehicle collisions", &["/vehicle_collisions"], Format::Count),
    ("building collisions", &["/building_collisions"], Format::Count),
    ("ground collisions", &["/ground_collisions"], Format::Count),
    ("conflicts (< σ_min)", &["/conflicts"], Format::Count),
    ("min separation", &["/min_separation_m"], Format::Number(2, "m")),
    (
        "min building clearance",
        &["/min_building_clearance_m"],
        Format::Number(2, "m"),
    ),
    ("min altitude", &["/min_altitude_m"], Format::Number(2, "m")),
    ("obstacle collisions", &["/obstacle_collisions"], Format::Count),
    (
        "min threat clearance",
        &["/min_threat_clearance_m"],
        Format::Number(2, "m"),
    ),
    ("replans (obstacles, stuck)", &["/replans"], Format::Count),
    ("mission time", &["/mission_time_s"], Format::Number(2, "s")),
    (
        "mob mouths / entries",
        &["/mob/corridor_mouths", "/mob/entries"],
        Format::Count,
    ),
    (
        "mob inversions / pushed",
        &["/mob/inversions", "/mob/pushed_away"],
        Format::Count,
    ),
    (
        "mob time lost at mouths",
        &["/mob/time_lost_s"],
        Format::Number(2, "s"),
    ),
    ("mob stop-and-go", &["/mob/stop_and_go"], Format::Count),
    (
        "tracking error mean / max",
        &["/tracking_error_mean_m", "/tracking_error_max_m"],
        Format::Number(2, "m"),
    ),
    (
        "MPC solve p50 / p99 / max",
        &["/mpc_solve_ms/p50", "/mpc_solve_ms/p99", "/mpc_solve_ms/max"],
        Format::Number(2, "ms"),
    ),
    (
        "MPC CPU p50 / p99 / max",
        &[
            "/mpc_solve_cpu_ms/p50",
            "/mpc_solve_cpu_ms/p99",
            "/mpc_solve_cpu_ms/max",
        ],
        Format::Number(2, "ms"),
    ),
    (
        "MPC iters p50 / p99 / max",
        &[
            "/mpc_iterations/p50",
            "/mpc_iterations/p99",
            "/mpc_iterations/max",
        ],
        Format::Count,
    ),
    ("MPC iters mean", &["/mpc_iterations/mean"], Format::Number(1, "")),
    (
        "MPC converged / capped",
        &["/mpc_solves/converged", "/mpc_solves/iteration_cap"],
        Format::Count,
    ),
    (
        "MPC out of time / stalled",
        &["/mpc_solves/time_budget", "/mpc_solves/stalled"],
        Format::Count,
    ),
    ("safety interventions", &["/safety_interventions"], Format::Count),
    ("control steps", &["/control_steps"], Format::Count),
    (
        "safety per 1000 steps",
        &["/safety_interventions_per_1000_steps"],
        Format::Number(1, ""),
    ),
    (
        "safety walls/ground/nbrs",
        &[
            "/safety_causes/surfaces",
            "/safety_causes/ground",
            "/safety_causes/neighbours",
        ],
        Format::Count,
    ),
    (
        "messages sent / received",
        &["/messages/sent", "/messages/received"],
        Format::Count,
    ),
    (
        "messages out of range",
        &["/messages/out_of_range"],
        Format::Count,
    ),
    ("messages lost", &["/messages/lost"], Format::Count),
    ("messages rejected", &["/messages/rejected/total"], Format::Count),
    ("deadline misses", &["/deadline_misses"], Format::Count),
    (
        "loop lateness p99 / max",
        &["/loop_late_ms/p99", "/loop_late_ms/max"],
        Format::Number(2, "ms"),
    ),
    ("sim time", &["/sim_s"], Format::Number(2, "s")),
    ("clock windows", &["/clock_windows"], Format::Count),
    ("join time", &["/join_s"], Format::Number(2, "s")),
    ("wall time", &["/wall_s"], Format::Number(2, "s")),
    ("interrupted", &["/interrupted"], Format::Plain),
];

/// Placeholder for a missing or null figure.
const MISSING: &str = "—";

fn show(value: Option<&Value>, format: &Format) -> String {
    match (value, format) {
        (None | Some(Value::Null), _) => MISSING.to_string(),
        (Some(Value::String(s)), _) => s.clone(),
        (Some(Value::Bool(b)), _) => if *b { "yes" } else { "no" }.to_string(),
        (Some(Value::Number(n)), Format::Count) => match n.as_u64() {
            Some(u) => u.to_string(),
            None => n.as_f64().map_or_else(|| n.to_string(), |f| format!("{f:.0}")),
        },
        (Some(Value::Number(n)), Format::Number(decimals, _)) => match n.as_f64() {
            Some(f) => format!("{f:.decimals$}"),
            None => n.to_string(),
        },
        (Some(v), _) => v.to_string(),
    }
}

/// The rows of a run across hosts: what crossed, how long it took, and whether every host
/// answered and cleaned up at the end.
fn host_rows(h: &Value) -> Vec<(String, String)> {
    let n = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let w = &h["world_side"];
    let per_host: Vec<&Value> = h["per_host"]
        .as_array()
        .map(|a| a.iter().collect())
        .unwrap_or_default();
    let hosts = h["hosts"].as_u64().unwrap_or(0);
    let us = |v: &Value| {
        let x = n(v);
        if x.is_finite() {
            format!("{x:.0}")
        } else {
            MISSING.to_string()
        }
    };
    let mut rows = vec![
        (
            "across hosts".to_string(),
            format!(
                "{hosts} hosts; to the world {} messages in {} bundles ({:.1} kB), from it {} messages ({:.1} kB)",
                w["frames_in"],
                w["bundles_in"],
                n(&w["bytes_in"]) / 1e3,
                w["frames_out"],
                n(&w["bytes_out"]) / 1e3
            ),
        ),
        (
            "host link latency".to_string(),
            format!(
                "to the world p50 {} µs, p99 {} µs; to the hosts p50 {} µs",
                us(&w["latency_p50_us"]),
                us(&w["latency_p99_us"]),
                per_host
                    .iter()
                    .map(|p| us(&p["link"]["latency_p50_us"]))
                    .collect::<Vec<_>>()
                    .join("/")
            ),
        ),
    ];
    let answered = h["answered_at_end"].as_u64().unwrap_or(0);
    let left: u64 = per_host.iter().filter_map(|p| p["files_left"].as_u64()).sum();
    if answered < hosts || left > 0 {
        rows.push((
            "hosts at the end".to_string(),
            format!("{answered} of {hosts} answered; {left} shared-memory files left on them"),
        ));
    }
    rows
}

/// The summary as a two-column table, one figure per row; missing or null figures show as
/// "—" and keys the table does not know are listed at the end, so nothing is hidden.
pub fn summary_table(summary: &Value) -> String {
    let mut rows: Vec<(String, String)> = Vec::with_capacity(ROWS.len() + 2);
    for (label, pointers, format) in &ROWS {
        let values: Vec<String> = pointers
            .iter()
            .map(|p| show(summary.pointer(p), format))
            .collect();
        let mut text = values.join(" / ");
        if let Format::Number(_, unit) = format
            && !unit.is_empty()
            && values.iter().any(|v| v != MISSING)
        {
            let _ = write!(text, " {unit}");
        }
        rows.push((label.to_string(), text));
    }
    let speed_up = match (
        summary.pointer("/sim_s").and_then(Value::as_f64),
        summary.pointer("/wall_s").and_then(Value::as_f64),
    ) {
        (Some(sim), Some(wall)) if wall > 0.0 => format!("{:.2}× real time", sim / wall),
        _ => MISSING.to_string(),
    };
    rows.push(("sim / wall speed-up".into(), speed_up));
    if let Some(hosts) = summary.get(config::summary::HOSTS_KEY) {
        rows.extend(host_rows(hosts));
    }
    if let Some(object) = summary.as_object() {
        // serde_json's map iterates in key order (or file order with `preserve_order`): stable.
        for (key, value) in object {
            let known = ROWS
                .iter()
                .any(|(_, pointers, _)| pointers.iter().any(|p| p[1..].split('/').next() == Some(key)));
            if !known && key != config::summary::HOSTS_KEY {
                rows.push((key.clone(), show(Some(value), &Format::Plain)));
            }
        }
    }
    let width = rows.iter().map(|(l, _)| l.chars().count()).max().unwrap_or(0);
    let mut out = String::from("Run summary\n");
    for (label, value) in rows {
        let pad = width - label.chars().count();
        let _ = writeln!(out, "  {label}{}  {value}", " ".repeat(pad));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value column of the row labelled `label`.
    fn value<'a>(table: &'a str, label: &str) -> &'a str {
        let row = table
            .lines()
            .find(|l| l.trim_start().starts_with(label))
            .unwrap_or_else(|| panic!("no row '{label}' in\n{table}"));
        row.trim_start()[label.len()..].trim()
    }

    #[test]
    fn every_row_reads_a_key_of_the_summary_contract() {
        for (label, pointers, _) in ROWS.iter() {
            for p in pointers.iter() {
                let key = p.trim_start_matches('/').replace('/', "_");
                assert!(
                    config::summary::SUMMARY_KEYS.contains(&key.as_str()),
                    "row '{label}' reads {p}, which summary.json does not have"
                );
            }
        }
    }

    #[test]
    fn missing_and_null_figures_show_a_dash_and_no_unit() {
        let v: Value = serde_json::json!({"agents": 16, "min_separation_m": null});
        let t = summary_table(&v);
        assert_eq!(value(&t, "agents"), "16");
        assert_eq!(value(&t, "min separation"), "—");
        assert_eq!(value(&t, "MPC solve p50 / p99 / max"), "— / — / —");
        assert_eq!(value(&t, "sim / wall speed-up"), "—");
    }

    #[test]
    fn unknown_keys_are_listed_at_the_end() {
        let v: Value = serde_json::json!({"agents": 2, "new_figure": 3.5});
        let t = summary_table(&v);
        assert!(
            t.lines()
                .last()
                .is_some_and(|l| l.trim_start().starts_with("new_figure"))
        );
        assert_eq!(value(&t, "new_figure"), "3.5");
    }

    #[test]
    fn a_run_across_hosts_shows_what_crossed_and_a_host_that_did_not_answer() {
        let link = |p50: f64| serde_json::json!({"latency_p50_us": p50, "files_left": 0});
        let v: Value = serde_json::json!({"agents": 4, "hosts": {
            "hosts": 2, "answered_at_end": 1,
            "world_side": {"frames_in": 10, "bundles_in": 3, "bytes_in": 2500, "frames_out": 4,
                           "bytes_out": 1000, "latency_p50_us": 150.4, "latency_p99_us": 1999.6},
            "per_host": [{"host": "a", "files_left": 0, "link": link(120.0)}]}});
        let t = summary_table(&v);
        assert_eq!(
            value(&t, "across hosts"),
            "2 hosts; to the world 10 messages in 3 bundles (2.5 kB), from it 4 messages (1.0 kB)"
        );
        assert_eq!(
            value(&t, "host link latency"),
            "to the world p50 150 µs, p99 2000 µs; to the hosts p50 120 µs"
        );
        assert_eq!(
            value(&t, "hosts at the end"),
            "1 of 2 answered; 0 shared-memory files left on them"
        );
        assert!(!t.contains("world_side"), "no raw JSON row: {t}");
    }
}
