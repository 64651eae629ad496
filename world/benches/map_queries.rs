//! Throughput of the `config::Map` queries the planner, the referee and the replanner's wall
//! term make, on Fort Benning at points spread over the village (0–20 m up).
//!
//! `cargo bench -p world --bench map_queries`; each iteration runs 1000 queries, so
//! queries/s = 1000 / (time per iteration).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use config::Map;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector3;

const QUERIES: usize = 1000;

fn fort_benning_map() -> Map {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let scenario = config::load_scenario(&path).expect("fort_benning.toml loads");
    Map::from_spec(&scenario.map)
}

/// Deterministic points over the village (a linear congruential generator, fixed seed).
fn village_points() -> Vec<Vector3<f64>> {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..QUERIES)
        .map(|_| Vector3::new(-10.0 + 220.0 * next(), -10.0 + 220.0 * next(), 20.0 * next()))
        .collect()
}

fn map_queries(c: &mut Criterion) {
    let map = fort_benning_map();
    let points = village_points();
    let mut group = c.benchmark_group("map");
    group.throughput(Throughput::Elements(QUERIES as u64));
    group
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    group.bench_function("building_at", |b| {
        b.iter(|| {
            points
                .iter()
                .filter(|&&p| map.building_at(black_box(p)).is_some())
                .count()
        })
    });
    group.bench_function("clearance_1.7m", |b| {
        b.iter(|| {
            points
                .iter()
                .filter_map(|&p| map.clearance(black_box(p), 1.7))
                .count()
        })
    });
    group.bench_function("clearance_30m", |b| {
        b.iter(|| {
            points
                .iter()
                .filter_map(|&p| map.clearance(black_box(p), 30.0))
                .count()
        })
    });
    group.bench_function("for_each_surface_within_30m", |b| {
        b.iter(|| {
            let mut seen = 0usize;
            for &p in &points {
                map.for_each_surface_within(black_box(p), 30.0, |_| seen += 1);
            }
            seen
        })
    });
    group.finish();
}

criterion_group!(benches, map_queries);
criterion_main!(benches);
