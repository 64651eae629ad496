//! Cost of one referee tick for sixteen vehicles (120 pairs, 16 building clearances):
//! `cargo bench -p world --bench referee_tick`.

use std::path::PathBuf;

use config::Map;
use config::wire::TelemetrySample;
use criterion::{Criterion, criterion_group, criterion_main};
use world::referee::{Referee, RefereeSettings};

fn tick(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let scenario = config::load_scenario(&path).expect("fort_benning.toml loads");
    let map = Map::from_spec(&scenario.map);
    let mut referee = Referee::new(&scenario, &map, RefereeSettings::default());
    // Sixteen vehicles spread over the village's streets at 4 m.
    let samples: Vec<TelemetrySample> = (0..16u32)
        .map(|id| {
            let p = [10.0 + 12.0 * id as f64, 100.0 + (id % 3) as f64 * 3.0, 4.0];
            TelemetrySample {
                tick: 0,
                time_s: 0.0,
                position_m: p,
                velocity_mps: [0.0; 3],
                attitude_rad: [0.0; 3],
                reference_m: p,
                id,
                mode: 0,
                safety: 0,
                reserved: 0,
            }
        })
        .collect();
    c.bench_function("referee_tick_16_vehicles", |b| {
        b.iter(|| referee.observe_tick(&samples))
    });
}

criterion_group!(benches, tick);
criterion_main!(benches);
