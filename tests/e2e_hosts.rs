//! One run across several hosts, each a `swarm host` daemon with its own iceoryx2 domain,
//! talking Zenoh over loopback: the flight is the single host's to the byte, a host killed
//! mid-run is survived and leaves nothing behind, and a host without the run's certificate
//! never joins.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[path = "common.rs"]
mod common;
use common::{FOUR, LiveRun, OutDir, alive, sigkill, summary, swarm_run, wait_all_gone};

/// How long the polls for a dead host's processes and shared memory to be gone may take. A
/// deadline, not a speed asserted: the polls return as soon as everything is gone.
const CLEANUP_LIMIT: Duration = Duration::from_secs(60);

/// A `swarm host` daemon, ended when dropped.
struct Host {
    child: Child,
    name: String,
    endpoint: String,
}

impl Host {
    /// Starts host `name` on a free loopback port (`quic` with `certs`, else `tcp`), and waits
    /// until it says it listens.
    fn start(name: &str, certs: Option<&Path>) -> Host {
        let endpoint = match certs {
            Some(_) => format!("quic/127.0.0.1:{}", free_udp_port()),
            None => format!("tcp/127.0.0.1:{}", free_tcp_port()),
        };
        Host::start_in(name, certs, &endpoint, None)
    }

    /// Starts host `name` listening on `endpoint`, inside network namespace `netns` if given.
    fn start_in(name: &str, certs: Option<&Path>, endpoint: &str, netns: Option<&str>) -> Host {
        let endpoint = endpoint.to_string();
        let mut cmd = match netns {
            // `ip netns exec` execs the command: the child is the daemon itself.
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns, env!("CARGO_BIN_EXE_swarm")]);
                c
            }
            None => Command::new(env!("CARGO_BIN_EXE_swarm")),
        };
        cmd.args(["host", "--name", name, "--listen", &endpoint]);
        if let Some(dir) = certs {
            cmd.arg("--certs").arg(dir);
        }
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start swarm host");
        let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
        let first = lines.next().expect("the host says it listens").expect("utf-8");
        assert!(first.contains("listening on"), "{first}");
        std::thread::spawn(move || for _ in lines.map_while(Result::ok) {});
        Host {
            child,
            name: name.to_string(),
            endpoint,
        }
    }

    /// `NAME=ENDPOINT` for `--hosts`.
    fn spec(&self) -> String {
        format!("{}={}", self.name, self.endpoint)
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        // Safety: kill only signals our own child.
        unsafe {
            libc::kill(self.child.id() as i32, libc::SIGTERM);
        }
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A network namespace joined to this one by a veth pair, deleted (with the pair) when dropped.
struct Netns {
    name: String,
    /// This side's end of the pair.
    here: String,
    /// The namespace's address.
    address: String,
}

fn ip(args: &[&str]) {
    let status = Command::new("ip").args(args).status().expect("ip (iproute2)");
    assert!(
        status.success(),
        "ip {args:?} failed: this test needs root and ip netns"
    );
}

impl Netns {
    fn new() -> Netns {
        let id = std::process::id() % 200 + 20;
        let name = format!("us-hosts-{id}");
        let (here, there) = (format!("vush{id}"), format!("vusn{id}"));
        let _ = Command::new("ip").args(["netns", "del", &name]).status();
        ip(&["netns", "add", &name]);
        let ns = Netns {
            name,
            here,
            address: format!("10.77.{id}.2"),
        };
        ip(&["link", "add", &ns.here, "type", "veth", "peer", "name", &there]);
        ip(&["link", "set", &there, "netns", &ns.name]);
        ip(&["addr", "add", &format!("10.77.{id}.1/30"), "dev", &ns.here]);
        ip(&["link", "set", &ns.here, "up"]);
        let inside = |args: &[&str]| {
            let mut all = vec!["netns", "exec", &ns.name, "ip"];
            all.extend_from_slice(args);
            ip(&all);
        };
        inside(&["addr", "add", &format!("{}/30", ns.address), "dev", &there]);
        inside(&["link", "set", &there, "up"]);
        inside(&["link", "set", "lo", "up"]);
        ns
    }

    /// Cuts the link: this side's end goes down.
    fn cut(&self) {
        ip(&["link", "set", &self.here, "down"]);
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        let _ = Command::new("ip").args(["netns", "del", &self.name]).status();
    }
}

fn free_tcp_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("a free port");
    l.local_addr().expect("address").port()
}

fn free_udp_port() -> u16 {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").expect("a free port");
    s.local_addr().expect("address").port()
}

fn md5_of(path: &Path) -> String {
    let out = Command::new("md5sum").arg(path).output().expect("md5sum");
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .next()
        .unwrap_or_default()
        .to_string()
}

/// The (role, pid) of every vehicle the launcher says a host started (`host b: agent 0 PID, …`).
fn host_agents(stdout: &[String], host: &str) -> Vec<(String, i32)> {
    let prefix = format!("host {host}: agent ");
    let line = stdout
        .iter()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no vehicles of host {host} in {stdout:?}"));
    line[format!("host {host}: ").len()..]
        .split(", ")
        .map(|e| {
            let (role, pid) = e.rsplit_once(' ').expect("role pid");
            (role.to_string(), pid.parse().expect("pid"))
        })
        .collect()
}

/// The shared-memory files and root of run `run`'s domain on host `host`.
fn domain_files(run: &str, host: &Host) -> Vec<String> {
    let domain = hosts::daemon::domain_run(host.child.id(), run, &host.name);
    let mut files = config::ipc::leftover_run_files(&domain);
    let root = config::ipc::run_root(&domain);
    if Path::new(&root).exists() {
        files.push(root);
    }
    files
}

/// Waits until the domain of run `run` on host `host` has no shared memory and no root left.
fn domain_left(run: &str, host: &Host, limit: Duration) -> Vec<String> {
    let deadline = Instant::now() + limit;
    loop {
        let left = domain_files(run, host);
        if left.is_empty() || Instant::now() > deadline {
            return left;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The four-UAV run of `out` lost one host's two vehicles, and the other two arrived with no
/// collision.
fn assert_host_lost_and_the_rest_arrived(out: &Path) {
    let s = summary(out);
    assert_eq!(s["lost"], 2, "{s}");
    assert_eq!(s["arrived"], 2, "{s}");
    for kind in ["vehicle_collisions", "building_collisions", "ground_collisions"] {
        assert_eq!(s[kind], 0, "{kind}: {s}");
    }
}

#[test]
fn two_hosts_fly_the_single_host_flight_to_the_byte() {
    let one = OutDir::new("hosts-one");
    let result = swarm_run(FOUR, &one.0, &["--no-mcap"]);
    assert_eq!(
        result.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let (a, b) = (Host::start("a", None), Host::start("b", None));
    let two = OutDir::new("hosts-two");
    let hosts = format!("{},{}", a.spec(), b.spec());
    let result = swarm_run(FOUR, &two.0, &["--no-mcap", "--hosts", &hosts]);
    let stdout = String::from_utf8_lossy(&result.stdout);
    assert_eq!(
        result.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&result.stderr)
    );
    assert!(stdout.contains("placement: host a: 2 vehicles"), "{stdout}");
    assert_eq!(
        md5_of(&one.0.join("flight.csv")),
        md5_of(&two.0.join("flight.csv"))
    );
    let s = summary(&two.0);
    assert_eq!(s["arrived"], 4);
    assert_eq!(s["hosts"]["answered_at_end"], 2);
    assert!(
        s["hosts"]["world_side"]["frames_in"].as_u64().unwrap_or(0) > 0,
        "{s}"
    );
    assert_eq!(s["hosts"]["per_host"][0]["files_left"], 0);
    let processes = std::fs::read_to_string(two.0.join("processes.csv")).expect("processes.csv");
    assert_eq!(
        processes.lines().filter(|l| l.ends_with(",a")).count(),
        2,
        "{processes}"
    );
    assert_eq!(
        processes.lines().filter(|l| l.ends_with(",b")).count(),
        2,
        "{processes}"
    );
    assert!(
        processes
            .lines()
            .all(|l| l.contains("exit status: 0") || l.starts_with("role")),
        "{processes}"
    );
}

#[test]
fn a_host_killed_mid_run_loses_its_vehicles_and_leaves_nothing() {
    let (a, b) = (Host::start("a", None), Host::start("b", None));
    let out = OutDir::new("hosts-killed");
    let hosts = format!("{},{}", a.spec(), b.spec());
    // Paced, so that the host dies mid-flight: about 10 s of simulated time in, of a mission
    // of about 19 s.
    let mut run = LiveRun::start(&out.0, &["--no-mcap", "--speed", "2", "--hosts", &hosts]);
    let b_agents = host_agents(&run.stdout, "b");
    assert_eq!(b_agents.len(), 2, "{:?}", run.stdout);
    std::thread::sleep(Duration::from_secs(5));
    assert!(
        !domain_files(&run.run, &b).is_empty(),
        "host b's domain is where the test looks"
    );
    sigkill(b.child.id() as i32);
    let code = run.wait(Duration::from_secs(120));
    assert_eq!(code, Some(0), "the survivors fly on and arrive");
    assert_host_lost_and_the_rest_arrived(&out.0);
    let events = std::fs::read_to_string(out.0.join("events.csv")).expect("events.csv");
    assert_eq!(
        events
            .lines()
            .filter(|l| l.contains(",lost,") && l.contains("its host reported it gone"))
            .count(),
        2,
        "{events}"
    );
    assert!(
        wait_all_gone(&b_agents, CLEANUP_LIMIT).is_empty(),
        "host b's vehicles ended"
    );
    let left = domain_left(&run.run, &b, CLEANUP_LIMIT);
    assert!(left.is_empty(), "host b's shared memory removed: {left:?}");
    let left = domain_left(&run.run, &a, CLEANUP_LIMIT);
    assert!(left.is_empty(), "host a's shared memory removed: {left:?}");
    assert!(config::ipc::leftover_run_files(&run.run).is_empty());
    assert!(!alive(run.pid("world")));
}

#[test]
fn a_host_without_the_runs_certificate_cannot_join() {
    let dir = OutDir::new("hosts-certs");
    let (run_ca, stranger) = (dir.0.join("run"), dir.0.join("stranger"));
    make_certs(&run_ca, &["launcher", "a"]);
    make_certs(&stranger, &["b"]);
    let a = Host::start("a", Some(&run_ca));
    let b = Host::start("b", Some(&stranger));
    let out = dir.0.join("out");
    let certs = run_ca.to_string_lossy().into_owned();
    let hosts = format!("{},{}", a.spec(), b.spec());
    let result = swarm_run(FOUR, &out, &["--no-mcap", "--certs", &certs, "--hosts", &hosts]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    let said: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(said.len(), 1, "{stderr}");
    assert!(said[0].contains(&format!("host b ({})", b.endpoint)), "{stderr}");
    assert!(!said[0].contains("host a"), "{stderr}");
    assert!(!out.join("flight.csv").exists(), "the run never started");
    // A plain-TCP host cannot be named in a run with certificates at all.
    let result = swarm_run(FOUR, &out, &["--certs", &certs, "--hosts", "c=tcp/127.0.0.1:1"]);
    assert_eq!(result.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&result.stderr).contains("write quic/127.0.0.1:1"));
}

fn make_certs(dir: &Path, names: &[&str]) {
    let status = Command::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scripts/study/make_certs.sh"
    ))
    .arg(dir)
    .args(names)
    .stdout(Stdio::null())
    .status()
    .expect("make_certs.sh");
    assert!(status.success());
}

#[test]
fn a_host_whose_link_is_cut_is_lost_and_ends_its_part_of_the_run() {
    let dir = OutDir::new("hosts-cut");
    let certs = dir.0.join("certs");
    make_certs(&certs, &["launcher", "a", "b"]);
    let ns = Netns::new();
    let a = Host::start("a", Some(&certs));
    let b_endpoint = format!("quic/{}:7448", ns.address);
    let b = Host::start_in("b", Some(&certs), &b_endpoint, Some(&ns.name));
    let out = dir.0.join("out");
    let hosts = format!("{},{}", a.spec(), b.spec());
    let certs_arg = certs.to_string_lossy().into_owned();
    let mut run = LiveRun::start(
        &out,
        &[
            "--no-mcap",
            "--speed",
            "2",
            "--certs",
            &certs_arg,
            "--hosts",
            &hosts,
        ],
    );
    let b_agents = host_agents(&run.stdout, "b");
    std::thread::sleep(Duration::from_secs(5));
    assert!(
        !domain_files(&run.run, &b).is_empty(),
        "host b's domain is where the test looks"
    );
    ns.cut();
    let code = run.wait(Duration::from_secs(120));
    assert_eq!(code, Some(0), "the survivors fly on and arrive");
    assert_host_lost_and_the_rest_arrived(&out);
    // Host b lives on behind the cut: it sees the world's token go, ends its vehicles and
    // cleans its domain by itself.
    assert!(
        wait_all_gone(&b_agents, CLEANUP_LIMIT).is_empty(),
        "host b's vehicles ended"
    );
    assert!(
        domain_left(&run.run, &b, CLEANUP_LIMIT).is_empty(),
        "host b cleaned up"
    );
    assert!(alive(b.child.id() as i32), "host b's daemon serves on");
}
