//! What an agent's brief costs on the heap, by scenario: the scenario decoded from the JSON the
//! world sends, then the map built from it, its buildings then dropped from the scenario, as
//! `agent::runtime::link` does (`config::Map::take_from`).
//!
//!   cargo run --release -p config --example brief_memory -- SCENARIO.toml...
//!
//! Prints, per scenario, the brief's JSON size, the heap the decoded scenario takes, what the
//! agent holds once the map is built (the scenario without its buildings, and the map with its
//! index) and the most held on the way (docs/PERFORMANCE.md, "Memory per agent").

use std::path::Path;

#[path = "common/counting.rs"]
mod counting;

#[global_allocator]
static ALLOCATOR: counting::Counting = counting::Counting;

fn kb(bytes: usize) -> f64 {
    bytes as f64 / 1024.0
}

fn main() {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    if paths.is_empty() {
        eprintln!("error: name at least one scenario file");
        std::process::exit(2);
    }
    println!("scenario,buildings,vehicles,json_kb,decoded_kb,held_kb,peak_kb");
    for path in paths {
        let scenario = match config::load::load_scenario(Path::new(&path)) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        };
        let (buildings, vehicles) = (scenario.map.buildings.len(), scenario.vehicles.count);
        let json = match serde_json::to_vec(&scenario) {
            Ok(json) => json,
            Err(e) => {
                eprintln!("error: {path}: cannot encode the brief: {e}");
                std::process::exit(1);
            }
        };
        drop(scenario);
        let base = counting::held();
        counting::reset_peak();
        let mut brief: config::Scenario = match serde_json::from_slice(&json) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: {path}: cannot decode the brief: {e}");
                std::process::exit(1);
            }
        };
        let decoded = counting::held() - base;
        let map = config::Map::take_from(&mut brief.map);
        let held = counting::held() - base;
        let peak = counting::peak() - base;
        println!(
            "{path},{buildings},{vehicles},{:.0},{:.0},{:.0},{:.0}",
            kb(json.len()),
            kb(decoded),
            kb(held),
            kb(peak)
        );
        drop((map, brief));
    }
}
