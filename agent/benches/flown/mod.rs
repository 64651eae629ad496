//! Solves met in closed-loop flights, recorded just before they were solved, for the benches
//! that solve them again (`solve_gap`, `newton_probe`, `gauss_newton_cost`).
// Each bench uses part of it.
#![allow(dead_code)]

use std::time::Duration;

use agent::replanner::solver::solve_constrained;
use agent::replanner::{Gate, HorizonProblem, Rollout, SolveLimits, SolveReport, Solver, input_set_for};
use config::Scenario;

use super::common::{self, flyer, map, polyline_reference};

/// The kinds of problem, in the order printed.
pub const KINDS: [&str; 4] = [
    "near buildings, a neighbour close",
    "near buildings, no neighbour close",
    "a neighbour close, no buildings",
    "neither",
];

/// One solve met in flight: the problem and warm start it was given, and what it did.
pub struct Flown {
    pub problem: HorizonProblem,
    pub warm: Vec<f64>,
    pub report: SolveReport,
}

/// Every solve of the vehicles over `seconds` of a flight, each vehicle hearing the others
/// within `range_m` every 40 ms.
fn record(
    m: &config::Map,
    flyers: &mut [common::Flyer],
    band: Option<(f64, f64)>,
    seconds: f64,
    range_m: f64,
) -> Vec<Flown> {
    let dt = 0.02;
    let mut out = Vec::new();
    for tick in 0..(seconds / dt) as usize {
        let t = tick as f64 * dt;
        if tick % 2 == 0 {
            common::exchange_states(flyers, t, range_m);
        }
        for f in flyers.iter_mut() {
            let mut given = None;
            let step = f
                .vehicle
                .step_observed(t, dt, &f.reference, m, band, |pr, warm| {
                    given = Some((pr.clone(), warm.to_vec()));
                })
                .expect("step");
            if let (Some((problem, warm)), Some(report)) = (given, step.solve) {
                out.push(Flown {
                    problem,
                    warm,
                    report,
                });
            }
        }
    }
    out
}

/// The kind of a problem (an index of [`KINDS`]), judged along its warm start.
pub fn kind(pr: &HorizonProblem, warm: &[f64]) -> usize {
    let n = pr.horizon;
    let mut rollout = Rollout::default();
    pr.rollout(warm, &mut rollout);
    let near_buildings = pr.walls.counts[..=n].iter().any(|&c| c > 0);
    let threshold = match pr.weights.vehicle_gate {
        Gate::Always => f64::INFINITY,
        Gate::Inside { d2_threshold } => d2_threshold,
    };
    let close = (0..=n).any(|k| {
        (0..pr.neighbours.count).any(|j| {
            let d = rollout.states[k].position_m - pr.neighbour_at(j, k);
            d.component_mul(&pr.weights.vehicle_g).dot(&d) < threshold
        })
    });
    match (near_buildings, close) {
        (true, true) => 0,
        (true, false) => 1,
        (false, true) => 2,
        (false, false) => 3,
    }
}

/// Every solve of two flights of the scenario `s`: the head-on pair in the 5 m alley, and the
/// crowd of four chased at `sw_warehouse`, 8 s each in the 3–5 m band.
pub fn solves_of_two_flights(s: &Scenario) -> Vec<Flown> {
    let m = map(s);
    let speed = s.vehicles.cruise_speed_mps;
    let (a, b) = ([101.0, 105.0, 4.0], [101.0, 155.0, 4.0]);
    let mut alley = [
        flyer(s, 0, polyline_reference(0.0, &[a, b], speed)),
        flyer(s, 1, polyline_reference(0.0, &[b, a], speed)),
    ];
    let mut problems = record(&m, &mut alley, Some((3.0, 5.0)), 8.0, f64::INFINITY);
    let mut crowd = common::crowd_at_the_warehouse(s);
    problems.extend(record(&m, &mut crowd, Some((3.0, 5.0)), 8.0, f64::INFINITY));
    problems
}

/// Every solve of the first 12 s of the scenario's formation (`[vehicles.formation]`, heading
/// east), hearing within the radio's sensing range: the loose formation flies 40 m east, then
/// each vehicle turns towards its team's split point (`[[teams]]` `split_m`), the members in
/// lanes 5 m apart at the team's altitude, as the default mission's teams part. Interior
/// vehicles of a 4 × 4 formation 10 m apart hear all fifteen others.
pub fn solves_of_the_formation(s: &Scenario) -> Vec<Flown> {
    let speed = s.vehicles.formation.speed_mps;
    let mut flyers = Vec::new();
    for team in &s.teams {
        let lanes = team.members.len() as f64;
        for (i, &id) in team.members.iter().enumerate() {
            let slot = s.start_state(id).position_m;
            let lane_y = team.split_m[1] + 5.0 * (0.5 * (lanes - 1.0) - i as f64);
            let turn = [slot[0] + 40.0, slot[1], slot[2]];
            let split = [team.split_m[0], lane_y, team.split_m[2]];
            flyers.push(common::flyer(
                s,
                id,
                polyline_reference(0.0, &[slot, turn, split], speed),
            ));
        }
    }
    flyers.sort_by_key(|f| f.vehicle.id);
    record(
        &common::open_air(s),
        &mut flyers,
        None,
        12.0,
        s.radio.sensing_range_m,
    )
}

/// The replanner's limits of the scenario `s` without its time budget: every exit is the
/// iterations', as in lockstep.
pub fn capped_limits(s: &Scenario) -> SolveLimits {
    SolveLimits {
        max_iterations: s.replanner.max_iterations,
        time_budget: Duration::from_secs(60),
        input_set: input_set_for(s),
        tolerance: 1e-4,
    }
}

/// Solves a copy of `pr` from `warm` through the barriers' augmented Lagrangian loop, as the
/// replanner does, starting from the penalty `rho`.
pub fn solve_copy<S: Solver>(
    solver: &mut S,
    pr: &HorizonProblem,
    warm: &[f64],
    limits: &SolveLimits,
    rho: f64,
) -> SolveReport {
    let mut p = pr.clone();
    p.barriers.penalty = rho;
    let mut u = warm.to_vec();
    solve_constrained(solver, &mut p, &mut u, limits, &mut Rollout::default()).expect("solve")
}
