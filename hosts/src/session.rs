//! Zenoh sessions between the hosts of a run, and the keys they use.
//!
//! Every session is a peer with multicast scouting and gossip off: hosts meet only through the
//! endpoints they are given, so two runs (or two test cases) on one network never meet. The
//! world's side connects to every host's listening endpoint: a star, with the world at its
//! centre, which is also the path every message of a lockstep run must take anyway.
//!
//! Between machines the links are QUIC, which is TLS 1.3, with mutual authentication
//! ([`LinkSecurity`]): a host accepts only a peer whose certificate the run's CA signed, and
//! access control limits each peer to the project's key space (`urban-swarm/**`). Plain TCP
//! is allowed only on loopback. Zenoh's `tls/` (TLS over TCP) is not offered: in zenoh 1.10 its
//! link reads and writes one rustls connection from two tasks at once, and with two hosts under
//! a lockstep run's load every link failed within a second ("handshake not complete" on send,
//! docs/SCALING.md); QUIC's streams have no such sharing.

use std::path::{Path, PathBuf};
use std::time::Duration;

use zenoh::config::EndPoint;
use zenoh::{Config, Session, Wait};

/// How long a link may stay silent before Zenoh declares the peer gone (its liveliness tokens
/// with it): Zenoh's default is 10 s, longer than a lockstep run's silence timeout.
pub const LINK_LEASE: Duration = Duration::from_millis(2_000);

/// The key a host's daemon takes commands on.
pub fn host_commands_key(host: &str) -> String {
    format!("urban-swarm/host/{host}/commands")
}

/// The key a host's daemon answers on.
pub fn host_reports_key(host: &str) -> String {
    format!("urban-swarm/host/{host}/reports")
}

/// The liveliness token of a host's daemon while it runs.
pub fn host_token_key(host: &str) -> String {
    format!("urban-swarm/host/{host}")
}

/// What the world sends host `host` in run `run` (bundles).
pub fn to_host_key(run: &str, host: &str) -> String {
    format!("urban-swarm/run/{run}/to/{host}")
}

/// What the hosts of run `run` send the world (bundles).
pub fn to_world_key(run: &str) -> String {
    format!("urban-swarm/run/{run}/to-world")
}

/// The liveliness token of vehicle `id`'s process in run `run`, held by its host.
///
/// The key names the process too (`agent/<id>/<pid>`), so the token of a replacement and that of
/// the process it replaces are never taken for each other.
pub fn agent_token_key(run: &str, id: u32, pid: u32) -> String {
    format!("urban-swarm/run/{run}/agent/{id}/{pid}")
}

/// Every agent token of run `run`.
pub fn agent_tokens(run: &str) -> String {
    format!("urban-swarm/run/{run}/agent/*/*")
}

/// The liveliness token of the world's side of run `run`, held by the launcher's relay.
pub fn world_token_key(run: &str) -> String {
    format!("urban-swarm/run/{run}/world")
}

/// The vehicle and process of an agent token's key.
pub fn agent_of_token(key: &str) -> Option<(u32, u32)> {
    let (id, pid) = key.rsplit_once("/agent/")?.1.split_once('/')?;
    Some((id.parse().ok()?, pid.parse().ok()?))
}

/// The certificates of one host: the run's CA, and this host's certificate and key (PEM).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkSecurity {
    /// The CA every host of the run trusts (`ca.pem`).
    pub ca: PathBuf,
    /// This host's certificate, signed by the CA (`<name>.pem`).
    pub certificate: PathBuf,
    /// This host's private key (`<name>.key`).
    pub key: PathBuf,
}

impl LinkSecurity {
    /// The files of host `name` in a directory made by `scripts/study/make_certs.sh`.
    pub fn in_dir(dir: &Path, name: &str) -> Result<LinkSecurity, String> {
        let s = LinkSecurity {
            ca: dir.join("ca.pem"),
            certificate: dir.join(format!("{name}.pem")),
            key: dir.join(format!("{name}.key")),
        };
        for file in [&s.ca, &s.certificate, &s.key] {
            if !file.is_file() {
                return Err(format!(
                    "{}: no such file (make the run's certificates with scripts/study/make_certs.sh, docs/SCALING.md)",
                    file.display()
                ));
            }
        }
        Ok(s)
    }
}

/// Why an endpoint was refused.
pub fn check_endpoint(text: &str, secure: bool) -> Result<EndPoint, String> {
    let endpoint: EndPoint = text.parse().map_err(|e| format!("endpoint '{text}': {e}"))?;
    let (proto, address) = text.split_once('/').unwrap_or(("", text));
    match (proto, secure) {
        ("quic", true) => {}
        ("tcp", false) if is_loopback(address) => {}
        ("tcp", false) => {
            return Err(format!(
                "endpoint '{text}': plain TCP is allowed only on loopback; between machines give the run's certificates (--certs DIR) and a quic/ endpoint"
            ));
        }
        ("tcp" | "tls", true) => {
            return Err(format!(
                "endpoint '{text}': with certificates the link is QUIC (TLS 1.3, mutual authentication): write quic/{address}"
            ));
        }
        ("quic", false) => {
            return Err(format!(
                "endpoint '{text}': a quic/ endpoint needs the run's certificates (--certs DIR)"
            ));
        }
        _ => {
            return Err(format!(
                "endpoint '{text}' must be tcp/HOST:PORT (loopback) or quic/HOST:PORT"
            ));
        }
    }
    Ok(endpoint)
}

/// Whether `HOST:PORT` names a loopback address.
fn is_loopback(address: &str) -> bool {
    let host = address.rsplit_once(':').map_or(address, |(h, _)| h);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost" || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// Which side of the star a session is.
#[derive(Debug, Clone)]
pub enum Side {
    /// A host's daemon, listening on its endpoint.
    Listen(EndPoint),
    /// The world's side, connecting to every host (in the background: it waits for their
    /// tokens, and names the host that never answers).
    Connect(Vec<EndPoint>),
}

/// Opens a session on `side`, with TLS and access control when `security` is given.
pub fn open_session(side: &Side, security: Option<&LinkSecurity>) -> Result<Session, String> {
    let config = session_config(side, security).map_err(|e| format!("Zenoh configuration: {e}"))?;
    zenoh::open(config).wait().map_err(|e| match side {
        // Zenoh's message carries its source paths; the cause a user can act on is this one.
        Side::Listen(ep) if e.to_string().contains("Address already in use") => {
            format!("cannot listen on {ep}: the address is in use (another swarm host?)")
        }
        Side::Listen(ep) => format!("cannot listen on {ep}: {e}"),
        Side::Connect(_) => format!("cannot open the Zenoh session: {e}"),
    })
}

fn session_config(side: &Side, security: Option<&LinkSecurity>) -> zenoh::Result<Config> {
    let mut config = Config::default();
    config.insert_json5("mode", "\"peer\"")?;
    config.insert_json5("scouting/multicast/enabled", "false")?;
    config.insert_json5("scouting/gossip/enabled", "false")?;
    config.insert_json5("transport/link/tx/lease", &LINK_LEASE.as_millis().to_string())?;
    let list = |eps: &[EndPoint]| {
        let quoted: Vec<String> = eps.iter().map(|e| format!("\"{e}\"")).collect();
        format!("[{}]", quoted.join(","))
    };
    match side {
        Side::Listen(ep) => {
            config.insert_json5("listen/endpoints", &list(std::slice::from_ref(ep)))?;
            // A port in use: fail now, do not retry in the background.
            config.insert_json5("listen/exit_on_failure", "true")?;
            config.insert_json5("listen/timeout_ms", "0")?;
        }
        Side::Connect(eps) => {
            config.insert_json5("listen/endpoints", "[]")?;
            config.insert_json5("connect/endpoints", &list(eps))?;
            config.insert_json5("connect/exit_on_failure", "false")?;
            config.insert_json5("connect/timeout_ms", "0")?;
        }
    }
    if let Some(s) = security {
        let path = |p: &Path| format!("\"{}\"", p.display());
        config.insert_json5("transport/link/tls/root_ca_certificate", &path(&s.ca))?;
        config.insert_json5("transport/link/tls/enable_mtls", "true")?;
        config.insert_json5("transport/link/tls/listen_certificate", &path(&s.certificate))?;
        config.insert_json5("transport/link/tls/listen_private_key", &path(&s.key))?;
        config.insert_json5("transport/link/tls/connect_certificate", &path(&s.certificate))?;
        config.insert_json5("transport/link/tls/connect_private_key", &path(&s.key))?;
        // Hosts are named by their certificates, not by the addresses they are reached at.
        config.insert_json5("transport/link/tls/verify_name_on_connect", "false")?;
        config.insert_json5("access_control", ACCESS_RULES)?;
    }
    Ok(config)
}

/// Access control on every host's session: a peer that got through TLS (so its certificate was
/// signed by the run's CA) may declare, put and hold tokens only in the project's key space;
/// everything else is denied, both ways.
const ACCESS_RULES: &str = r#"{
  enabled: true,
  default_permission: "deny",
  rules: [{
    id: "urban-swarm",
    messages: ["put", "delete", "declare_subscriber", "liveliness_token", "declare_liveliness_subscriber", "liveliness_query", "query", "reply", "declare_queryable"],
    flows: ["egress", "ingress"],
    permission: "allow",
    key_exprs: ["urban-swarm/**"],
  }],
  subjects: [{ id: "tls-peers", link_protocols: ["quic"] }],
  policies: [{ rules: ["urban-swarm"], subjects: ["tls-peers"] }],
}"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_tcp_only_on_loopback_and_quic_only_with_certificates() {
        assert!(check_endpoint("tcp/127.0.0.1:7448", false).is_ok());
        assert!(check_endpoint("tcp/localhost:7448", false).is_ok());
        let e = check_endpoint("tcp/10.0.0.2:7448", false).unwrap_err();
        assert!(e.contains("only on loopback"), "{e}");
        assert!(check_endpoint("quic/10.0.0.2:7448", true).is_ok());
        let needs = check_endpoint("quic/10.0.0.2:7448", false).unwrap_err();
        assert!(needs.contains("certificates"), "{needs}");
        for text in ["tcp/10.0.0.2:7448", "tls/10.0.0.2:7448"] {
            let e = check_endpoint(text, true).unwrap_err();
            assert!(e.contains("quic/10.0.0.2:7448"), "{e}");
        }
        assert!(check_endpoint("udp/127.0.0.1:7448", false).is_err());
    }

    #[test]
    fn keys_name_the_run_the_host_and_the_vehicle() {
        assert_eq!(agent_of_token(&agent_token_key("r1", 12, 345)), Some((12, 345)));
        assert_eq!(agent_of_token("urban-swarm/run/r1/agent/12"), None);
        assert_eq!(agent_of_token("urban-swarm/run/r1/world"), None);
        assert_ne!(to_host_key("r1", "a"), to_host_key("r2", "a"));
        let secure = LinkSecurity {
            ca: "/x/ca.pem".into(),
            certificate: "/x/a.pem".into(),
            key: "/x/a.key".into(),
        };
        assert!(session_config(&Side::Listen("quic/127.0.0.1:1".parse().unwrap()), Some(&secure)).is_ok());
    }
}
