//! `swarm host`: the daemon of one machine in a run across hosts.
//!
//! It listens on one Zenoh endpoint and holds a liveliness token while it runs. A run comes
//! as a [`HostCommand::Start`]: the daemon opens the run's iceoryx2 domain on this machine (its
//! pid, the run's id and the host's name, so two daemons on one machine never share a file), starts its
//! bridge, then the vehicles' processes, each with a liveliness token of its own that goes
//! when the process ends (a pidfd says so, `plumbing::process_watch`). It kills and restarts
//! vehicles when the launcher asks, and when the world ends (or the world's token goes: the
//! launcher died or the link was cut) it lets the vehicles stop, ends what did not, removes the
//! domain's shared memory and reports every process's exit. Vehicles die with the daemon
//! (`PR_SET_PDEATHSIG`), and a vehicle whose parent died removes the domain's files once the
//! last of them has gone (`swarm agent`), so a daemon killed with SIGKILL leaves nothing.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Child, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::ipc::{RunLimits, is_valid_run_id, leftover_run_files, remove_run_files, run_root};
use config::scenario::ClockMode;
use plumbing::process_watch::ProcessWatch;
use zenoh::Wait;
use zenoh::handlers::FifoChannel;
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use crate::agent_process::{AgentLaunch, die_with_parent};
use crate::control::{HostCommand, HostEnding, HostReport, ProcessRow, RunOrder};
use crate::host_bridge::start_host_bridge;
use crate::link::{BridgeThreads, Domain};
use crate::session::{
    LinkSecurity, Side, agent_token_key, host_commands_key, host_reports_key, host_token_key, open_session,
    world_token_key,
};

/// How long vehicles have to stop by themselves after the world ended before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(5);

/// How long a run may wait for the world's token after it started here: a launcher that died
/// between its command and the token's arrival would otherwise keep the host busy for good.
const WORLD_TOKEN_WAIT: Duration = Duration::from_secs(10);

/// How a daemon was started.
#[derive(Debug, Clone)]
pub struct HostOptions {
    /// The host's name in runs (letters, digits, '-').
    pub name: String,
    /// The endpoint it listens on (`tcp/…` on loopback, `quic/…` with certificates).
    pub listen: zenoh::config::EndPoint,
    /// TLS with mutual authentication, or none (loopback only).
    pub security: Option<LinkSecurity>,
    /// The `swarm` binary, to start vehicles with.
    pub exe: PathBuf,
}

/// Whether `name` can name a host: letters, digits and '-', at most 32.
pub fn is_valid_host_name(name: &str) -> bool {
    !name.is_empty() && name.len() <= 32 && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
}

/// The run id of host `host`'s domain in run `run`, as the daemon of process `daemon_pid` makes
/// it. It begins `r<daemon pid>-`, as a launcher's run begins with the launcher's: a `swarm run`
/// or `swarm clean` on that machine removes what a run left only once its process is gone
/// (`launcher::faults::clean_stale_runs`), and the launcher's own pid means nothing there.
pub fn domain_run(daemon_pid: u32, run: &str, host: &str) -> String {
    format!("r{daemon_pid}-{}-{host}", run.trim_start_matches('r'))
}

/// Serves runs, one at a time, until `stop` is set.
pub fn serve(options: &HostOptions, stop: &AtomicBool) -> Result<(), String> {
    let name = &options.name;
    let session = open_session(&Side::Listen(options.listen.clone()), options.security.as_ref())?;
    let commands = session
        .declare_subscriber(host_commands_key(name))
        .with(FifoChannel::new(256))
        .wait()
        .map_err(|e| format!("Zenoh subscriber: {e}"))?;
    let reports = session
        .declare_publisher(host_reports_key(name))
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(|e| format!("Zenoh publisher: {e}"))?;
    // Declared after the command subscriber: a launcher that sees the token can command.
    let _token = session
        .liveliness()
        .declare_token(host_token_key(name))
        .wait()
        .map_err(|e| format!("Zenoh token: {e}"))?;
    let how = if options.security.is_some() {
        "QUIC with TLS 1.3, peers must show a certificate of the run's CA"
    } else {
        "plain TCP, loopback only"
    };
    println!(
        "host {name}: listening on {} ({how}); waiting for a run",
        options.listen
    );
    let say = |report: &HostReport| {
        if let Ok(json) = serde_json::to_vec(report) {
            let _ = reports.put(json).wait();
        }
    };
    let mut current: Option<HostRun> = None;
    while !stop.load(Ordering::Relaxed) {
        if let Some(sample) = commands
            .recv_timeout(Duration::from_millis(20))
            .map_err(|e| format!("Zenoh: {e}"))?
        {
            match serde_json::from_slice::<HostCommand>(&sample.payload().to_bytes()) {
                Ok(command) => act(command, options, &session, &mut current, &say),
                Err(e) => tracing::warn!("host {name}: a command that is not one: {e}"),
            }
        }
        if let Some(run) = &mut current {
            run.reap();
            let failed = run.bridge_failed();
            if let Some(why) = &failed {
                println!(
                    "host {name}: run {}: the bridge stopped ({why}); ending it",
                    run.order.run
                );
            }
            if failed.is_some() || run.world_gone() {
                println!("host {name}: run {}: the world is gone; ending it", run.order.run);
                let ending = current.take().map(HostRun::end);
                if let Some(e) = ending {
                    say(&HostReport::Ended(e));
                }
            }
        }
    }
    if let Some(run) = current.take() {
        println!("host {name}: stopping: ending run {}", run.order.run);
        say(&HostReport::Ended(run.end()));
    }
    Ok(())
}

fn act(
    command: HostCommand,
    options: &HostOptions,
    session: &zenoh::Session,
    current: &mut Option<HostRun>,
    say: &impl Fn(&HostReport),
) {
    let name = options.name.clone();
    match command {
        HostCommand::Start(order) => {
            if let Some(run) = current.as_ref() {
                say(&HostReport::Refused {
                    run: order.run.clone(),
                    host: name,
                    reason: format!("busy with run {}", run.order.run),
                });
                return;
            }
            match HostRun::start(order.clone(), options, session) {
                Ok(run) => {
                    println!(
                        "host {name}: run {}: {} vehicles started in domain {}",
                        order.run,
                        run.agents.len(),
                        run.domain.run
                    );
                    say(&HostReport::Started {
                        run: order.run.clone(),
                        host: name,
                        pids: run.agents.iter().map(|(id, a)| (*id, a.child.id())).collect(),
                    });
                    *current = Some(run);
                }
                Err(reason) => say(&HostReport::Refused {
                    run: order.run,
                    host: name,
                    reason,
                }),
            }
        }
        HostCommand::Kill { run, id } | HostCommand::Restart { run, id }
            if current.as_ref().is_none_or(|r| r.order.run != run) =>
        {
            say(&HostReport::Said {
                run,
                host: name,
                line: format!("vehicle {id}: no such run here"),
            });
        }
        HostCommand::Kill { run, id } => {
            let line = current.as_mut().map_or_else(String::new, |r| r.kill(id));
            say(&HostReport::Said {
                run,
                host: name,
                line,
            });
        }
        HostCommand::Restart { run, id } => {
            let line = current
                .as_mut()
                .map_or_else(String::new, |r| r.restart(id, session));
            say(&HostReport::Said {
                run,
                host: name,
                line,
            });
        }
        HostCommand::End { run } => {
            if current.as_ref().is_some_and(|r| r.order.run == run) {
                let ending = current.take().map(HostRun::end);
                if let Some(e) = ending {
                    println!("host {name}: run {run} ended");
                    say(&HostReport::Ended(e));
                }
            }
        }
    }
}

/// One vehicle's process and its token.
struct AgentProcess {
    child: Child,
    token: Option<LivelinessToken>,
}

/// A run in progress on this host.
struct HostRun {
    order: RunOrder,
    domain: Domain,
    bridge: BridgeThreads,
    exe: PathBuf,
    agents: BTreeMap<u32, AgentProcess>,
    watch: ProcessWatch,
    ended: Vec<ProcessRow>,
    world: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    /// Whether the world's token has been seen, and when the run started here.
    world_seen: bool,
    started: Instant,
}

impl HostRun {
    fn start(order: RunOrder, options: &HostOptions, session: &zenoh::Session) -> Result<HostRun, String> {
        let clock = match order.clock.as_str() {
            "lockstep" => ClockMode::Lockstep,
            "wall" => ClockMode::Wall,
            other => return Err(format!("clock '{other}' is neither lockstep nor wall")),
        };
        let run = domain_run(std::process::id(), &order.run, &options.name);
        if !is_valid_run_id(&run) {
            return Err(format!("run id '{}' cannot name a domain", order.run));
        }
        let domain = Domain {
            root: run_root(&run),
            run,
            limits: RunLimits::for_world(order.agents as usize, order.cell_capacity as usize, clock),
        };
        let needed = plumbing::open_files::files_needed(order.agents as usize);
        plumbing::open_files::ensure_open_files(needed)?;
        let world = session
            .liveliness()
            .declare_subscriber(world_token_key(&order.run))
            .history(true)
            .with(FifoChannel::new(64))
            .wait()
            .map_err(|e| format!("Zenoh liveliness subscriber: {e}"))?;
        if order.link != crate::frame::link_schema() {
            return Err(format!(
                "the launcher's link is {}, this host's {}: build both from the same commit",
                order.link,
                crate::frame::link_schema()
            ));
        }
        if !(order.radio_side_m.is_finite() && order.radio_side_m > 0.0) {
            return Err(format!(
                "radio cell side {} m: must be a positive number",
                order.radio_side_m
            ));
        }
        let bridge = start_host_bridge(
            session,
            &order.run,
            &options.name,
            &domain,
            &order.vehicles,
            order.radio_side_m,
        )
        .inspect_err(|_| {
            // Its threads had joined the domain before one failed.
            let _ = remove_run_files(&domain.run, &domain.root);
        })?;
        let mut run = HostRun {
            watch: ProcessWatch::new(order.agents as usize),
            order,
            domain,
            bridge,
            exe: options.exe.clone(),
            agents: BTreeMap::new(),
            ended: Vec::new(),
            world,
            world_seen: false,
            started: Instant::now(),
        };
        let ids: Vec<u32> = run.order.vehicles.iter().map(|v| v.id).collect();
        for id in ids {
            if let Err(e) = run.spawn(id, session) {
                run.end();
                return Err(e);
            }
        }
        Ok(run)
    }

    /// Starts vehicle `id`'s process, watches it and declares its token.
    fn spawn(&mut self, id: u32, session: &zenoh::Session) -> Result<u32, String> {
        let launch = AgentLaunch {
            exe: &self.exe,
            run: &self.domain.run,
            root: &self.domain.root,
            agents: self.order.agents,
            cell_capacity: self.order.cell_capacity,
            clock: &self.order.clock,
        };
        let mut cmd = launch.command(id);
        cmd.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit());
        die_with_parent(&mut cmd);
        let child = cmd
            .spawn()
            .map_err(|e| format!("cannot start vehicle {id}: {e}"))?;
        let pid = child.id();
        self.watch.watch(id, pid as i32);
        let token = session
            .liveliness()
            .declare_token(agent_token_key(&self.order.run, id, pid))
            .wait()
            .map_err(|e| format!("Zenoh token of vehicle {id}: {e}"))?;
        if let Some(old) = self.agents.insert(
            id,
            AgentProcess {
                child,
                token: Some(token),
            },
        ) {
            self.record(id, old.child, None);
        }
        Ok(pid)
    }

    fn record(&mut self, id: u32, mut child: Child, status: Option<std::process::ExitStatus>) {
        let status = status.or_else(|| child.try_wait().ok().flatten());
        self.ended.push(ProcessRow {
            role: format!("agent {id}"),
            pid: child.id(),
            exit: status.map_or("running".into(), |s| s.to_string().replace(',', ";")),
        });
    }

    /// Drops the token of every vehicle whose process ended, so the world hears of it.
    fn reap(&mut self) {
        if !self.watch.any_ended() {
            return;
        }
        for (id, a) in self.agents.iter_mut() {
            if a.token.is_some() && matches!(a.child.try_wait(), Ok(Some(_))) {
                a.token = None;
                self.watch.forget(*id);
            }
        }
    }

    /// Whether the world's token has gone (the launcher died or its link was cut), or never
    /// came within [`WORLD_TOKEN_WAIT`].
    fn world_gone(&mut self) -> bool {
        let mut gone = false;
        while let Ok(Some(s)) = self.world.try_recv() {
            self.world_seen |= s.kind() == SampleKind::Put;
            gone |= s.kind() == SampleKind::Delete;
        }
        gone || (!self.world_seen && self.started.elapsed() > WORLD_TOKEN_WAIT)
    }

    /// Why the bridge stopped, if one of its threads has.
    fn bridge_failed(&mut self) -> Option<String> {
        self.bridge.failed()
    }

    fn kill(&mut self, id: u32) -> String {
        match self.agents.get_mut(&id) {
            Some(a) => {
                let _ = a.child.kill();
                format!("killed vehicle {id} (pid {})", a.child.id())
            }
            None => format!("vehicle {id} does not fly here"),
        }
    }

    fn restart(&mut self, id: u32, session: &zenoh::Session) -> String {
        if !self.order.vehicles.iter().any(|v| v.id == id) {
            return format!("vehicle {id} does not fly here");
        }
        if let Some(a) = self.agents.get_mut(&id) {
            // The old process must be gone (it was killed or lost): reap it first. Its token
            // goes only after the replacement's is declared (`spawn`), so the relay, which
            // follows the newest process of each vehicle, never takes its end for the
            // replacement's.
            let _ = a.child.kill();
            let _ = a.child.wait();
            self.watch.forget(id);
        }
        match self.spawn(id, session) {
            Ok(pid) => format!("restarted vehicle {id} (pid {pid})"),
            Err(e) => e,
        }
    }

    /// Lets the vehicles stop, ends those that do not, cleans the domain; what happened.
    fn end(mut self) -> HostEnding {
        let deadline = Instant::now() + STOP_GRACE;
        while Instant::now() < deadline
            && self
                .agents
                .values_mut()
                .any(|a| matches!(a.child.try_wait(), Ok(None)))
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        let agents = std::mem::take(&mut self.agents);
        for (id, mut a) in agents {
            let status = match a.child.try_wait() {
                Ok(Some(s)) => Some(s),
                _ => {
                    let _ = a.child.kill();
                    a.child.wait().ok()
                }
            };
            drop(a.token.take());
            self.record(id, a.child, status);
        }
        let (link, error) = self.bridge.stop();
        if let Some(e) = error {
            tracing::warn!("bridge: {e}");
        }
        if let Err(e) = remove_run_files(&self.domain.run, &self.domain.root) {
            tracing::warn!("could not clean domain {}: {e}", self.domain.run);
        }
        HostEnding {
            run: self.order.run.clone(),
            host: self.order.host.clone(),
            processes: std::mem::take(&mut self.ended),
            files_left: leftover_run_files(&self.domain.run).len(),
            link,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_names_and_domains_stay_within_run_ids() {
        assert!(is_valid_host_name("lab-2"));
        assert!(!is_valid_host_name("lab_2"));
        assert!(!is_valid_host_name(""));
        let domain = domain_run(77, "r12-345", "lab-2");
        assert_eq!(domain, "r77-12-345-lab-2");
        assert!(is_valid_run_id(&domain));
    }
}
