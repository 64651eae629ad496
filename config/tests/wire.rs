//! The wire types: their layout is pinned, and each crosses a process boundary through
//! iceoryx2 unchanged.
//!
//! The round trip re-runs this test binary as the publisher process (selected by an
//! environment variable), so it needs nothing but the test itself.

use std::io::{BufRead, BufReader, Read};
use std::mem::{align_of, size_of};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use config::ServiceNames;
use config::ipc::{RunLimits, run_config};
use config::wire::{
    Assignment, ClockTick, ObstacleReport, ReplanRequest, StepReport, TelemetrySample, Uplink, UplinkKind,
    VehicleState,
};
use iceoryx2::prelude::*;

const CHILD_ENV: &str = "URBAN_SWARM_WIRE_CHILD_RUN";

#[test]
fn wire_types_have_fixed_size_and_alignment() {
    assert_eq!((size_of::<VehicleState>(), align_of::<VehicleState>()), (152, 8));
    assert_eq!(
        (size_of::<TelemetrySample>(), align_of::<TelemetrySample>()),
        (128, 8)
    );
    assert_eq!((size_of::<ClockTick>(), align_of::<ClockTick>()), (32, 8));
    assert_eq!((size_of::<StepReport>(), align_of::<StepReport>()), (128, 8));
    assert_eq!((size_of::<Assignment>(), align_of::<Assignment>()), (48, 8));
    assert_eq!(
        (size_of::<ObstacleReport>(), align_of::<ObstacleReport>()),
        (136, 8)
    );
    assert_eq!((size_of::<ReplanRequest>(), align_of::<ReplanRequest>()), (48, 8));
    assert_eq!(
        (
            size_of::<config::wire::PredictionSample>(),
            align_of::<config::wire::PredictionSample>()
        ),
        (248, 8)
    );
    assert_eq!((size_of::<Uplink>(), align_of::<Uplink>()), (696, 8));
    assert_eq!(
        (
            size_of::<config::wire::Departure>(),
            align_of::<config::wire::Departure>()
        ),
        (8, 4)
    );
}

#[test]
fn an_uplink_names_its_sender_whatever_its_kind() {
    let report = StepReport {
        id: 7,
        ..StepReport::default()
    };
    assert_eq!(Uplink::ready(report).sender(), Some(7));
    let obstacle = ObstacleReport {
        observer: 3,
        ..ObstacleReport::default()
    };
    assert_eq!(Uplink::obstacle(obstacle).sender(), Some(3));
    let replan = ReplanRequest {
        vehicle: 5,
        ..ReplanRequest::default()
    };
    assert_eq!(Uplink::replan(replan).sender(), Some(5));
    let bad = Uplink {
        kind: 99,
        ..Uplink::default()
    };
    assert_eq!(bad.sender(), None);
}

#[test]
fn wire_type_names_are_stable() {
    // Safety: type_name only returns the literal given to the derive.
    unsafe {
        assert_eq!(VehicleState::type_name(), "urban_swarm::VehicleState@3");
        assert_eq!(TelemetrySample::type_name(), "urban_swarm::TelemetrySample@2");
        assert_eq!(ClockTick::type_name(), "urban_swarm::ClockTick@2");
        assert_eq!(StepReport::type_name(), "urban_swarm::StepReport@7");
        assert_eq!(Assignment::type_name(), "urban_swarm::Assignment@1");
        assert_eq!(ObstacleReport::type_name(), "urban_swarm::ObstacleReport@1");
        assert_eq!(ReplanRequest::type_name(), "urban_swarm::ReplanRequest@1");
        assert_eq!(Uplink::type_name(), "urban_swarm::Uplink@4");
    }
}

fn samples() -> (
    VehicleState,
    TelemetrySample,
    ClockTick,
    StepReport,
    ObstacleReport,
) {
    (
        VehicleState {
            sequence: 7,
            tick: 42,
            time_s: 0.84,
            position_m: [1.5, -2.25, 4.0],
            velocity_mps: [10.0, 0.5, -0.125],
            id: 3,
            mode: 1,
            // An intent whose every value differs, so a field out of place shows.
            intent_m: [
                [2.5, -2.0, 4.0],
                [9.0, -1.5, 4.25],
                [16.5, -1.0, 4.5],
                [24.0, -0.5, 4.75],
            ],
            intent_step_ms: 750,
            goal_plan_s: 60.25,
            mouth_m: [30.25, -2.0, 4.5],
            mouth_plan_s: 15.5,
        },
        TelemetrySample {
            tick: 42,
            time_s: 0.84,
            position_m: [1.0, 2.0, 3.0],
            velocity_mps: [4.0, 5.0, 6.0],
            attitude_rad: [0.1, -0.2, 0.3],
            reference_m: [1.1, 2.1, 3.1],
            id: 15,
            mode: 0,
            safety: 0,
            reserved: 0,
        },
        ClockTick {
            tick: u64::MAX - 1,
            until: u64::MAX,
            time_s: 123.456,
            command: 1,
            reserved: 0,
        },
        StepReport {
            tick: 9,
            solve_time_ns: 1_234_567,
            solve_cpu_ns: 1_000_000,
            id: 2,
            iterations: 31,
            messages_sent: 100,
            messages_received: 250,
            messages_out_of_range: 12,
            deadline_misses: 0,
            messages_lost: 3,
            messages_rejected: [1, 0, 2, 0, 0, 7, 0],
            loop_late_p99_us: 850,
            loop_late_max_us: 4_100,
            solve_exits: [40, 9, 0, 1],
            safety_interventions: 17,
            safety_causes: [9, 2, 11],
            reserved: 0,
            flags: 3,
        },
        obstacle_sample(),
    )
}

/// An obstacle report whose every value differs, so a field out of place shows.
fn obstacle_sample() -> ObstacleReport {
    ObstacleReport {
        tick: 11,
        time_s: 0.22,
        center_m: [60.5, -12.25],
        velocity_mps: [0.5, -1.0],
        half_size_m: [2.0, 3.5],
        base_m: 0.0,
        top_m: 18.0,
        range_m: 14.75,
        observer_m: [50.0, -20.0, 6.0],
        track: 5,
        shape: 1,
        kind: 2,
        observer: 9,
        blocks_path: 1,
        reserved: 0,
    }
}

fn node_for(run: &str, root: &str) -> Node<ipc::Service> {
    let config = run_config(run, root, RunLimits::for_agents(4)).expect("run config");
    NodeBuilder::new()
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("node")
}

macro_rules! service {
    ($node:expr, $name:expr, $ty:ty) => {
        $node
            .service_builder(&ServiceName::new($name.name()).expect("service name"))
            .publish_subscribe::<$ty>()
            .open_or_create()
            .expect("service")
    };
}

/// The publisher side, run in the child process.
fn publish_all(run: &str, root: &str) {
    let node = node_for(run, root);
    let names = ServiceNames::new(run);
    let (state, telemetry, tick, report, obstacle) = samples();
    let s1 = service!(node, names.radio_cell(-1, 2), VehicleState);
    let s2 = service!(node, names.uplink(), Uplink);
    let s3 = service!(node, names.clock(), ClockTick);
    let s4 = service!(node, names.sensor(0), ObstacleReport);
    let p1 = s1.publisher_builder().create().expect("publisher");
    let p2 = s2.publisher_builder().create().expect("publisher");
    let p3 = s3.publisher_builder().create().expect("publisher");
    let p4 = s4.publisher_builder().create().expect("publisher");
    p1.send_copy(state).expect("send");
    p2.send_copy(Uplink::step(report, telemetry)).expect("send");
    p2.send_copy(Uplink::obstacle(obstacle)).expect("send");
    p3.send_copy(tick).expect("send");
    p4.send_copy(obstacle).expect("send");
    // The harness may print its own text on this line first, so the marker is searched for.
    println!("URBAN_SWARM_WIRE_SENT");
    // Keep the publishers (and their data segments) alive until the parent has read.
    let mut rest = Vec::new();
    let _ = std::io::stdin().read_to_end(&mut rest);
}

fn receive_one<T: std::fmt::Debug + Copy + ZeroCopySend>(
    sub: &iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
) -> T {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(sample) = sub.receive().expect("receive") {
            return *sample;
        }
        assert!(Instant::now() < deadline, "no sample arrived within 10 s");
        std::thread::sleep(Duration::from_millis(1));
    }
}

#[test]
fn every_wire_type_round_trips_between_two_processes() {
    if let Ok(run) = std::env::var(CHILD_ENV) {
        let root = std::env::var("URBAN_SWARM_WIRE_CHILD_ROOT").expect("root");
        publish_all(&run, &root);
        return;
    }
    let run = format!("wire-{}", std::process::id());
    let root = format!("{}/urban-swarm-test-{run}/", std::env::temp_dir().display());
    std::fs::create_dir_all(&root).expect("root dir");
    let _cleanup = RemoveOnDrop(root.clone());
    let node = node_for(&run, &root);
    let names = ServiceNames::new(&run);
    let s1 = service!(node, names.radio_cell(-1, 2), VehicleState);
    let s2 = service!(node, names.uplink(), Uplink);
    let s3 = service!(node, names.clock(), ClockTick);
    let s4 = service!(node, names.sensor(0), ObstacleReport);
    let r1 = s1.subscriber_builder().create().expect("subscriber");
    let r2 = s2.subscriber_builder().create().expect("subscriber");
    let r3 = s3.subscriber_builder().create().expect("subscriber");
    let r4 = s4.subscriber_builder().create().expect("subscriber");

    let mut child = Command::new(std::env::current_exe().expect("test binary"))
        .args([
            "--exact",
            "every_wire_type_round_trips_between_two_processes",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &run)
        .env("URBAN_SWARM_WIRE_CHILD_ROOT", &root)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn publisher process");
    let stdout = child.stdout.take().expect("child stdout");
    let mut child_out = BufReader::new(stdout);
    let sent = child_out
        .by_ref()
        .lines()
        .map_while(Result::ok)
        .any(|l| l.contains("URBAN_SWARM_WIRE_SENT"));
    assert!(sent, "publisher process ended without sending");
    assert_ne!(child.id(), std::process::id());

    let (state, telemetry, tick, report, obstacle) = samples();
    assert_eq!(receive_one(&r1), state);
    let step = receive_one(&r2);
    assert_eq!(UplinkKind::from_wire(step.kind), Some(UplinkKind::Step));
    assert_eq!((step.report, step.telemetry), (report, telemetry));
    let share = receive_one(&r2);
    assert_eq!(UplinkKind::from_wire(share.kind), Some(UplinkKind::Obstacle));
    assert_eq!(share.obstacle, obstacle);
    assert_eq!(receive_one(&r3), tick);
    assert_eq!(receive_one(&r4), obstacle);

    drop(child.stdin.take());
    // Drain the child's remaining output so its harness can finish writing.
    let _ = std::io::copy(&mut child_out, &mut std::io::sink());
    let status = child.wait().expect("wait publisher");
    assert!(status.success(), "publisher process failed: {status}");
    drop((r1, r2, r3, r4, s1, s2, s3, s4, node));
    // Every port is gone: only the run's own management segment may remain, and cleaning the
    // run removes it.
    let left = config::ipc::leftover_run_files(&run);
    assert!(
        left.iter().all(|n| n.ends_with(".global_mgmt")),
        "segments left behind: {left:?}"
    );
    config::ipc::remove_run_files(&run, &root).expect("clean run");
    let left = config::ipc::leftover_run_files(&run);
    assert!(left.is_empty(), "shared memory left behind: {left:?}");
}

/// Removes the run's iceoryx2 root even when an assertion fails.
struct RemoveOnDrop(String);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
