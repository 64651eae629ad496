//! Helpers shared by the agent's in-process tests: the scenario, hand-built references and a
//! small multi-vehicle harness that shares states every broadcast period.
#![allow(dead_code)]

use std::path::PathBuf;

use agent::{PlantKind, Vehicle};
use config::{Map, ReferencePath, Scenario};
use nalgebra::Vector3;

/// The Fort Benning scenario as shipped (its [replanner] values were tuned by these tests).
pub fn scenario() -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/fort_benning.toml");
    config::load_scenario(&path).expect("fort_benning.toml loads")
}

/// The scenario's map.
pub fn map(s: &Scenario) -> Map {
    Map::from_spec(&s.map)
}

/// An empty map (open air) with the scenario's bounds.
pub fn open_air(s: &Scenario) -> Map {
    let mut spec = s.map.clone();
    spec.buildings.clear();
    Map::from_spec(&spec)
}

/// A reference along the polyline `points` at constant `speed_mps`, sampled every 0.1 s.
pub fn polyline_reference(start_time_s: f64, points: &[[f64; 3]], speed_mps: f64) -> ReferencePath {
    let step_s = 0.1;
    let mut positions = Vec::new();
    let mut velocities = Vec::new();
    for w in points.windows(2) {
        let a = Vector3::from(w[0]);
        let b = Vector3::from(w[1]);
        let length = (b - a).norm();
        let dir = (b - a) / length;
        let samples = (length / (speed_mps * step_s)).floor() as usize;
        for k in 0..samples {
            let p = a + dir * (k as f64 * speed_mps * step_s);
            positions.push([p.x, p.y, p.z]);
            velocities.push([dir.x * speed_mps, dir.y * speed_mps, dir.z * speed_mps]);
        }
    }
    let end = points[points.len() - 1];
    positions.push(end);
    velocities.push([0.0; 3]);
    ReferencePath {
        start_time_s,
        step_s,
        positions_m: positions,
        velocities_mps: velocities,
    }
}

/// One vehicle of a multi-vehicle test with its own reference.
pub struct Flyer {
    /// The agent.
    pub vehicle: Vehicle,
    /// Its reference path.
    pub reference: ReferencePath,
}

/// What a multi-vehicle run measured.
#[derive(Debug, Clone, Copy)]
pub struct RunFigures {
    /// Smallest centre distance between any two vehicles (m).
    pub min_separation_m: f64,
    /// Smallest clearance to any building (m), infinity without buildings nearby.
    pub min_clearance_m: f64,
    /// Largest distance of any vehicle from its goal at the end (m).
    pub max_goal_error_m: f64,
    /// Largest solve time seen (s).
    pub max_solve_s: f64,
    /// Mean solve time (s).
    pub mean_solve_s: f64,
}

/// Builds a flyer with the helicopter plant at `start` moving along the reference's first
/// velocity.
pub fn flyer(s: &Scenario, id: u32, reference: ReferencePath) -> Flyer {
    let start = Vector3::from(reference.positions_m[0]);
    let v0 = Vector3::from(reference.velocities_mps[0]);
    let mut vehicle = Vehicle::at(s, id, PlantKind::Helicopter, start, v0).expect("vehicle builds");
    // As in a lockstep run: a wall-time budget would make the flight depend on the machine's
    // load (a solve cut short on a busy machine flies another trajectory).
    vehicle.lift_time_budget();
    Flyer { vehicle, reference }
}

/// Every flyer hears every other within `range_m` at time `t`: an ideal radio, in process.
pub fn exchange_states(flyers: &mut [Flyer], t: f64, range_m: f64) {
    let states: Vec<(u32, Vector3<f64>, Vector3<f64>)> = flyers
        .iter()
        .map(|f| (f.vehicle.id, f.vehicle.position_m(), f.vehicle.velocity_mps()))
        .collect();
    for f in flyers.iter_mut() {
        let own = f.vehicle.position_m();
        for &(id, p, v) in &states {
            if id != f.vehicle.id && (p - own).norm() <= range_m {
                f.vehicle.neighbours_mut().update(id, t, p, v);
            }
        }
    }
}

/// Runs the flyers in lockstep for `duration_s` at the scenario's tick, sharing states every
/// `broadcast_s` within the sensing range. `trace` is called with (time, positions) each tick.
pub fn run(
    s: &Scenario,
    map: &Map,
    flyers: &mut [Flyer],
    band: Option<(f64, f64)>,
    duration_s: f64,
    mut trace: impl FnMut(f64, &[Vector3<f64>]),
) -> RunFigures {
    let dt = s.clock.tick_ms as f64 / 1000.0;
    let broadcast_every = (s.radio.broadcast_period_ms / s.clock.tick_ms).max(1) as usize;
    let ticks = (duration_s / dt).round() as usize;
    let mut min_sep = f64::INFINITY;
    let mut min_clear = f64::INFINITY;
    let mut max_solve: f64 = 0.0;
    let mut sum_solve = 0.0;
    let mut solves = 0usize;
    let mut positions = vec![Vector3::zeros(); flyers.len()];
    for tick in 0..ticks {
        let t = tick as f64 * dt;
        if tick % broadcast_every == 0 {
            exchange_states(flyers, t, s.radio.sensing_range_m);
        }
        for (i, f) in flyers.iter_mut().enumerate() {
            let out = f
                .vehicle
                .step(t, dt, &f.reference, map, band)
                .expect("step succeeds");
            if let Some(r) = out.solve {
                max_solve = max_solve.max(r.solve_time_s);
                sum_solve += r.solve_time_s;
                solves += 1;
            }
            positions[i] = out.position_m;
            if let Some(c) = map.clearance(out.position_m, 10.0) {
                min_clear = min_clear.min(c.distance_m);
            }
        }
        for i in 0..positions.len() {
            for j in i + 1..positions.len() {
                min_sep = min_sep.min((positions[i] - positions[j]).norm());
            }
        }
        trace(t + dt, &positions);
    }
    let max_goal = flyers
        .iter()
        .map(|f| {
            let goal = Vector3::from(*f.reference.positions_m.last().expect("non-empty reference"));
            (f.vehicle.position_m() - goal).norm()
        })
        .fold(0.0, f64::max);
    RunFigures {
        min_separation_m: min_sep,
        min_clearance_m: min_clear,
        max_goal_error_m: max_goal,
        max_solve_s: max_solve,
        mean_solve_s: if solves > 0 {
            sum_solve / solves as f64
        } else {
            0.0
        },
    }
}

/// The crowd of docs/REPLANNER.md §5: a leader 6 m ahead of three followers, all with
/// references straight through `sw_warehouse` (8 m tall) inside the 3–5 m band at cruise speed.
pub fn crowd_at_the_warehouse(s: &Scenario) -> Vec<Flyer> {
    let speed = s.vehicles.cruise_speed_mps;
    let line = |id: u32, x0: f64, y: f64| {
        flyer(
            s,
            id,
            polyline_reference(0.0, &[[x0, y, 4.0], [x0 + 90.0, y, 4.0]], speed),
        )
    };
    vec![
        line(0, 6.0, 60.0),
        line(1, 0.0, 57.0),
        line(2, 0.0, 60.0),
        line(3, 0.0, 63.0),
    ]
}
