//! Fuzzing the scenario loader: arbitrary bytes and mutated scenario files never panic; they
//! load, or fail with one line naming the file.
//!
//! By default a few thousand cases run with the test suite. For a long campaign set
//! `URBAN_SWARM_FUZZ_SECONDS` (docs/RELIABILITY.md):
//!
//! ```text
//! URBAN_SWARM_FUZZ_SECONDS=600 cargo test --release -p config --test fuzz_loader -- --nocapture
//! ```

use std::path::Path;
use std::time::{Duration, Instant};

use config::{Map, ScenarioError, load_scenario, parse_scenario};
use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

const FORT_BENNING: &str = include_str!("../scenarios/fort_benning.toml");
const FOUR_UAVS: &str = include_str!("../../tests/scenarios/four_uavs.toml");

/// Values a mutation writes in place of a number: edge cases of every kind a field can get.
const ODD_VALUES: [&str; 24] = [
    "0",
    "-0.0",
    "-1",
    "1",
    "0.001",
    "1e-300",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "18446744073709551615",
    "99999999999999999999",
    "-9223372036854775808",
    "4294967296",
    "\"text\"",
    "[]",
    "[1.0]",
    "[1.0, 2.0, 3.0, 4.0]",
    "true",
    "{}",
    "[[1.0, 2.0]]",
    "1_000",
    "0x10",
];

/// One edit of a scenario's text.
#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    ReplaceNumber(usize, usize),
    RandomNumber(usize, f64),
    Truncate(usize),
    Insert(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        3 => (any::<usize>(), 0..ODD_VALUES.len()).prop_map(|(a, b)| Mutation::ReplaceNumber(a, b)),
        3 => (any::<usize>(), any::<f64>()).prop_map(|(a, v)| Mutation::RandomNumber(a, v)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), "[\\[\\]=\",.a-z0-9 \n#{}-]{0,12}").prop_map(|(a, s)| Mutation::Insert(a, s)),
    ]
}

/// Byte ranges of the numbers in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut k = 0;
    while k < bytes.len() {
        let starts = bytes[k].is_ascii_digit()
            || (bytes[k] == b'-' && bytes.get(k + 1).is_some_and(u8::is_ascii_digit));
        if starts && (k == 0 || !bytes[k - 1].is_ascii_alphanumeric() && bytes[k - 1] != b'_') {
            let start = k;
            k += 1;
            while k < bytes.len() && (bytes[k].is_ascii_digit() || b".eE+-_".contains(&bytes[k])) {
                k += 1;
            }
            spans.push((start, k));
        } else {
            k += 1;
        }
    }
    spans
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    let n = lines.len().max(1);
    let replace_number = |at: usize, value: &str| {
        let spans = numbers(text);
        if spans.is_empty() {
            return text.to_string();
        }
        let (a, b) = spans[at % spans.len()];
        format!("{}{value}{}", &text[..a], &text[b..])
    };
    match m {
        Mutation::DeleteLine(at) => {
            if !lines.is_empty() {
                lines.remove(at % n);
            }
            lines.join("\n")
        }
        Mutation::DuplicateLine(at) => {
            if !lines.is_empty() {
                let line = lines[at % n];
                lines.insert(at % n, line);
            }
            lines.join("\n")
        }
        Mutation::SwapLines(a, b) => {
            if !lines.is_empty() {
                lines.swap(a % n, b % n);
            }
            lines.join("\n")
        }
        Mutation::ReplaceNumber(at, v) => replace_number(*at, ODD_VALUES[*v]),
        Mutation::RandomNumber(at, v) => replace_number(*at, &format!("{v:?}")),
        Mutation::Truncate(at) => {
            let mut cut = at % (text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
        Mutation::Insert(at, s) => {
            let mut at = at % (text.len() + 1);
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            format!("{}{s}{}", &text[..at], &text[at..])
        }
    }
}

/// What a user of the loader relies on: an error is one line naming the file; a scenario
/// that loads builds its map and answers queries.
fn judge(result: Result<config::Scenario, ScenarioError>, path: &Path) -> Result<(), TestCaseError> {
    match result {
        Err(e) => {
            let line = e.to_string();
            prop_assert!(!line.contains('\n'), "a multi-line error: {line:?}");
            prop_assert!(
                line.starts_with(&path.display().to_string()),
                "the error does not name the file: {line}"
            );
        }
        Ok(s) => {
            let map = Map::from_spec(&s.map);
            let mid = Vector3::from(s.map.min_m).lerp(&Vector3::from(s.map.max_m), 0.5);
            let _ = map.building_at(mid);
            let _ = map.clearance(mid, 10.0);
            let _ = map.tallest_roof_m();
        }
    }
    Ok(())
}

/// Runs `cases` cases of each strategy, or as many as fit in the campaign's time.
fn campaign(name: &str, run: impl Fn(&mut TestRunner) -> Result<(), String>) {
    let budget = std::env::var("URBAN_SWARM_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .map(Duration::from_secs_f64);
    let start = Instant::now();
    let mut batches = 0u64;
    loop {
        let mut seed = [0u8; 32];
        seed[..8].copy_from_slice(&batches.to_le_bytes());
        seed[8..8 + name.len().min(24)].copy_from_slice(&name.as_bytes()[..name.len().min(24)]);
        let config = Config {
            cases: 1000,
            failure_persistence: None,
            ..Config::default()
        };
        let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed));
        if let Err(e) = run(&mut runner) {
            panic!("{name}, batch {batches}: {e}");
        }
        batches += 1;
        if budget.is_none_or(|b| start.elapsed() >= b) {
            break;
        }
    }
    eprintln!(
        "{name}: {} cases in {:.1} s, no panic",
        batches * 1000,
        start.elapsed().as_secs_f64()
    );
}

#[test]
fn mutated_scenario_files_never_panic_the_loader() {
    let path = Path::new("mutated.toml");
    campaign("mutated", |runner| {
        let strategy = (any::<bool>(), proptest::collection::vec(mutation(), 1..6));
        runner
            .run(&strategy, |(big, edits)| {
                let mut text = if big { FORT_BENNING } else { FOUR_UAVS }.to_string();
                for m in &edits {
                    text = apply(&text, m);
                }
                judge(parse_scenario(&text, path), path)
            })
            .map_err(|e| e.to_string())
    });
}

#[test]
fn arbitrary_bytes_never_panic_the_loader() {
    let dir = std::env::temp_dir().join(format!("urban-swarm-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("bytes.toml");
    campaign("bytes", |runner| {
        runner
            .run(&proptest::collection::vec(any::<u8>(), 0..2048), |bytes| {
                std::fs::write(&path, &bytes).expect("write case");
                judge(load_scenario(&path), &path)
            })
            .map_err(|e| e.to_string())
    });
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_mutator_reaches_validation_not_only_the_parser() {
    // A campaign that only ever made syntax errors would prove little about validation.
    let path = Path::new("mutated.toml");
    let semantic = (0..200)
        .filter(|&k| {
            let text = apply(FOUR_UAVS, &Mutation::ReplaceNumber(k * 7, k % ODD_VALUES.len()));
            matches!(parse_scenario(&text, path), Err(ScenarioError::Invalid { .. }))
        })
        .count();
    assert!(semantic > 20, "only {semantic} of 200 edits reached validation");
}
