//! Wall time of planning all sixteen Fort Benning vehicles (`plan_scenario`), lattice cache
//! included: `cargo bench -p world --bench plan_fort_benning`.

use std::path::PathBuf;
use std::time::Duration;

use config::Map;
use criterion::{Criterion, criterion_group, criterion_main};

fn plan(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let scenario = config::load_scenario(&path).expect("fort_benning.toml loads");
    let map = Map::from_spec(&scenario.map);
    let mut group = c.benchmark_group("planner");
    group.sample_size(20).measurement_time(Duration::from_secs(5));
    group.bench_function("plan_scenario_fort_benning_16", |b| {
        b.iter(|| world::planner::plan_scenario(&scenario, &map).expect("plans"))
    });
    group.finish();
}

criterion_group!(benches, plan);
criterion_main!(benches);
