//! A radio cell's publisher count and a vehicle that died without cleaning up.
//!
//! iceoryx2's scans for dead nodes on every service open are off (`config::ipc::run_config`),
//! so a killed process's publisher stays registered until someone cleans it up.
//! `Transport::counted_publisher` must then clean up and count again before it reports a cell
//! over its limit. The dead vehicle is this test binary re-run as a child (selected by an
//! environment variable) and killed with SIGKILL.

use std::io::{BufRead, BufReader, Read};
use std::process::{Command, Stdio};

use config::transport::Transport;

const CHILD_ENV: &str = "URBAN_SWARM_DEAD_PUBLISHER_RUN";
const ROOT_ENV: &str = "URBAN_SWARM_DEAD_PUBLISHER_ROOT";

/// The child: a publisher in cell (0, 0), kept until the parent kills the process.
fn publish_and_wait(run: &str, root: &str) {
    let transport = Transport::join(run, root, 4, "agent-1").expect("join");
    let topic = transport.names().radio_cell(0, 0);
    let (_publisher, count) = transport
        .counted_publisher(&topic, usize::MAX)
        .expect("publisher");
    assert_eq!(count, 1);
    println!("URBAN_SWARM_PUBLISHER_READY");
    let mut rest = Vec::new();
    let _ = std::io::stdin().read_to_end(&mut rest);
}

#[test]
fn a_dead_vehicles_publisher_is_cleaned_up_before_a_cell_counts_as_full() {
    if let Ok(run) = std::env::var(CHILD_ENV) {
        publish_and_wait(&run, &std::env::var(ROOT_ENV).expect("root"));
        return;
    }
    let run = format!("deadpub-{}", std::process::id());
    let root = format!("{}/urban-swarm-test-{run}/", std::env::temp_dir().display());
    std::fs::create_dir_all(&root).expect("root dir");
    let _cleanup = RemoveOnDrop(run.clone(), root.clone());

    let mut child = Command::new(std::env::current_exe().expect("test binary"))
        .args([
            "--exact",
            "a_dead_vehicles_publisher_is_cleaned_up_before_a_cell_counts_as_full",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &run)
        .env(ROOT_ENV, &root)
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

    let transport = Transport::join(&run, &root, 4, "agent-2").expect("join");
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

/// Removes the run's shared memory and iceoryx2 root even when an assertion fails.
struct RemoveOnDrop(String, String);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = config::ipc::remove_run_files(&self.0, &self.1);
        let _ = std::fs::remove_dir_all(&self.1);
    }
}
