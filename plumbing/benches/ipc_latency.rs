//! One-way IPC latency publisher → subscriber across two processes, as ping-pong round trip / 2.
//!
//! Two measurements, taken the same way on the same machine:
//! - `transport`: our `VehicleState` (152 bytes: state, intent, next corridor mouth) through `plumbing::transport::Transport` ports of
//!   kind `Radio`, sent with `send_copy` and read with `receive()` exactly as the agents do;
//! - `raw`: iceoryx2's floor, a raw publish-subscribe of a 48-byte `#[repr(C)]` payload with
//!   iceoryx2's default service settings (only prefix and root changed, to isolate the run).
//!
//! The bench re-executes itself as the peer process (selected by `IPC_LATENCY_PEER`), which
//! echoes every ping back on a second service. Both sides busy-wait. Run with
//! `cargo bench -p config --bench ipc_latency`; `IPC_LATENCY_ROUNDS` overrides the 100 000
//! measured round trips.

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use config::ipc::remove_run_files;
use config::wire::VehicleState;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use plumbing::transport::{Pub, Sub, Transport};

const PEER_ENV: &str = "IPC_LATENCY_PEER";
const RUN_ENV: &str = "IPC_LATENCY_RUN";
const ROOT_ENV: &str = "IPC_LATENCY_ROOT";
const WARMUP_ROUNDS: u64 = 10_000;
const DEFAULT_ROUNDS: u64 = 100_000;
/// The sequence number that tells the peer to exit.
const STOP: u64 = u64::MAX;
/// A side gives up when its partner is silent this long.
const SILENCE: Duration = Duration::from_secs(10);

/// The 48-byte payload of the raw iceoryx2 floor measurement.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("urban_swarm_bench::Payload48")]
struct Payload48 {
    sequence: u64,
    data: [u64; 5],
}

type Result<T> = std::result::Result<T, String>;

fn fail(what: &str, e: impl std::fmt::Debug) -> String {
    format!("{what}: {e:?}")
}

/// A message the ping-pong can carry: a sequence number in a fixed-size payload.
trait Message: Copy + std::fmt::Debug + ZeroCopySend + 'static {
    fn with_sequence(sequence: u64) -> Self;
    fn sequence(&self) -> u64;
}

impl Message for VehicleState {
    fn with_sequence(sequence: u64) -> Self {
        VehicleState {
            sequence,
            ..VehicleState::plain(1, sequence, 0.02, [1.0, 2.0, 3.0], [10.0, 0.0, 0.0])
        }
    }
    fn sequence(&self) -> u64 {
        self.sequence
    }
}

impl Message for Payload48 {
    fn with_sequence(sequence: u64) -> Self {
        Payload48 {
            sequence,
            data: [sequence; 5],
        }
    }
    fn sequence(&self) -> u64 {
        self.sequence
    }
}

/// Which ports a side of the ping-pong uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Transport,
    Raw,
}

impl Mode {
    fn tag(self) -> &'static str {
        match self {
            Mode::Transport => "transport",
            Mode::Raw => "raw",
        }
    }
    fn from_tag(tag: &str) -> Option<Mode> {
        match tag {
            "transport" => Some(Mode::Transport),
            "raw" => Some(Mode::Raw),
            _ => None,
        }
    }
}

/// One side's ports: it sends on `out` and reads `inp`.
struct Ends<T: Message> {
    out: Publisher<ipc::Service, T, ()>,
    inp: Subscriber<ipc::Service, T, ()>,
}

impl<T: Message> Ends<T> {
    fn send(&self, sequence: u64) -> Result<()> {
        self.out
            .send_copy(T::with_sequence(sequence))
            .map(|_| ())
            .map_err(|e| fail("send", e))
    }

    /// Busy-waits for a message whose sequence is at least `min`; returns its sequence.
    fn wait_for(&self, min: u64) -> Result<u64> {
        let mut spins = 0u32;
        let mut since = None;
        loop {
            while let Some(sample) = self.inp.receive().map_err(|e| fail("receive", e))? {
                let s = (*sample).sequence();
                if s >= min {
                    return Ok(s);
                }
            }
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(4096) {
                let start = *since.get_or_insert_with(Instant::now);
                if start.elapsed() > SILENCE {
                    return Err(format!("no message with sequence ≥ {min} for {SILENCE:?}"));
                }
            }
            std::hint::spin_loop();
        }
    }
}

/// Our ports, as the agents open them: radio cells (0, 0) for pings, (1, 0) for pongs.
fn transport_ends(transport: &Transport, leader: bool) -> Result<Ends<VehicleState>> {
    let names = transport.names();
    let (ping, pong) = (names.radio_cell(0, 0), names.radio_cell(1, 0));
    let (out, inp) = if leader { (ping, pong) } else { (pong, ping) };
    let out: Pub<VehicleState> = transport.publisher(&out).map_err(|e| e.to_string())?;
    let inp: Sub<VehicleState> = transport.subscriber(&inp).map_err(|e| e.to_string())?;
    Ok(Ends { out, inp })
}

/// iceoryx2 with its default configuration, except the run's own prefix and root.
fn raw_node(run: &str, root: &str) -> Result<Node<ipc::Service>> {
    let mut config = iceoryx2::config::Config::default();
    config.global.prefix = FileName::new(format!("us_{run}_").as_bytes()).map_err(|e| fail("prefix", e))?;
    config
        .global
        .set_root_path(&Path::new(root.as_bytes()).map_err(|e| fail("root", e))?);
    NodeBuilder::new()
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| fail("node", e))
}

fn raw_ends(node: &Node<ipc::Service>, leader: bool) -> Result<Ends<Payload48>> {
    let open = |name: &str| {
        let name = ServiceName::new(name).map_err(|e| fail("service name", e))?;
        node.service_builder(&name)
            .publish_subscribe::<Payload48>()
            .open_or_create()
            .map_err(|e| fail("service", e))
    };
    let (ping, pong) = (open("bench/ping")?, open("bench/pong")?);
    let (out, inp) = if leader { (ping, pong) } else { (pong, ping) };
    Ok(Ends {
        out: out
            .publisher_builder()
            .create()
            .map_err(|e| fail("publisher", e))?,
        inp: inp
            .subscriber_builder()
            .create()
            .map_err(|e| fail("subscriber", e))?,
    })
}

/// The peer: echo every ping's sequence until `STOP`.
fn echo<T: Message>(ends: &Ends<T>) -> Result<()> {
    let mut next = 0;
    loop {
        let s = ends.wait_for(next)?;
        ends.send(s)?;
        if s == STOP {
            return Ok(());
        }
        next = s + 1;
    }
}

/// The leader: connect, warm up, then time `rounds` round trips; returns one-way times (ns).
fn ping<T: Message>(ends: &Ends<T>, rounds: u64) -> Result<Vec<u64>> {
    // Handshake: ping 0 until the peer's ports are connected and it echoes.
    let deadline = Instant::now() + SILENCE;
    'connect: loop {
        ends.send(0)?;
        let until = Instant::now() + Duration::from_millis(2);
        while Instant::now() < until {
            if let Some(sample) = ends.inp.receive().map_err(|e| fail("receive", e))?
                && (*sample).sequence() == 0
            {
                break 'connect;
            }
        }
        if Instant::now() > deadline {
            return Err("peer never answered".into());
        }
    }
    std::thread::sleep(Duration::from_millis(20));
    while ends.inp.receive().map_err(|e| fail("receive", e))?.is_some() {}
    let mut one_way = Vec::with_capacity(rounds as usize);
    for (round, sequence) in (0..WARMUP_ROUNDS + rounds).zip(1..) {
        let start = Instant::now();
        ends.send(sequence)?;
        ends.wait_for(sequence)?;
        let rtt = start.elapsed().as_nanos() as u64;
        if round >= WARMUP_ROUNDS {
            one_way.push(rtt / 2);
        }
    }
    ends.send(STOP)?;
    ends.wait_for(STOP)?;
    Ok(one_way)
}

fn run_peer(mode: Mode) -> Result<()> {
    let run = std::env::var(RUN_ENV).map_err(|e| fail(RUN_ENV, e))?;
    let root = std::env::var(ROOT_ENV).map_err(|e| fail(ROOT_ENV, e))?;
    match mode {
        Mode::Transport => {
            let transport = Transport::join(&run, &root, 2, "bench-peer").map_err(|e| e.to_string())?;
            echo(&transport_ends(&transport, false)?)
        }
        Mode::Raw => {
            let node = raw_node(&run, &root)?;
            echo(&raw_ends(&node, false)?)
        }
    }
}

fn spawn_peer(mode: Mode, run: &str, root: &str) -> Result<Child> {
    let exe = std::env::current_exe().map_err(|e| fail("bench binary", e))?;
    Command::new(exe)
        .env(PEER_ENV, mode.tag())
        .env(RUN_ENV, run)
        .env(ROOT_ENV, root)
        .spawn()
        .map_err(|e| fail("spawn peer", e))
}

fn lead(mode: Mode, run: &str, root: &str, rounds: u64) -> Result<Vec<u64>> {
    let mut peer = spawn_peer(mode, run, root)?;
    let result = match mode {
        Mode::Transport => Transport::join(run, root, 2, "bench-leader")
            .map_err(|e| e.to_string())
            .and_then(|t| ping(&transport_ends(&t, true)?, rounds)),
        Mode::Raw => raw_node(run, root).and_then(|node| ping(&raw_ends(&node, true)?, rounds)),
    };
    if result.is_err() {
        let _ = peer.kill();
    }
    let status = peer.wait().map_err(|e| fail("wait peer", e))?;
    let one_way = result?;
    if !status.success() {
        return Err(format!("peer failed: {status}"));
    }
    Ok(one_way)
}

/// One measurement in its own run (prefix and root), cleaned afterwards whatever happened.
fn measure(mode: Mode, rounds: u64) -> Result<Vec<u64>> {
    let run = format!("ipcbench-{}-{}", std::process::id(), mode.tag());
    let root = format!("{}/urban-swarm-{run}/", std::env::temp_dir().display());
    let result = lead(mode, &run, &root, rounds);
    remove_run_files(&run, &root).map_err(|e| fail("clean run", e))?;
    result
}

/// p50, p99 and max of `ns`, in µs.
fn percentiles(ns: &mut [u64]) -> (f64, f64, f64) {
    ns.sort_unstable();
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize] as f64 / 1000.0;
    (at(0.5), at(0.99), at(1.0))
}

fn main() {
    if let Ok(tag) = std::env::var(PEER_ENV) {
        let outcome = Mode::from_tag(&tag)
            .ok_or_else(|| format!("unknown {PEER_ENV} '{tag}'"))
            .and_then(run_peer);
        if let Err(e) = outcome {
            eprintln!("ipc_latency peer: {e}");
            std::process::exit(1);
        }
        return;
    }
    // `cargo test --benches` runs bench binaries with no `--bench`: skip the measurement.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let rounds = std::env::var("IPC_LATENCY_ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(DEFAULT_ROUNDS)
        .max(1);
    println!(
        "ipc_latency: one-way = round trip / 2, {rounds} round trips after {WARMUP_ROUNDS} warm-up, busy wait, two processes"
    );
    let mut p50s = Vec::new();
    let ours = format!(
        "Transport, VehicleState ({} bytes), Radio kind",
        std::mem::size_of::<VehicleState>()
    );
    for (mode, what) in [
        (Mode::Raw, "iceoryx2 raw, 48-byte payload, default settings"),
        (Mode::Transport, ours.as_str()),
    ] {
        match measure(mode, rounds) {
            Ok(mut ns) => {
                let (p50, p99, max) = percentiles(&mut ns);
                println!("{what:<50} p50 {p50:7.3} µs   p99 {p99:7.3} µs   max {max:9.3} µs");
                p50s.push((p50, p99));
            }
            Err(e) => {
                eprintln!("ipc_latency {}: {e}", mode.tag());
                std::process::exit(1);
            }
        }
    }
    if let [(raw50, raw99), (ours50, ours99)] = p50s[..] {
        println!(
            "ratio Transport / raw: p50 {:.2}×, p99 {:.2}×",
            ours50 / raw50,
            ours99 / raw99
        );
    }
}
