//! A process that joins a run with smaller limits than the run's (the rogue's probe, which
//! reads the brief to learn the swarm size) must not create the brief before the world does:
//! a service keeps the limits of its creator, and the world could not open it.

use iceoryx2::port::update_connections::UpdateConnections;
use plumbing::transport::{Transport, receive_latest_blob, send_blob};

/// Removes a run's shared memory and root when dropped, so a failed assertion leaves nothing.
struct RemoveRunOnDrop(String, String);

impl Drop for RemoveRunOnDrop {
    fn drop(&mut self) {
        let _ = config::ipc::remove_run_files(&self.0, &self.1);
    }
}

#[test]
fn a_probe_never_creates_the_brief_and_reads_it_once_the_world_has() {
    let run = format!("probe-{}", std::process::id());
    let root = format!("{}/urban-swarm-test-{run}/", std::env::temp_dir().display());
    let _cleanup = RemoveRunOnDrop(run.clone(), root.clone());

    let probe = Transport::join(&run, &root, 1, "probe").expect("probe joins");
    let brief = probe.names().brief();
    assert!(
        probe.existing_blob_subscriber(&brief).expect("open").is_none(),
        "no brief before the world publishes one"
    );

    // The world of a 16-vehicle swarm creates the brief after the probe looked.
    let world = Transport::join(&run, &root, 16, "world").expect("world joins");
    let publisher = world
        .blob_publisher(&brief, 8)
        .expect("the world creates the brief with its own limits");
    send_blob(&publisher, b"{\"v\":1}").expect("publish the brief");

    let subscriber = probe
        .existing_blob_subscriber(&brief)
        .expect("open")
        .expect("the probe now finds the brief");
    // A publisher hands its history to subscribers that arrived after its last send.
    publisher.update_connections().expect("deliver history");
    let bytes = receive_latest_blob(&subscriber)
        .expect("receive")
        .expect("the brief is kept for late joiners");
    assert_eq!(bytes, b"{\"v\":1}");
}
