//! A radio cell's publishers, the clock event's listeners, and a vehicle that died without
//! cleaning up.
//!
//! iceoryx2's scans for dead nodes on every service open are off (`config::ipc::run_config`),
//! so a killed process's port stays registered until someone cleans it up. The transport must
//! then clean up before it reports a cell over its limit, and before it gives up on a service
//! with no room left, for pub/sub and event ports alike. The dead vehicle is this test binary
//! re-run as a child (selected by an environment variable) and killed with SIGKILL.

use std::io::{BufRead, BufReader, Read};
use std::process::{Command, Stdio};

use config::ipc::RunLimits;
use plumbing::transport::Transport;

const CHILD_ENV: &str = "URBAN_SWARM_DEAD_PUBLISHER_RUN";
const ROOT_ENV: &str = "URBAN_SWARM_DEAD_PUBLISHER_ROOT";
const ROOM_ENV: &str = "URBAN_SWARM_DEAD_PUBLISHER_ROOM";
/// Set in the child when it is to hold a clock-event listener instead of a radio publisher.
const LISTENER_ENV: &str = "URBAN_SWARM_DEAD_LISTENER";

/// The run's limits: `room` publishers per radio cell, and `room` ports on each side of an
/// event service.
fn limits(room: usize) -> RunLimits {
    RunLimits {
        radio_publishers: room,
        max_event_ports: room,
        ..RunLimits::for_agents(4)
    }
}

/// In the child: publishes in cell (0, 0) until the parent kills the process. Returns false
/// in the parent, which goes on with the test.
fn child_publishes() -> bool {
    let Ok(run) = std::env::var(CHILD_ENV) else {
        return false;
    };
    let root = std::env::var(ROOT_ENV).expect("root");
    let room = std::env::var(ROOM_ENV).expect("room").parse().expect("room");
    let transport = Transport::join_with(&run, &root, limits(room), "agent-1").expect("join");
    if std::env::var(LISTENER_ENV).is_ok() {
        let _listener = transport
            .listener(&transport.names().clock_event())
            .expect("listener");
        println!("URBAN_SWARM_PUBLISHER_READY");
        let mut rest = Vec::new();
        let _ = std::io::stdin().read_to_end(&mut rest);
        return true;
    }
    let topic = transport.names().radio_cell(0, 0);
    let (_publisher, count) = transport
        .counted_publisher(&topic, usize::MAX)
        .expect("publisher");
    assert_eq!(count, 1);
    println!("URBAN_SWARM_PUBLISHER_READY");
    let mut rest = Vec::new();
    let _ = std::io::stdin().read_to_end(&mut rest);
    true
}

/// A run whose cell (0, 0) holds the publisher of a vehicle killed with SIGKILL, and the
/// guard that removes the run; `test` is the test this binary re-runs as the child, with
/// `room` publishers per cell.
fn run_with_dead_publisher(test: &str, room: usize) -> (String, String, RemoveOnDrop) {
    run_with_dead_port(test, room, false)
}

/// [`run_with_dead_publisher`], the dead vehicle holding a clock-event listener if `listener`.
fn run_with_dead_port(test: &str, room: usize, listener: bool) -> (String, String, RemoveOnDrop) {
    let run = format!("deadpub-{}-{room}-{listener}", std::process::id());
    let root = format!("{}/urban-swarm-test-{run}/", std::env::temp_dir().display());
    std::fs::create_dir_all(&root).expect("root dir");
    let cleanup = RemoveOnDrop(run.clone(), root.clone());
    let mut command = Command::new(std::env::current_exe().expect("test binary"));
    command
        .args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, &run)
        .env(ROOT_ENV, &root)
        .env(ROOM_ENV, room.to_string());
    if listener {
        command.env(LISTENER_ENV, "1");
    }
    let mut child = command
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn publisher process");
    let ready = BufReader::new(child.stdout.take().expect("child stdout"))
        .lines()
        .map_while(Result::ok)
        .any(|l| l.contains("URBAN_SWARM_PUBLISHER_READY"));
    child.kill().expect("SIGKILL the publisher process");
    let status = child.wait().expect("wait publisher");
    assert!(ready, "publisher process ended before it published: {status}");
    (run, root, cleanup)
}

/// The test this binary re-runs as the child.
const TEST: &str = "a_dead_vehicles_publisher_neither_counts_nor_keeps_its_place";

// One test, its two cases in turn: run side by side in one process, each spawning a child,
// they disturbed each other's dead-node detection (1 run in 3 failed).
#[test]
fn a_dead_vehicles_publisher_neither_counts_nor_keeps_its_place() {
    if child_publishes() {
        return;
    }
    {
        let (run, root, _cleanup) = run_with_dead_publisher(TEST, 20);
        let transport = Transport::join_with(&run, &root, limits(20), "agent-2").expect("join");
        let topic = transport.names().radio_cell(0, 0);
        // Opening the cell leaves the dead publisher registered: two publishers.
        let (_first, count) = transport
            .counted_publisher(&topic, usize::MAX)
            .expect("publisher");
        assert_eq!(count, 2, "the dead vehicle's publisher is still registered");
        // Over the limit, the dead one is removed and the live ones counted again.
        let (_second, count) = transport.counted_publisher(&topic, 2).expect("publisher");
        assert_eq!(count, 2, "this process's two publishers, the dead one cleaned up");
    }
    {
        let (run, root, _cleanup) = run_with_dead_publisher(TEST, 1);
        let transport = Transport::join_with(&run, &root, limits(1), "agent-2").expect("join");
        let topic = transport.names().radio_cell(0, 0);
        // The cell has room for one publisher, which the dead vehicle still holds.
        let (_publisher, count) = transport
            .counted_publisher(&topic, usize::MAX)
            .expect("the dead vehicle's place is freed");
        assert_eq!(count, 1, "only this process's publisher");
    }
    // The clock event has room for one listener, which the dead vehicle still holds.
    let (run, root, _cleanup) = run_with_dead_port(TEST, 1, true);
    let transport = Transport::join_with(&run, &root, limits(1), "agent-2").expect("join");
    transport
        .listener(&transport.names().clock_event())
        .expect("the dead vehicle's listener place is freed");
}

/// Removes the run's shared memory and iceoryx2 root even when an assertion fails.
struct RemoveOnDrop(String, String);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = config::ipc::remove_run_files(&self.0, &self.1);
        let _ = std::fs::remove_dir_all(&self.1);
    }
}
