//! `radio-bridge`: one urban-swarm radio cell bridged between two iceoryx2 domains over Zenoh,
//! and the publisher and subscriber that measure it (docs/SCALING.md). Each subcommand is one
//! OS process; `scripts/bridge_bench.sh` runs them.

mod bridge_in;
mod bridge_out;
mod clock;
mod domain;
mod error;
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
        Command::Clean { domain: name } => {
            let removed = domain::clean(&name)?;
            format!("clean: domain={name} removed_files={removed}")
        }
    })
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            // One line: clap's first, without the usage that follows it.
            let text = e.to_string();
            eprintln!("radio-bridge: {}", text.lines().next().unwrap_or("bad arguments"));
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
