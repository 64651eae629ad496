//! How far a capped solve stops from the optimum: problems recorded in closed-loop flights
//! (a head-on pair in the 5 m alley, and the crowd of four chased at `sw_warehouse`) are
//! solved from their in-flight warm start with the scenario's iteration cap and with 2 000
//! iterations; prints the relative cost gap at p50 / p99 / max and the exits, per solver.
//!
//! `cargo bench -p agent --bench solve_gap` (a plain program: figures, not timings).

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Duration;

use agent::replanner::{HorizonProblem, SolveExit, SolveLimits, input_set_for};
use agent::{Panoc, ProjectedGradient, Solver};
use common::{flyer, map, polyline_reference, scenario};

/// The problems (with their in-flight warm starts) every vehicle solved with a neighbour in
/// range, over `seconds` of a flight of `flyers`.
fn record(
    m: &config::Map,
    flyers: &mut [common::Flyer],
    band: Option<(f64, f64)>,
    seconds: f64,
) -> Vec<(HorizonProblem, Vec<f64>)> {
    let dt = 0.02;
    let mut out = Vec::new();
    for tick in 0..(seconds / dt) as usize {
        let t = tick as f64 * dt;
        if tick % 2 == 0 {
            common::exchange_states(flyers, t, f64::INFINITY);
        }
        for f in flyers.iter_mut() {
            // The warm start this solve will use: the last plan shifted, as the replanner does.
            let due = f.vehicle.replanner().due(t);
            let warm = f.vehicle.replanner().plan().map(|p| {
                let n = p.horizon;
                let shift = (((t - p.start_time_s) / p.dt_s).round().max(0.0) as usize).min(n);
                let mut w = vec![0.0; 3 * n];
                for k in 0..n {
                    let src = (k + shift).min(n - 1);
                    w[3 * k..3 * k + 3].copy_from_slice(&p.inputs_mps2[3 * src..3 * src + 3]);
                }
                w
            });
            f.vehicle.step(t, dt, &f.reference, m, band).expect("step");
            let pr = f.vehicle.replanner().problem();
            if due && pr.neighbours.count > 0 {
                let n = pr.decision_len();
                out.push((pr.clone(), warm.unwrap_or_else(|| vec![0.0; n])));
            }
        }
    }
    out
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let s = scenario();
    let m = map(&s);
    let speed = s.vehicles.cruise_speed_mps;
    let mut problems = Vec::new();
    let (a, b) = ([101.0, 105.0, 4.0], [101.0, 155.0, 4.0]);
    let mut alley = [
        flyer(&s, 0, polyline_reference(0.0, &[a, b], speed)),
        flyer(&s, 1, polyline_reference(0.0, &[b, a], speed)),
    ];
    problems.extend(record(&m, &mut alley, Some((3.0, 5.0)), 8.0));
    let mut crowd = common::crowd_at_the_warehouse(&s);
    problems.extend(record(&m, &mut crowd, Some((3.0, 5.0)), 8.0));
    let capped = SolveLimits {
        max_iterations: s.replanner.max_iterations,
        time_budget: Duration::from_secs(10),
        input_set: input_set_for(&s),
        tolerance: 1e-4,
    };
    let converged = SolveLimits {
        max_iterations: 2000,
        tolerance: 1e-7,
        ..capped
    };
    println!(
        "{} problems with a neighbour in range (alley head-on, crowd at sw_warehouse); cap {} iterations",
        problems.len(),
        capped.max_iterations
    );
    println!("| solver | gap p50 | gap p99 | gap max | converged within the cap | capped | stalled |");
    println!("|---|---|---|---|---|---|---|");
    for solver in ["projected_gradient", "panoc"] {
        let mut gaps = Vec::new();
        let mut exits = [0usize; 4];
        for (pr, warm) in &problems {
            let n = pr.decision_len();
            let solve = |limits: &SolveLimits| -> (f64, SolveExit) {
                let mut u = warm.clone();
                let r = if solver == "panoc" {
                    Panoc::new(pr.horizon, limits.tolerance).solve(pr, &mut u, limits)
                } else {
                    ProjectedGradient::default().solve(pr, &mut u, limits)
                }
                .expect("solve");
                (pr.cost(&u[..n]), r.exit)
            };
            let (c_cap, exit) = solve(&capped);
            let (c_best, _) = solve(&converged);
            let best = c_best.min(c_cap);
            gaps.push((c_cap - best) / best.abs().max(1e-9));
            exits[exit.index()] += 1;
        }
        gaps.sort_by(f64::total_cmp);
        println!(
            "| {solver} | {:.2} % | {:.2} % | {:.2} % | {} | {} | {} |",
            100.0 * percentile(&gaps, 0.5),
            100.0 * percentile(&gaps, 0.99),
            100.0 * gaps[gaps.len() - 1],
            exits[0],
            exits[1],
            exits[3]
        );
    }
}
