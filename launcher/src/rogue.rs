//! `swarm rogue`: a hostile process on the same machine that floods a live run's radio with
//! garbage states, to show that the agents' checks keep every one of them out.
//!
//! It joins the run like any process of the same user can (iceoryx2 0.10 has no access
//! control beyond file permissions), reads the scenario from the run's brief, and sends on
//! every radio cell of the map, in turn, one state of each kind the checks refuse: not
//! finite, a bad id, outside the map, too fast, in the wrong cell, a replay of a real
//! broadcast, a tick from the future. It stops when the run's clock says stop, when the run
//! is gone, or after `--seconds`.

use std::time::{Duration, Instant};

use config::Scenario;
use config::wire::{ClockCommand, ClockTick, REJECTION_KINDS, REJECTION_REASONS, VehicleState};
use plumbing::transport::{Pub, Sub, Transport, receive_latest_blob};

use crate::outcome::CliError;

/// Flags of `swarm rogue`.
#[derive(Debug, clap::Args)]
pub struct RogueFlags {
    /// The run to attack, when more than one is live.
    #[arg(long)]
    pub run: Option<String>,
    /// Rounds per second; each round sends one garbage state on every radio cell of the map.
    #[arg(long, default_value_t = 100.0)]
    pub rate_hz: f64,
    /// Stop after this long (s) even if the run goes on.
    #[arg(long, default_value_t = 600.0)]
    pub seconds: f64,
}

/// One radio cell under attack: a publisher for the garbage, a subscriber for real
/// broadcasts to replay.
struct Target {
    cell: (i32, i32),
    publisher: Pub<VehicleState>,
    listener: Sub<VehicleState>,
    heard: Option<VehicleState>,
}

/// Runs `swarm rogue`; prints how many garbage states of each kind it sent.
pub fn run(flags: &RogueFlags) -> Result<(), CliError> {
    check_flags(flags)?;
    let (run, root) = find_run(flags.run.as_deref())?;
    let failed = |e: plumbing::transport::TransportError| CliError {
        message: format!("run {run}: {e}"),
        code: 1,
    };
    let scenario = read_brief(&run, &root).map_err(|m| CliError { message: m, code: 1 })?;
    // Services the rogue is first to open get the run's limits, so they must be the swarm's.
    let transport = Transport::join_with(
        &run,
        &root,
        config::ipc::RunLimits::for_run(
            scenario.vehicles.count as usize,
            scenario.radio_cell_capacity() as usize,
            scenario.clock.mode,
        ),
        "rogue",
    )
    .map_err(failed)?;
    let clock: Sub<ClockTick> = transport.subscriber(&transport.names().clock()).map_err(failed)?;
    let mut targets = open_targets(&transport, &scenario).map_err(failed)?;
    println!(
        "rogue: attacking run {run} on {} radio cells at {} rounds/s",
        targets.len(),
        flags.rate_hz
    );
    let sent = attack(flags, &run, &scenario, &clock, &mut targets)?;
    let counts: Vec<String> = REJECTION_REASONS
        .iter()
        .zip(sent)
        .map(|(name, n)| format!("{name} {n}"))
        .collect();
    println!(
        "rogue: sent {} garbage states ({})",
        sent.iter().sum::<u64>(),
        counts.join(", ")
    );
    Ok(())
}

fn bad(message: String) -> CliError {
    CliError::bad_input(message)
}

/// The rate and duration must be positive (and the rate at most 10 kHz).
fn check_flags(flags: &RogueFlags) -> Result<(), CliError> {
    if !(flags.rate_hz.is_finite() && flags.rate_hz > 0.0 && flags.rate_hz <= 10_000.0) {
        return Err(bad(format!("--rate-hz {}: must be in (0, 10000]", flags.rate_hz)));
    }
    if !(flags.seconds.is_finite() && flags.seconds > 0.0) {
        return Err(bad(format!(
            "--seconds {}: must be greater than zero",
            flags.seconds
        )));
    }
    Ok(())
}

/// The live run to attack: the one named, or the only one running.
fn find_run(named: Option<&str>) -> Result<(String, String), CliError> {
    // A run named on the command line may be starting: its world creates the root a moment
    // after the launcher prints the run id.
    let patience = Instant::now() + Duration::from_secs(if named.is_some() { 10 } else { 0 });
    loop {
        match crate::faults::find_live_run(named) {
            Ok(found) => return Ok(found),
            Err(e) if Instant::now() >= patience => return Err(bad(e)),
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}

/// A publisher and a subscriber on every radio cell over the map.
fn open_targets(
    transport: &Transport,
    scenario: &Scenario,
) -> Result<Vec<Target>, plumbing::transport::TransportError> {
    let names = transport.names();
    let side_m = scenario.radio.sensing_range_m;
    let (min_m, max_m) = (scenario.map.min_m, scenario.map.max_m);
    let cells_x = (min_m[0] / side_m).floor() as i32..=(max_m[0] / side_m).floor() as i32;
    let cells_y = (min_m[1] / side_m).floor() as i32..=(max_m[1] / side_m).floor() as i32;
    let mut targets = Vec::new();
    for iy in cells_y {
        for ix in cells_x.clone() {
            let service = names.radio_cell(ix, iy);
            targets.push(Target {
                cell: (ix, iy),
                publisher: transport.publisher(&service)?,
                listener: transport.subscriber(&service)?,
                heard: None,
            });
        }
    }
    Ok(targets)
}

/// Sends one kind of garbage per round on every cell until the time is up, the run stops or
/// its launcher is gone; the states sent per kind.
fn attack(
    flags: &RogueFlags,
    run: &str,
    scenario: &Scenario,
    clock: &Sub<ClockTick>,
    targets: &mut [Target],
) -> Result<[u64; REJECTION_KINDS], CliError> {
    let tick_s = scenario.clock.tick_ms as f64 / 1000.0;
    let period = Duration::from_secs_f64(1.0 / flags.rate_hz);
    let start = Instant::now();
    let mut now_tick = 0u64;
    let mut sent = [0u64; REJECTION_KINDS];
    let mut round = 0u64;
    'attack: while start.elapsed().as_secs_f64() < flags.seconds {
        while let Some(t) = clock.receive().map_err(|e| bad(format!("clock: {e:?}")))? {
            if t.command == ClockCommand::Stop as u32 {
                break 'attack;
            }
            now_tick = now_tick.max(t.tick);
        }
        if crate::faults::launcher_pid(run).is_none_or(|pid| !crate::faults::process_alive(pid)) {
            break;
        }
        let kind = (round % REJECTION_KINDS as u64) as usize;
        let n = targets.len();
        for k in 0..n {
            while let Ok(Some(s)) = targets[k].listener.receive() {
                // Only a real broadcast makes a replay; our own garbage comes back here too.
                if s.header().publisher_id() != targets[k].publisher.id() {
                    targets[k].heard = Some(*s);
                }
            }
            let other = targets[(k + 1) % n].cell;
            let t = &targets[k];
            let Some(state) = garbage(kind, scenario, t.cell, other, now_tick, tick_s, t.heard) else {
                continue;
            };
            if t.publisher.send_copy(state).is_ok() {
                sent[kind] += 1;
            }
        }
        round += 1;
        std::thread::sleep(period);
    }
    Ok(sent)
}

/// The scenario of run `run`, from the brief the world publishes for its agents.
fn read_brief(run: &str, root: &str) -> Result<Scenario, String> {
    // Opening an existing service needs no more than the smallest limits; the probe only
    // opens, because a brief it created would carry a one-vehicle swarm's limits and the
    // world, starting a moment later, could not open it.
    let probe = Transport::join(run, root, 1, "rogue-probe").map_err(|e| format!("run {run}: {e}"))?;
    let deadline = Instant::now() + Duration::from_secs(10);
    let brief = loop {
        match probe.existing_blob_subscriber(&probe.names().brief()) {
            Ok(Some(brief)) => break brief,
            Ok(None) if Instant::now() <= deadline => std::thread::sleep(Duration::from_millis(20)),
            Ok(None) => return Err(format!("run {run}: no brief within 10 s (is its world running?)")),
            Err(e) => return Err(format!("run {run}: {e}")),
        }
    };
    loop {
        if let Some(bytes) = receive_latest_blob(&brief).map_err(|e| format!("run {run}: {e}"))? {
            return serde_json::from_slice(&bytes).map_err(|e| format!("run {run}: brief: {e}"));
        }
        if Instant::now() > deadline {
            return Err(format!("run {run}: no brief within 10 s (is its world running?)"));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A state of kind `kind` (an index of [`REJECTION_REASONS`]) for the service of `cell`;
/// everything but the one flaw is plausible, so that the flaw is what a check must catch.
/// `None` for a replay before any real broadcast was heard on the cell.
fn garbage(
    kind: usize,
    scenario: &Scenario,
    cell: (i32, i32),
    other: (i32, i32),
    now_tick: u64,
    tick_s: f64,
    heard: Option<VehicleState>,
) -> Option<VehicleState> {
    let side_m = scenario.radio.sensing_range_m;
    let centre = |(ix, iy): (i32, i32)| {
        let z = 0.5 * (scenario.map.min_m[2] + scenario.map.max_m[2]);
        let clamp = |v: f64, k: usize| v.clamp(scenario.map.min_m[k] + 0.1, scenario.map.max_m[k] - 0.1);
        [
            clamp((ix as f64 + 0.5) * side_m, 0),
            clamp((iy as f64 + 0.5) * side_m, 1),
            z,
        ]
    };
    let n = scenario.vehicles.count.max(1);
    let tick = now_tick;
    let id = (now_tick % n as u64) as u32;
    let mut s = VehicleState {
        sequence: u64::MAX / 2,
        ..VehicleState::plain(id, tick, tick as f64 * tick_s, centre(cell), [1.0, 0.0, 0.0])
    };
    match REJECTION_REASONS[kind] {
        "not_finite" => s.position_m[0] = f64::NAN,
        "bad_id" => s.id = n + 7,
        "outside_map" => s.position_m[2] = scenario.map.max_m[2] + 100.0,
        "too_fast" => s.velocity_mps = [10.0 * scenario.vehicles.max_speed_mps.max(1.0), 0.0, 0.0],
        "wrong_service" => {
            // The centre of another cell; when clamped back into this one, far off the map.
            s.position_m = centre(other);
            if other == cell {
                s.position_m[0] = f64::from(cell.0 + 5) * side_m;
            }
        }
        "replayed" => s = heard?,
        _ => {
            s.tick = now_tick + 100_000;
            s.time_s = s.tick as f64 * tick_s;
        }
    }
    Some(s)
}
