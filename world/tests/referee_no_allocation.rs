//! The referee allocates nothing per tick once built (no events happening): a counting
//! global allocator, alone in this test binary, watches 1000 ticks of 16 vehicles.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;

use config::Map;
use config::wire::TelemetrySample;
use world::referee::{Referee, RefereeSettings};

/// Counts the allocations of the current thread: the test harness's own thread may allocate
/// while the test runs (under load it can), and that is not the referee.
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards every call to the system allocator unchanged; counting only touches a
// const-initialised thread-local `Cell`, which itself never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        // SAFETY: same layout contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn a_thousand_ticks_of_sixteen_vehicles_allocate_nothing() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    let scenario = config::load_scenario(&path).expect("scenario loads");
    let map = Map::from_spec(&scenario.map);
    let mut referee = Referee::new(&scenario, &map, RefereeSettings::default());
    // The formation flying east at 5 m/s, 10 m apart, for 100 m (still west of the town).
    let mut samples: Vec<TelemetrySample> = (0..16)
        .map(|id| {
            let start = scenario.start_state(id);
            TelemetrySample {
                tick: 0,
                time_s: 0.0,
                position_m: start.position_m,
                velocity_mps: start.velocity_mps,
                attitude_rad: [0.0; 3],
                reference_m: start.position_m,
                id,
                mode: 0,
                safety: 0,
                reserved: 0,
            }
        })
        .collect();
    let before = ALLOCATIONS.with(Cell::get);
    for k in 1..=1000u64 {
        for s in samples.iter_mut() {
            s.tick = k;
            s.time_s = k as f64 * 0.02;
            s.position_m[0] += 0.1;
            s.reference_m = s.position_m;
        }
        referee.observe_tick(&samples);
    }
    let after = ALLOCATIONS.with(Cell::get);
    assert_eq!(after - before, 0, "allocations during 1000 ticks");
    let summary = referee.summary();
    assert_eq!(summary.vehicle_collisions, 0);
    assert!(referee.events().is_empty());
    assert!((summary.min_separation_m - 10.0).abs() < 1e-9);
}
