//! The launcher's side of the hosts of one run: reaching them, starting the run on each,
//! passing on kills and restarts, hearing what they say, and ending the run.

use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::config::EndPoint;
use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

use crate::control::{HostCommand, HostEnding, HostReport, RunOrder};
use crate::daemon::is_valid_host_name;
use crate::session::{LinkSecurity, Side, check_endpoint, host_commands_key, host_token_key, open_session};

/// How long the launcher waits for every host to answer before the first tick.
pub const HOST_ANSWER_TIMEOUT: Duration = Duration::from_secs(5);

/// One host of a run: its name and where its daemon listens.
#[derive(Debug, Clone, PartialEq)]
pub struct HostSpec {
    /// Its name (letters, digits, '-').
    pub name: String,
    /// Its daemon's endpoint.
    pub endpoint: EndPoint,
}

/// Parses `NAME=ENDPOINT` (as `--hosts` takes it); plain TCP only on loopback, and only
/// without certificates.
pub fn parse_host(text: &str, secure: bool) -> Result<HostSpec, String> {
    let Some((name, endpoint)) = text.split_once('=') else {
        return Err(format!(
            "host '{text}': write NAME=ENDPOINT, e.g. b=tcp/127.0.0.1:7448"
        ));
    };
    if !is_valid_host_name(name) {
        return Err(format!("host '{text}': a name is 1 to 32 letters, digits or '-'"));
    }
    Ok(HostSpec {
        name: name.to_string(),
        endpoint: check_endpoint(endpoint, secure)?,
    })
}

/// The hosts of one run, reached.
pub struct Cluster {
    session: zenoh::Session,
    hosts: Vec<HostSpec>,
    commands: Vec<zenoh::pubsub::Publisher<'static>>,
    reports: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    host_tokens: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    /// Hosts whose token has gone, by index.
    lost: Vec<bool>,
}

impl Cluster {
    /// Opens the launcher's session to every host and waits until each one's daemon has
    /// answered (its token seen), at most [`HOST_ANSWER_TIMEOUT`]; names those that did not.
    pub fn connect(hosts: &[HostSpec], security: Option<&LinkSecurity>) -> Result<Cluster, String> {
        let endpoints = hosts.iter().map(|h| h.endpoint.clone()).collect();
        let session = open_session(&Side::Connect(endpoints), security)?;
        let host_tokens = session
            .liveliness()
            .declare_subscriber("urban-swarm/host/*")
            .history(true)
            .with(FifoChannel::new(256))
            .wait()
            .map_err(|e| format!("Zenoh liveliness subscriber: {e}"))?;
        let reports = session
            .declare_subscriber("urban-swarm/host/*/reports")
            .with(FifoChannel::new(4096))
            .wait()
            .map_err(|e| format!("Zenoh subscriber: {e}"))?;
        let mut seen = vec![false; hosts.len()];
        let deadline = Instant::now() + HOST_ANSWER_TIMEOUT;
        while seen.iter().any(|s| !s) && Instant::now() < deadline {
            if let Some(s) = host_tokens
                .recv_timeout(Duration::from_millis(20))
                .map_err(|e| format!("Zenoh: {e}"))?
                && s.kind() == SampleKind::Put
                && let Some(i) = hosts
                    .iter()
                    .position(|h| host_token_key(&h.name) == s.key_expr().as_str())
            {
                seen[i] = true;
            }
        }
        let missing: Vec<String> = hosts
            .iter()
            .zip(&seen)
            .filter(|(_, s)| !**s)
            .map(|(h, _)| format!("{} ({})", h.name, h.endpoint))
            .collect();
        if !missing.is_empty() {
            let why = if security.is_some() {
                "not running, unreachable, or its certificate is not signed by this run's CA"
            } else {
                "not running or unreachable"
            };
            return Err(format!(
                "host {} did not answer within {} s ({why}); the run did not start",
                missing.join(", "),
                HOST_ANSWER_TIMEOUT.as_secs()
            ));
        }
        let commands = hosts
            .iter()
            .map(|h| {
                session
                    .declare_publisher(host_commands_key(&h.name))
                    .congestion_control(CongestionControl::Block)
                    .wait()
                    .map_err(|e| format!("Zenoh publisher: {e}"))
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Cluster {
            session,
            lost: vec![false; hosts.len()],
            hosts: hosts.to_vec(),
            commands,
            reports,
            host_tokens,
        })
    }

    /// The launcher's Zenoh session (the relay's too).
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The hosts, in placement order.
    pub fn hosts(&self) -> &[HostSpec] {
        &self.hosts
    }

    fn send(&self, host: usize, command: &HostCommand) -> Result<(), String> {
        let json = serde_json::to_vec(command).map_err(|e| e.to_string())?;
        self.commands[host]
            .put(json)
            .wait()
            .map_err(|e| format!("host {}: cannot send a command: {e}", self.hosts[host].name))
    }

    /// Starts the run on every host (one order each, in host order) and waits until each has
    /// started its vehicles; each host's `(vehicle, pid)` list, or why one refused.
    pub fn start(&mut self, orders: &[RunOrder], timeout: Duration) -> Result<Vec<Vec<(u32, u32)>>, String> {
        for (h, order) in orders.iter().enumerate() {
            self.send(h, &HostCommand::Start(order.clone()))?;
        }
        let mut started: Vec<Option<Vec<(u32, u32)>>> = vec![None; orders.len()];
        let deadline = Instant::now() + timeout;
        while started.iter().any(Option::is_none) {
            if Instant::now() > deadline {
                let late: Vec<&str> = self
                    .hosts
                    .iter()
                    .zip(&started)
                    .filter(|(_, s)| s.is_none())
                    .map(|(h, _)| h.name.as_str())
                    .collect();
                return Err(format!(
                    "host {} did not start its vehicles within {} s",
                    late.join(", "),
                    timeout.as_secs()
                ));
            }
            for report in self.reports_for(&orders[0].run, Duration::from_millis(20))? {
                match report {
                    HostReport::Started { host, pids, .. } => {
                        if let Some(h) = self.index(&host) {
                            started[h] = Some(pids);
                        }
                    }
                    HostReport::Refused { host, reason, .. } => {
                        return Err(format!("host {host} refused the run: {reason}"));
                    }
                    _ => {}
                }
            }
        }
        Ok(started.into_iter().flatten().collect())
    }

    fn index(&self, host: &str) -> Option<usize> {
        self.hosts.iter().position(|h| h.name == host)
    }

    /// Reports of run `run` that came, waiting at most `wait` for the first.
    fn reports_for(&self, run: &str, wait: Duration) -> Result<Vec<HostReport>, String> {
        let mut out = Vec::new();
        let mut next = self
            .reports
            .recv_timeout(wait)
            .map_err(|e| format!("Zenoh: {e}"))?;
        while let Some(sample) = next {
            if let Ok(report) = serde_json::from_slice::<HostReport>(&sample.payload().to_bytes()) {
                let of_run = match &report {
                    HostReport::Started { run: r, .. }
                    | HostReport::Refused { run: r, .. }
                    | HostReport::Said { run: r, .. } => r == run,
                    HostReport::Ended(e) => e.run == run,
                };
                if of_run {
                    out.push(report);
                }
            }
            next = self.reports.try_recv().map_err(|e| format!("Zenoh: {e}"))?;
        }
        Ok(out)
    }

    /// Asks host `host` to SIGKILL vehicle `id`.
    pub fn kill(&self, run: &str, host: usize, id: u32) -> Result<(), String> {
        self.send(host, &HostCommand::Kill { run: run.into(), id })
    }

    /// Asks host `host` to start a replacement for vehicle `id`.
    pub fn restart(&self, run: &str, host: usize, id: u32) -> Result<(), String> {
        self.send(host, &HostCommand::Restart { run: run.into(), id })
    }

    /// Lines the hosts said about run `run` since the last look (kills, restarts).
    pub fn said(&self, run: &str) -> Vec<String> {
        self.reports_for(run, Duration::ZERO)
            .unwrap_or_default()
            .into_iter()
            .filter_map(|r| match r {
                HostReport::Said { host, line, .. } => Some(format!("host {host}: {line}")),
                _ => None,
            })
            .collect()
    }

    /// Hosts whose daemon went since the last look (killed, or its link cut past the lease).
    pub fn newly_lost(&mut self) -> Vec<String> {
        let mut lost = Vec::new();
        while let Ok(Some(s)) = self.host_tokens.try_recv() {
            if s.kind() != SampleKind::Delete {
                continue;
            }
            if let Some(i) = self
                .hosts
                .iter()
                .position(|h| host_token_key(&h.name) == s.key_expr().as_str())
                && !self.lost[i]
            {
                self.lost[i] = true;
                lost.push(self.hosts[i].name.clone());
            }
        }
        lost
    }

    /// Whether host `host` has been seen lost.
    pub fn is_lost(&self, host: usize) -> bool {
        self.lost.get(host).copied().unwrap_or(true)
    }

    /// Ends the run on every host not lost and collects what each reports, waiting at most
    /// `timeout` in all.
    pub fn end(&mut self, run: &str, timeout: Duration) -> Vec<HostEnding> {
        for h in 0..self.hosts.len() {
            if !self.is_lost(h) {
                let _ = self.send(h, &HostCommand::End { run: run.into() });
            }
        }
        let mut endings: Vec<HostEnding> = Vec::new();
        let deadline = Instant::now() + timeout;
        let expected = (0..self.hosts.len()).filter(|&h| !self.is_lost(h)).count();
        while endings.len() < expected && Instant::now() < deadline {
            for r in self
                .reports_for(run, Duration::from_millis(50))
                .unwrap_or_default()
            {
                if let HostReport::Ended(e) = r {
                    endings.push(e);
                }
            }
            self.newly_lost();
        }
        endings
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hosts_are_name_equals_endpoint() {
        let h = parse_host("b=tcp/127.0.0.1:7448", false).expect("a host");
        assert_eq!(h.name, "b");
        assert!(
            parse_host("tcp/127.0.0.1:7448", false)
                .unwrap_err()
                .contains("NAME=ENDPOINT")
        );
        assert!(
            parse_host("b_1=tcp/127.0.0.1:7448", false)
                .unwrap_err()
                .contains("letters")
        );
        assert!(
            parse_host("b=tcp/192.168.1.4:7448", false)
                .unwrap_err()
                .contains("loopback")
        );
    }
}
