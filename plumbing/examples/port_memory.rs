//! What an agent's radio ports reserve, by swarm size: one process opens a vehicle's radio (one
//! publisher in its cell, subscribers on the nine cells around it) in a run sized for N agents
//! and prints how much private memory (`RssAnon`) and how many bytes of heap that took.
//!
//!   cargo run --release -p config --example port_memory -- [AGENTS...] [--cell-capacity D] [--wall]
//!
//! Sized for lockstep (what `scripts/study/scaling.sh` flies), or for wall mode with `--wall`.
//!
//! No other process joins, so what it prints is what iceoryx2 reserves for the ports a
//! service allows, before any connection (docs/PERFORMANCE.md, "Memory per agent").

// The one counting allocator of the examples, beside config's brief_memory.
#[path = "../../config/examples/common/counting.rs"]
mod counting;

use config::ipc::{RunLimits, remove_run_files};
use config::scenario::ClockMode;
use plumbing::transport::Transport;

#[global_allocator]
static ALLOCATOR: counting::Counting = counting::Counting;

/// This process's `RssAnon` in kB.
fn rss_anon_kb() -> usize {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("RssAnon:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut capacity = 73;
    if let Some(i) = args.iter().position(|a| a == "--cell-capacity") {
        let Some(value) = args.get(i + 1).and_then(|v| v.parse().ok()) else {
            eprintln!("error: --cell-capacity needs a number of vehicles");
            std::process::exit(2);
        };
        capacity = value;
        args.drain(i..=i + 1);
    }
    let clock = match args.iter().position(|a| a == "--wall") {
        Some(i) => {
            args.remove(i);
            ClockMode::Wall
        }
        None => ClockMode::Lockstep,
    };
    let sizes: Vec<usize> = if args.is_empty() {
        vec![16, 64, 256, 1024]
    } else {
        match args.iter().map(|a| a.parse()).collect() {
            Ok(sizes) => sizes,
            Err(_) => {
                eprintln!("error: agents must be whole numbers, got {args:?}");
                std::process::exit(2);
            }
        }
    };
    println!(
        "agents,cell_capacity,radio_publishers,radio_subscribers,radio_heap_kb,radio_rss_anon_kb,events_heap_kb,events_rss_anon_kb,world_heap_kb,world_rss_anon_kb"
    );
    for agents in sizes {
        let run = format!("portmem-{}-{agents}", std::process::id());
        let root = format!("{}/urban-swarm-{run}/", std::env::temp_dir().display());
        if let Err(e) = std::fs::create_dir_all(&root) {
            eprintln!("error: cannot create {root}: {e}");
            std::process::exit(1);
        }
        let limits = RunLimits::for_run(agents, capacity, clock);
        let result = measure(&run, &root, limits);
        let _ = remove_run_files(&run, &root);
        let _ = std::fs::remove_dir_all(&root);
        match result {
            Ok(t) => println!(
                "{agents},{capacity},{},{},{},{},{},{},{},{}",
                limits.radio_publishers,
                limits.radio_subscribers,
                t.radio.0 / 1024,
                t.radio.1,
                t.events.0 / 1024,
                t.events.1,
                t.world.0 / 1024,
                t.world.1
            ),
            Err(e) => {
                eprintln!("error: {agents} agents: {e}");
                std::process::exit(1);
            }
        }
    }
}

/// Heap bytes and `RssAnon` kB taken since `before`.
fn taken_since(before: (usize, usize)) -> (usize, usize) {
    (
        counting::held().saturating_sub(before.0),
        rss_anon_kb().saturating_sub(before.1),
    )
}

/// The heap and `RssAnon` now.
fn now() -> (usize, usize) {
    (counting::held(), rss_anon_kb())
}

/// Heap bytes and `RssAnon` kB that one vehicle's ports took in a run with `limits`: its radio
/// (one publisher in its cell, subscribers on the nine around it), its event ports (clock
/// listener, report notifier) and its world topics (clock, uplink, sensor, brief, orders).
fn measure(run: &str, root: &str, limits: RunLimits) -> Result<Taken, Box<dyn std::error::Error>> {
    let transport = Transport::join_with(run, root, limits, "agent-0")?;
    let names = transport.names();
    let before = now();
    let (publisher, _) = transport.counted_publisher(&names.radio_cell(0, 0), usize::MAX)?;
    let mut subscribers = Vec::new();
    for k in 0..9 {
        subscribers.push(transport.subscriber(&names.radio_cell(k % 3 - 1, k / 3 - 1))?);
    }
    let radio = taken_since(before);
    let before = now();
    let listener = transport.listener(&names.clock_event())?;
    let notifier = transport.notifier(&names.report_event())?;
    let events = taken_since(before);
    let before = now();
    let clock = transport.subscriber(&names.clock())?;
    let uplink = transport.publisher(&names.uplink())?;
    let sensor = transport.subscriber(&names.sensor(0))?;
    let brief = transport.blob_subscriber(&names.brief())?;
    let orders = transport.blob_subscriber(&names.orders(0))?;
    let world = taken_since(before);
    drop((subscribers, publisher, listener, notifier));
    drop((clock, uplink, sensor, brief, orders));
    Ok(Taken { radio, events, world })
}

/// What each group of ports took: (heap bytes, `RssAnon` kB).
struct Taken {
    radio: (usize, usize),
    events: (usize, usize),
    world: (usize, usize),
}
