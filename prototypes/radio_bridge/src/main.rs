//! `radio-bridge`: one urban-swarm radio cell bridged between two iceoryx2 domains over Zenoh,
//! and the publisher and subscriber that measure it (docs/SCALING.md). Each subcommand is one
//! OS process; `scripts/bridge_bench.sh` runs them.

mod bridge;
mod bridge_in;
mod bridge_out;
mod clock;
mod domain;
mod error;
mod link_wire;
mod lockstep;
mod publish;
mod state_bytes;
mod stats;
mod subscribe;
mod zenoh_link;

use clap::{Args, Parser, Subcommand};
use zenoh::config::EndPoint;

use domain::{Cell, parse_cell, parse_domain};
use error::BridgeError;
use zenoh_link::parse_tcp_endpoint;

/// One radio cell across two iceoryx2 domains over Zenoh, measured.
#[derive(Parser)]
#[command(name = "radio-bridge", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where a subcommand works: a radio cell of one domain.
#[derive(Args)]
struct CellArgs {
    /// The iceoryx2 domain (its run id: own prefix and root): 1-64 letters, digits, '-' or '_'.
    #[arg(long, value_name = "NAME", value_parser = parse_domain)]
    domain: String,
    /// The radio cell, as in the service radio/cell/IX/IY.
    #[arg(long, value_name = "IX,IY", value_parser = parse_cell, allow_hyphen_values = true)]
    cell: Cell,
}

#[derive(Subcommand)]
enum Command {
    /// Publish stamped VehicleStates on a radio cell.
    Publish {
        #[command(flatten)]
        at: CellArgs,
        /// Samples per second; 0 sends as fast as possible.
        #[arg(long = "rate", value_name = "HZ", value_parser = parse_rate_hz)]
        rate_hz: f64,
        /// Run this long, then end (s).
        #[arg(long = "seconds", value_name = "S", value_parser = parse_seconds)]
        seconds: f64,
    },
    /// Receive a radio cell's states and measure their one-way latency.
    Subscribe {
        #[command(flatten)]
        at: CellArgs,
        /// Run this long, then end (s).
        #[arg(long = "seconds", value_name = "S", value_parser = parse_seconds)]
        seconds: f64,
        /// CSV of sequence,latency_ns, one row per sample.
        #[arg(long, value_name = "FILE.csv")]
        out: String,
        /// Sleep between empty polls (µs); 0 only yields.
        #[arg(long = "poll-us", default_value_t = 100)]
        poll_us: u64,
    },
    /// Forward a radio cell of one domain onto Zenoh, listening on an endpoint.
    BridgeOut {
        #[command(flatten)]
        at: CellArgs,
        /// Zenoh endpoint to listen on.
        #[arg(long = "zenoh-listen", value_name = "tcp/HOST:PORT", value_parser = parse_tcp_endpoint)]
        listen: EndPoint,
        /// Run this long, then end (s).
        #[arg(long = "seconds", value_name = "S", value_parser = parse_seconds)]
        seconds: f64,
        /// Sleep between empty polls of the cell (µs); 0 only yields.
        #[arg(long = "poll-us", default_value_t = 100)]
        poll_us: u64,
    },
    /// Republish a radio cell's states from Zenoh into the same cell of another domain.
    BridgeIn {
        #[command(flatten)]
        at: CellArgs,
        /// Zenoh endpoint of the bridge-out to connect to.
        #[arg(long = "zenoh-connect", value_name = "tcp/HOST:PORT", value_parser = parse_tcp_endpoint)]
        connect: EndPoint,
        /// Run this long, then end (s).
        #[arg(long = "seconds", value_name = "S", value_parser = parse_seconds)]
        seconds: f64,
    },
    /// Bridge a radio cell both ways with a peer host's domain, with end-of-window fences.
    Bridge {
        #[command(flatten)]
        at: CellArgs,
        /// Zenoh endpoint to listen on (one host of the pair).
        #[arg(long = "zenoh-listen", value_name = "tcp/HOST:PORT", value_parser = parse_tcp_endpoint,
              conflicts_with = "connect", required_unless_present = "connect")]
        listen: Option<EndPoint>,
        /// Zenoh endpoint of the peer's bridge to connect to (the other host).
        #[arg(long = "zenoh-connect", value_name = "tcp/HOST:PORT", value_parser = parse_tcp_endpoint)]
        connect: Option<EndPoint>,
        /// Run this long, then end (s).
        #[arg(long = "seconds", value_name = "S", value_parser = parse_seconds)]
        seconds: f64,
        /// Sleep between empty polls (µs); 0 only yields.
        #[arg(long = "poll-us", default_value_t = 100)]
        poll_us: u64,
    },
    /// One host's side of a lockstep run across two hosts: windows of states, each ended and
    /// waited for, the barrier measured.
    Lockstep {
        #[command(flatten)]
        at: CellArgs,
        /// Vehicle id this host's states carry (the peer's must differ).
        #[arg(long, value_name = "ID")]
        sender: u32,
        /// Windows to run after the handshake.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
        windows: u64,
        /// States sent per window (at most 32, a radio subscriber's buffer).
        #[arg(long, value_name = "K", default_value_t = 16, value_parser = clap::value_parser!(u64).range(0..=32))]
        states: u64,
        /// Service this host ends its windows on.
        #[arg(long = "fence-out", value_name = "NAME", default_value = "window-done")]
        fence_out: String,
        /// Service the peer's window ends arrive on.
        #[arg(long = "fence-in", value_name = "NAME", default_value = "peer-done")]
        fence_in: String,
        /// CSV of window,wall_ns, one row per window.
        #[arg(long, value_name = "FILE.csv")]
        out: String,
        /// Sleep between empty polls (µs); 0 only yields.
        #[arg(long = "poll-us", default_value_t = 100)]
        poll_us: u64,
    },
    /// Remove the files an ended domain left (config::ipc::remove_run_files).
    Clean {
        /// The domain to clean; none of its processes may still run.
        #[arg(long, value_name = "NAME", value_parser = parse_domain)]
        domain: String,
    },
}

fn parse_rate_hz(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(hz) if hz.is_finite() && hz >= 0.0 => Ok(hz),
        _ => Err(format!("rate '{text}' must be a number of Hz ≥ 0 (0: flat out)")),
    }
}

fn parse_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 => Ok(s),
        _ => Err(format!("seconds '{text}' must be a number > 0")),
    }
}

fn run(command: Command) -> Result<String, BridgeError> {
    Ok(match command {
        Command::Publish { at, rate_hz, seconds } => {
            let s = publish::run(&at.domain, at.cell, rate_hz, seconds)?;
            format!(
                "publish: sent={} skipped={} elapsed_s={:.3} late_max_us={:.0}",
                s.sent, s.skipped, s.elapsed_s, s.late_max_us
            )
        }
        Command::Subscribe {
            at,
            seconds,
            out,
            poll_us,
        } => {
            let s = subscribe::run(&at.domain, at.cell, seconds, poll_us, &out)?;
            format!(
                "subscribe: received={} lost={} reordered={} p50_us={:.1} p99_us={:.1} max_us={:.1} msgs_per_s={:.1}",
                s.received, s.lost, s.reordered, s.p50_us, s.p99_us, s.max_us, s.msgs_per_s
            )
        }
        Command::BridgeOut {
            at,
            listen,
            seconds,
            poll_us,
        } => {
            let s = bridge_out::run(&at.domain, at.cell, listen, seconds, poll_us)?;
            format!("bridge-out: forwarded={} span_s={:.3}", s.forwarded, s.span_s)
        }
        Command::BridgeIn { at, connect, seconds } => {
            let s = bridge_in::run(&at.domain, at.cell, connect, seconds)?;
            format!(
                "bridge-in: received={} republished={} rejected={} span_s={:.3}",
                s.received, s.republished, s.rejected, s.span_s
            )
        }
        Command::Bridge {
            at,
            listen,
            connect,
            seconds,
            poll_us,
        } => bridge_line(at, listen, connect, seconds, poll_us)?,
        Command::Lockstep {
            at,
            sender,
            windows,
            states,
            fence_out,
            fence_in,
            out,
            poll_us,
        } => lockstep_line(&lockstep::LockstepPlan {
            domain: &at.domain,
            cell: at.cell,
            sender,
            windows,
            states,
            fence_out: &fence_out,
            fence_in: &fence_in,
            poll_us,
            out: &out,
        })?,
        Command::Clean { domain: name } => {
            let removed = domain::clean(&name)?;
            format!("clean: domain={name} removed_files={removed}")
        }
    })
}

/// Runs `bridge` and returns its summary line.
fn bridge_line(
    at: CellArgs,
    listen: Option<EndPoint>,
    connect: Option<EndPoint>,
    seconds: f64,
    poll_us: u64,
) -> Result<String, BridgeError> {
    let end = match (listen, connect) {
        (Some(ep), _) => zenoh_link::LinkEnd::Listen(ep),
        (None, Some(ep)) => zenoh_link::LinkEnd::Connect(ep),
        (None, None) => unreachable!("clap requires one of --zenoh-listen, --zenoh-connect"),
    };
    let s = bridge::run(&at.domain, at.cell, end, seconds, poll_us)?;
    Ok(format!(
        "bridge: states_out={} fences_out={} echoes_skipped={} states_in={} fences_in={} fence_mismatches={} refused={}",
        s.states_out, s.fences_out, s.echoes_skipped, s.states_in, s.fences_in, s.fence_mismatches, s.refused
    ))
}

/// Runs `lockstep` and returns its summary line.
fn lockstep_line(plan: &lockstep::LockstepPlan) -> Result<String, BridgeError> {
    let s = lockstep::run(plan)?;
    Ok(format!(
        "lockstep: windows={} sent={} peer_states={} late={} missing={} echoes={} window_p50_us={:.1} window_p99_us={:.1} window_max_us={:.1} windows_per_s={:.1}",
        s.windows,
        s.sent,
        s.peer_states,
        s.late,
        s.missing,
        s.echoes,
        s.window_p50_us,
        s.window_p99_us,
        s.window_max_us,
        s.windows_per_s
    ))
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            // One line: clap's message up to the usage that follows it (a missing argument
            // is named on the line after the first).
            let text = e.to_string();
            let message: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let line = if message.is_empty() {
                "bad arguments".to_string()
            } else {
                message.join(" ")
            };
            eprintln!("radio-bridge: {line}");
            std::process::exit(2);
        }
    };
    match run(cli.command) {
        Ok(line) => println!("{line}"),
        Err(e) => {
            eprintln!("radio-bridge: error: {e}");
            std::process::exit(1);
        }
    }
}
