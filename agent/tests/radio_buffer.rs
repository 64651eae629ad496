//! A radio subscriber sized for lockstep holds [`LOCKSTEP_RADIO_BUFFER`] broadcasts of a sender:
//! a reader that falls further behind loses the oldest, and the link counts it as lost rather
//! than dropping it silently. Real iceoryx2 services, in one process.

use std::path::Path;

use agent::radio::link::RadioLink;
use config::ipc::{LOCKSTEP_RADIO_BUFFER, RunLimits, remove_run_files};
use config::scenario::{ClockMode, Scenario};
use config::wire::VehicleState;
use nalgebra::Vector3;
use plumbing::transport::Transport;

/// Removes a test run's shared memory and root when the test ends, passed or not.
struct RemoveOnDrop(String, String);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = remove_run_files(&self.0, &self.1);
        let _ = std::fs::remove_dir_all(&self.1);
    }
}

fn scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    config::load::load_scenario(&path).expect("the shipped scenario loads")
}

/// Vehicle `id`'s state at `tick`, hovering at `p`.
fn hovering(s: &Scenario, id: u32, tick: u64, p: Vector3<f64>) -> VehicleState {
    let time_s = tick as f64 * f64::from(s.clock.tick_ms) / 1000.0;
    VehicleState::plain(id, tick, time_s, p.into(), [0.0; 3])
}

/// Vehicle 1 broadcasts `sent` times, one broadcast period apart, before vehicle 0 reads; returns
/// vehicle 0's counters after it read everything.
fn read_after(sent: u64, case: &str) -> agent::radio::link::RadioCounters {
    let s = scenario();
    let run = format!("radiobuf-{}-{case}", std::process::id());
    let root = format!("{}/urban-swarm-test-{run}/", std::env::temp_dir().display());
    std::fs::create_dir_all(&root).expect("root");
    let _guard = RemoveOnDrop(run.clone(), root.clone());
    let limits = RunLimits::for_run(
        s.vehicles.count as usize,
        s.radio_cell_capacity() as usize,
        ClockMode::Lockstep,
    );
    assert_eq!(limits.radio_buffer, LOCKSTEP_RADIO_BUFFER);
    let transport = Transport::join_with(&run, &root, limits, "agent-0").expect("join");
    let p = Vector3::new(s.map.min_m[0] + 5.0, s.map.min_m[1] + 5.0, 10.0);
    let mut reader = RadioLink::open(&transport, 0, &s, p).expect("reader's radio");
    let mut sender =
        RadioLink::open(&transport, 1, &s, p + Vector3::new(2.0, 0.0, 0.0)).expect("sender's radio");
    let every = s.broadcast_every_ticks();
    for k in 1..=sent {
        sender
            .broadcast(hovering(&s, 1, k * every, p + Vector3::new(2.0, 0.0, 0.0)))
            .expect("broadcast");
    }
    let mut heard = 0;
    reader.deliver(sent * every + 1, p, |_| heard += 1);
    assert_eq!(
        reader.counters.rejected.iter().sum::<u32>(),
        0,
        "{:?}",
        reader.counters
    );
    assert_eq!(heard, reader.counters.received);
    reader.counters
}

#[test]
fn a_reader_two_broadcasts_behind_loses_nothing() {
    // What lockstep allows: the last broadcast of the window before and this window's.
    let c = read_after(2, "two");
    assert_eq!((c.received, c.lost), (2, 0), "{c:?}");
}

#[test]
fn a_reader_further_behind_than_its_buffer_counts_the_loss() {
    let c = read_after(LOCKSTEP_RADIO_BUFFER as u64 + 3, "over");
    // The newest buffer-full arrive, and the overflow shows.
    assert_eq!(c.received, LOCKSTEP_RADIO_BUFFER as u32, "{c:?}");
    assert_eq!(c.lost, 1, "{c:?}");
}
