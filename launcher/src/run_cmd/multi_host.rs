//! `swarm run --hosts`: the vehicles fly on other machines' `swarm host` daemons, the world
//! here, and the launcher's relay carries what must cross (docs/SCALING.md).

use std::path::Path;
use std::time::Duration;

use hosts::cluster::{Cluster, HostSpec, parse_host};
use hosts::control::{HostEnding, LinkCounts, PlacedVehicle, ProcessRow, RunOrder};
use hosts::link::{BridgeThreads, Domain};
use hosts::relay::{RelayPlan, start_relay};
use hosts::session::LinkSecurity;

use super::processes::AgentSpawner;
use crate::outcome::CliError;

/// How long a host may take to open its domain and start its vehicles.
const START_TIMEOUT: Duration = Duration::from_secs(30);

/// How long the hosts may take to stop their vehicles and clean up after the world ended.
const END_TIMEOUT: Duration = Duration::from_secs(15);

/// The name the launcher's certificate goes by in `--certs DIR`.
pub const LAUNCHER_CERT: &str = "launcher";

/// The hosts of a run, reached, and where each vehicle flies.
pub(super) struct Remote {
    pub cluster: Cluster,
    pub host_of: Vec<usize>,
    pub run: String,
    relay: Option<BridgeThreads>,
}

/// Parses `--hosts` and `--certs`, reaches every host (naming those that do not answer) and
/// places the vehicles; prints the placement. `None` without `--hosts`.
pub(super) fn connect(
    hosts: &[String],
    certs: Option<&Path>,
    scenario: &config::Scenario,
    run: &str,
) -> Result<Option<Remote>, CliError> {
    if hosts.is_empty() {
        if certs.is_some() {
            return Err(CliError::bad_input(
                "--certs is for a run across hosts: give --hosts too",
            ));
        }
        return Ok(None);
    }
    let security = certs
        .map(|dir| LinkSecurity::in_dir(dir, LAUNCHER_CERT))
        .transpose()
        .map_err(|e| CliError::bad_input(format!("--certs: {e}")))?;
    let specs: Vec<HostSpec> = hosts
        .iter()
        .map(|h| parse_host(h, security.is_some()))
        .collect::<Result<_, _>>()
        .map_err(|e| CliError::bad_input(format!("--hosts: {e}")))?;
    for (i, h) in specs.iter().enumerate() {
        if specs[..i].iter().any(|o| o.name == h.name) {
            return Err(CliError::bad_input(format!(
                "--hosts: host {} is named twice",
                h.name
            )));
        }
    }
    check_interest_reach(scenario)?;
    if security.is_none() {
        println!(
            "hosts: plain TCP on loopback, no certificates (between machines give --certs, docs/SCALING.md)"
        );
    }
    let cluster =
        Cluster::connect(&specs, security.as_ref()).map_err(|message| CliError { message, code: 1 })?;
    let starts = start_positions(scenario);
    let host_of = hosts::placement::by_region(&starts, specs.len());
    let names: Vec<String> = specs.iter().map(|h| h.name.clone()).collect();
    for line in hosts::placement::describe(&host_of, &starts, &names) {
        println!("placement: {line}");
    }
    Ok(Some(Remote {
        cluster,
        host_of,
        run: run.to_string(),
        relay: None,
    }))
}

/// The hosts listen to the radio cells next to their vehicles' last known cells, one window old
/// at most: a vehicle must not cross a cell in two windows, or a state could be missed and the
/// flight would differ from one host's. Refused, with the figures, where it could.
fn check_interest_reach(scenario: &config::Scenario) -> Result<(), CliError> {
    let tick_s = f64::from(scenario.clock.tick_ms) / 1e3;
    let two_windows_s = 2.0 * config::wire::LOCKSTEP_WINDOW_MAX_TICKS as f64 * tick_s;
    // The fastest a vehicle's state may claim (the receivers' `too_fast` check).
    let reach_m = 1.5 * scenario.vehicles.max_speed_mps * two_windows_s;
    let side_m = scenario.radio.sensing_range_m;
    if reach_m >= side_m {
        return Err(CliError::bad_input(format!(
            "--hosts: a vehicle may fly {reach_m:.1} m in two windows ({two_windows_s:.2} s at 1.5 x vehicles.max_speed_mps), more than a radio cell ({side_m:.1} m, radio.sensing_range_m): the hosts could miss a state; use a longer sensing range or fly on one host"
        )));
    }
    Ok(())
}

fn start_positions(scenario: &config::Scenario) -> Vec<[f64; 3]> {
    (0..scenario.vehicles.count)
        .map(|id| scenario.start_state(id).position_m)
        .collect()
}

impl Remote {
    /// Every vehicle of the run: all fly on other hosts.
    pub fn remote_ids(&self) -> Vec<u32> {
        (0..self.host_of.len() as u32).collect()
    }

    /// Starts the relay in the world's domain, then the run on every host; the pids by host.
    pub fn start(&mut self, agents: &AgentSpawner, scenario: &config::Scenario) -> Result<(), CliError> {
        let starts = start_positions(scenario);
        let side_m = scenario.radio.sensing_range_m;
        let plan = RelayPlan {
            run: self.run.clone(),
            hosts: self.cluster.hosts().iter().map(|h| h.name.clone()).collect(),
            host_of: self.host_of.clone(),
            starts_m: starts.clone(),
            radio_side_m: side_m,
        };
        let domain = Domain {
            run: agents.run.clone(),
            root: agents.root.clone(),
            limits: config::ipc::RunLimits::for_world(
                agents.agents as usize,
                agents.cell_capacity as usize,
                agents.clock,
            ),
        };
        let fail = |message: String| CliError { message, code: 1 };
        self.relay = Some(start_relay(self.cluster.session(), &domain, &plan).map_err(fail)?);
        let orders: Vec<RunOrder> = plan
            .hosts
            .iter()
            .enumerate()
            .map(|(h, name)| RunOrder {
                run: self.run.clone(),
                host: name.clone(),
                agents: agents.agents,
                cell_capacity: agents.cell_capacity,
                clock: agents.clock.name().to_string(),
                vehicles: (0..agents.agents)
                    .filter(|&id| self.host_of[id as usize] == h)
                    .map(|id| PlacedVehicle {
                        id,
                        start_m: starts[id as usize],
                    })
                    .collect(),
                radio_side_m: side_m,
                link: hosts::frame::link_schema(),
            })
            .collect();
        let started = self.cluster.start(&orders, START_TIMEOUT).map_err(fail)?;
        for (name, pids) in plan.hosts.iter().zip(started) {
            let list: Vec<String> = pids.iter().map(|(id, pid)| format!("agent {id} {pid}")).collect();
            println!("host {name}: {}", list.join(", "));
        }
        Ok(())
    }

    /// Passes the world's `kill ID` to the vehicle's host; the line to show.
    pub fn kill(&self, id: u32) -> String {
        self.command(id, "kill", |c, run, h| c.kill(run, h, id))
    }

    /// Passes the world's `restart ID` to the vehicle's host; the line to show.
    pub fn restart(&self, id: u32) -> String {
        self.command(id, "restart", |c, run, h| c.restart(run, h, id))
    }

    fn command(
        &self,
        id: u32,
        what: &str,
        send: impl Fn(&Cluster, &str, usize) -> Result<(), String>,
    ) -> String {
        let Some(&h) = self.host_of.get(id as usize) else {
            return format!("the world asked to {what} unknown agent {id}");
        };
        let name = &self.cluster.hosts()[h].name;
        match send(&self.cluster, &self.run, h) {
            Ok(()) => format!("asked host {name} to {what} agent {id}"),
            Err(e) => format!("could not ask host {name} to {what} agent {id}: {e}"),
        }
    }

    /// Why the relay stopped, if it has: the run cannot go on.
    pub fn relay_failed(&mut self) -> Option<String> {
        self.relay.as_mut()?.failed()
    }

    /// What happened on the hosts since the last look: their lines, and hosts lost.
    pub fn news(&mut self) -> Vec<String> {
        let mut lines = self.cluster.said(&self.run);
        for host in self.cluster.newly_lost() {
            lines.push(format!(
                "host {host} is gone (killed, or its link cut): its vehicles are declared lost"
            ));
        }
        lines
    }

    /// Ends the run on every host and records what crossed in `out`'s `summary.json`; the
    /// hosts' processes, for `processes.csv`.
    pub fn finish(&mut self, out: &Path) -> Vec<(String, ProcessRow)> {
        let (endings, world_side) = self.end();
        let rows = endings
            .iter()
            .flat_map(|e| e.processes.iter().map(|p| (e.host.clone(), p.clone())))
            .collect();
        record_crossing(out, &endings, &world_side, self.cluster.hosts().len());
        rows
    }

    /// Ends the run on every host, stops the relay; what each host reported and what crossed
    /// the world's side of the links.
    pub fn end(&mut self) -> (Vec<HostEnding>, LinkCounts) {
        self.end_within(END_TIMEOUT)
    }

    /// [`Remote::end`], waiting for the hosts at most `timeout`.
    pub fn end_within(&mut self, timeout: Duration) -> (Vec<HostEnding>, LinkCounts) {
        let endings = self.cluster.end(&self.run, timeout);
        let counts = self.relay.take().map(|mut r| r.stop().0).unwrap_or_default();
        (endings, counts)
    }
}

/// Adds what crossed the hosts to `summary.json` (`config::summary::HOSTS_KEY`), where the
/// summary table finds it.
pub(super) fn record_crossing(out: &Path, endings: &[HostEnding], world_side: &LinkCounts, hosts: usize) {
    let path = out.join("summary.json");
    let per_host: Vec<serde_json::Value> = endings
        .iter()
        .map(|e| {
            serde_json::json!({
                "host": e.host,
                "processes": e.processes.len(),
                "files_left": e.files_left,
                "link": e.link,
            })
        })
        .collect();
    let hosts_json = serde_json::json!({
        "hosts": hosts,
        "answered_at_end": endings.len(),
        "world_side": world_side,
        "per_host": per_host,
    });
    if let Ok(bytes) = std::fs::read(&path)
        && let Ok(mut summary) = serde_json::from_slice::<serde_json::Value>(&bytes)
        && let Some(map) = summary.as_object_mut()
    {
        map.insert(config::summary::HOSTS_KEY.into(), hosts_json);
        if let Ok(text) = serde_json::to_vec_pretty(&summary) {
            let _ = crate::outcome::write_file(&path, &text);
        }
    }
}
