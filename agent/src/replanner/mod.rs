//! The model predictive trajectory replanner of paper §II (Eq. 3–8), run on every vehicle.
//!
//! Each solve: sample the reference at the N+1 step times; take the nearest neighbours within
//! the sensing range and predict them by Eq. 8; shift the last solution one period forward as
//! the warm start, roll it out, and fix the nearest building surface points of each *warm-start*
//! predicted position for the whole solve (one map query per step per solve rather than per
//! iteration; the points move with the plan from one solve to the next); then minimise V over the
//! input set the controller can follow ([`InputSet`]) with the configured solver, bounded by an
//! iteration cap and a wall-time budget.

pub mod barriers;
pub mod cost;
mod guard;
pub mod input_set;
pub mod model;
pub mod newton;
mod panoc;
pub mod problem;
mod select;
pub mod solver;
mod walls;

pub use cost::{CostWeights, Gate};
pub use guard::{BARRIER_REACH_M, BarrierSpec, PLAN_RATE_SHARE, controller_gains_for, deliverable_for};
pub use input_set::InputSet;
pub use model::{MAX_DECISION, MAX_HORIZON, TranslationalState};
pub use newton::GaussNewton;
pub use panoc::Panoc;
pub use problem::{HorizonProblem, MAX_PROBLEM_NEIGHBOURS, MAX_WALLS_PER_STEP, NeighbourPrediction, Rollout};
pub use select::PassRight;
pub use solver::{BARRIER_TOLERANCE_M, ProjectedGradient, SolveExit, SolveLimits, SolveReport, Solver};
pub use walls::{guard_normal, outward_normal};

use std::time::Duration;

use config::scenario::{InputSetKind, SolverKind};
use config::{Map, ReferencePath, Scenario};
use nalgebra::Vector3;

use crate::controller::{ControllerGains, TrackingSetpoint};
use crate::error::AgentError;
use crate::neighbours::NeighbourTable;
use crate::plant::helicopter_gravity_mps2;
use walls::NearestWalls;

/// Tolerance on the projected-gradient norm that ends a solve early.
const SOLVE_TOLERANCE: f64 = 1e-4;

/// The optimiser the replanner owns.
#[derive(Debug)]
enum SolverChoice {
    ProjectedGradient(Box<ProjectedGradient>),
    Panoc(Box<Panoc>),
    GaussNewton(GaussNewton),
}

impl SolverChoice {
    /// The barriers' first penalty ρ of every solve under this solver.
    fn first_penalty(&self) -> f64 {
        match self {
            SolverChoice::GaussNewton(_) => newton::FIRST_PENALTY,
            _ => barriers::INITIAL_PENALTY,
        }
    }
}

/// The plan of the last solve: inputs and predicted states from its start time.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Simulated time of x_0 (s).
    pub start_time_s: f64,
    /// Prediction step (s).
    pub dt_s: f64,
    /// Horizon N.
    pub horizon: usize,
    /// Predicted states x_0..x_N.
    pub rollout: Rollout,
    /// Inputs u_0..u_{N−1}, flat (m/s²).
    pub inputs_mps2: [f64; MAX_DECISION],
    /// Whether the solve that made it stopped at the iteration cap.
    pub capped: bool,
}

impl Plan {
    /// Position, velocity and acceleration of the plan at simulated time `t_s` (exact on the
    /// double integrator between steps; holds the end state with zero acceleration past N).
    pub fn setpoint_at(&self, t_s: f64) -> TrackingSetpoint {
        let s = ((t_s - self.start_time_s) / self.dt_s).max(0.0);
        let k = (s.floor() as usize).min(self.horizon);
        if k >= self.horizon {
            let x = &self.rollout.states[self.horizon];
            return TrackingSetpoint {
                position_m: x.position_m,
                velocity_mps: x.velocity_mps,
                accel_mps2: Vector3::zeros(),
                yaw_rad: 0.0,
            };
        }
        let tau = (s - k as f64) * self.dt_s;
        let x = &self.rollout.states[k];
        let a = model::input_at(&self.inputs_mps2, k);
        TrackingSetpoint {
            position_m: x.position_m + x.velocity_mps * tau + a * (0.5 * tau * tau),
            velocity_mps: x.velocity_mps + a * tau,
            accel_mps2: a,
            yaw_rad: 0.0,
        }
    }
}

/// How far a replanner takes what it avoids from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranges {
    /// Neighbours and sensed obstacles farther than this are ignored (m).
    pub sensing_m: f64,
    /// Map surfaces farther than this from a step's predicted position are ignored (m): at
    /// least the sensing range, and with barriers beyond where the braking barrier reaches
    /// at the speed limit ([`wall_range_m`]).
    pub walls_m: f64,
}

/// When a replanner solves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cadence {
    /// Replan period (s).
    pub period_s: f64,
    /// Solve again at the next control step after a solve that stopped at the iteration cap,
    /// rather than fly its plan for a whole period (docs/REPLANNER.md §7).
    pub resume_capped: bool,
}

/// The replanner of one vehicle.
#[derive(Debug)]
pub struct Replanner {
    solver: SolverChoice,
    problem: Box<HorizonProblem>,
    plan: Box<Plan>,
    warm: [f64; MAX_DECISION],
    has_plan: bool,
    /// Iteration cap, time budget, box and tolerance of each solve.
    pub limits: SolveLimits,
    /// When it solves.
    pub cadence: Cadence,
    /// How far neighbours, sensed obstacles and map surfaces are taken from.
    pub ranges: Ranges,
    /// Unmapped obstacles sensed or heard of: avoided like walls (P(x, η) terms).
    pub obstacles: crate::obstacles::ObstacleSet,
    /// Rules-of-the-air tie-breaker: how far, and to which side, each neighbour's predicted
    /// track is displaced so that both vehicles of a head-on pair pass on the right.
    pub pass_right: PassRight,
    /// The safety filter's barriers the plan keeps as constraints (`None`: penalties only).
    pub barrier_spec: Option<BarrierSpec>,
    /// Scratch rollout of the outer loop.
    scratch: Box<Rollout>,
}

impl Replanner {
    /// The replanner a scenario describes.
    pub fn new(scenario: &Scenario) -> Result<Replanner, AgentError> {
        let spec = &scenario.replanner;
        if spec.horizon as usize > MAX_HORIZON {
            return Err(AgentError::HorizonTooLong {
                horizon: spec.horizon,
                max: MAX_HORIZON,
            });
        }
        if spec.horizon == 0 || spec.dt_s.is_nan() || spec.dt_s <= 0.0 {
            return Err(AgentError::InvalidHorizon {
                horizon: spec.horizon,
                dt_s: spec.dt_s,
            });
        }
        let n = spec.horizon as usize;
        let weights = CostWeights::from_spec(spec, &scenario.vehicles);
        let input_set = input_set_for(scenario);
        let solver = match spec.solver {
            SolverKind::ProjectedGradient => SolverChoice::ProjectedGradient(Box::default()),
            SolverKind::Panoc => SolverChoice::Panoc(Box::new(Panoc::new(n, SOLVE_TOLERANCE))),
            SolverKind::GaussNewton => SolverChoice::GaussNewton(GaussNewton::default()),
        };
        Ok(Replanner {
            solver,
            problem: Box::new(HorizonProblem::new(n, spec.dt_s, weights)),
            plan: Box::new(Plan {
                start_time_s: 0.0,
                dt_s: spec.dt_s,
                horizon: n,
                rollout: Rollout::default(),
                inputs_mps2: [0.0; MAX_DECISION],
                capped: false,
            }),
            warm: [0.0; MAX_DECISION],
            has_plan: false,
            limits: SolveLimits {
                max_iterations: spec.max_iterations,
                time_budget: Duration::from_secs_f64(spec.time_budget_ms.max(0.0) / 1000.0),
                input_set,
                tolerance: SOLVE_TOLERANCE,
            },
            cadence: Cadence {
                period_s: spec.period_ms as f64 / 1000.0,
                resume_capped: spec.resume_capped_solves,
            },
            ranges: Ranges {
                sensing_m: scenario.radio.sensing_range_m,
                walls_m: wall_range_m(scenario, &input_set),
            },
            pass_right: PassRight {
                bias_m: spec.pass_right_bias_m,
                sight_mps: spec.pass_right_sight_mps,
            },
            obstacles: Default::default(),
            barrier_spec: BarrierSpec::for_scenario(scenario),
            scratch: Box::default(),
        })
    }

    /// Whether a new solve is due at simulated time `time_s`: every period, and with
    /// [`Cadence::resume_capped`] at every control step while the last solve stopped at the
    /// cap.
    pub fn due(&self, time_s: f64) -> bool {
        !self.has_plan
            || (self.cadence.resume_capped && self.plan.capped)
            || time_s - self.plan.start_time_s >= self.cadence.period_s - 1e-9
    }

    /// The last plan, if any.
    pub fn plan(&self) -> Option<&Plan> {
        self.has_plan.then_some(&*self.plan)
    }

    /// The problem of the last solve (for recording and tests).
    pub fn problem(&self) -> &HorizonProblem {
        &self.problem
    }

    /// The warm start of the prepared problem (after [`Self::solve_prepared`]: the plan's
    /// inputs).
    pub fn warm_start(&self) -> &[f64] {
        &self.warm[..self.problem.decision_len()]
    }

    /// Fills the problem for a solve at `time_s` from the measured state and the acceleration
    /// flown now (no solve).
    #[allow(clippy::too_many_arguments)]
    pub fn prepare(
        &mut self,
        time_s: f64,
        position_m: Vector3<f64>,
        velocity_mps: Vector3<f64>,
        flown_accel_mps2: Vector3<f64>,
        reference: &ReferencePath,
        map: &Map,
        band: Option<(f64, f64)>,
        neighbours: &NeighbourTable,
    ) {
        let pr = &mut *self.problem;
        let n = pr.horizon;
        let dt = pr.dt_s;
        pr.initial = TranslationalState {
            position_m,
            velocity_mps,
        };
        pr.band = band;
        pr.barriers.flown_accel_mps2 = flown_accel_mps2;
        for k in 0..=n {
            let (p, v) = reference.at(time_s + k as f64 * dt);
            pr.reference_position_m[k] = Vector3::from(p);
            pr.reference_velocity_mps[k] = Vector3::from(v);
            let planned = Vector3::from(v).xy().norm();
            pr.speed_limit_mps[k] = pr.weights.max_speed_mps.min(planned + pr.weights.catch_up_mps);
        }
        select::select_neighbours(
            pr,
            time_s,
            &pr_initial_state(position_m, velocity_mps),
            neighbours,
            self.ranges.sensing_m,
            self.pass_right,
        );
        // Warm start: the last inputs shifted by the steps elapsed since that solve.
        if self.has_plan {
            let shift = ((time_s - self.plan.start_time_s) / dt).round().max(0.0) as usize;
            let shift = shift.min(n);
            pr.barriers.shift(shift, n);
            let last = model::input_at(&self.plan.inputs_mps2, n - 1);
            for k in 0..n {
                let src = k + shift;
                let uk = if src < n {
                    model::input_at(&self.plan.inputs_mps2, src)
                } else {
                    last
                };
                self.warm[3 * k..3 * k + 3].copy_from_slice(uk.as_slice());
            }
        } else {
            self.warm[..3 * n].fill(0.0);
            pr.barriers.shift(n, n);
        }
        pr.barriers.penalty = self.solver.first_penalty();
        // Wall points from the warm-start trajectory, fixed during the solve.
        pr.rollout(&self.warm[..3 * n], &mut self.plan.rollout);
        self.find_walls(time_s, map);
        self.guard_barriers(band);
    }

    /// The nearest wall points of every step of `self.plan.rollout` (a plan starting at
    /// `time_s`), with the sensed obstacles where they are predicted to be.
    fn find_walls(&mut self, time_s: f64, map: &Map) {
        let pr = &mut *self.problem;
        let range = self.ranges.sensing_m;
        let wall_range = self.ranges.walls_m;
        // A corner's plane is kept clear of the step's reference, as the filter keeps it clear
        // of the plan ahead; with penalties only there is no plane, and the normal points to p.
        let clearance = self.barrier_spec.map(|spec| spec.clearance_m);
        for k in 0..=pr.horizon {
            let p = self.plan.rollout.states[k].position_m;
            let toward = pr.reference_position_m[k];
            let mut nearest = NearestWalls::default();
            map.for_each_surface_within(p, wall_range, |s| {
                let corner = s.corner_normals.zip(clearance);
                let normal = guard_normal((&p, &toward), (&s.point_m, s.distance_m), corner);
                nearest.insert_along(s.point_m, s.distance_m, normal);
            });
            // Sensed obstacles are walls too, where they are predicted to be at this step.
            let t = time_s + k as f64 * pr.dt_s;
            for o in self.obstacles.iter() {
                let (q, d) = o.solid_at(t).nearest_point(p);
                if d <= range {
                    nearest.insert(p, q, d);
                }
            }
            pr.walls.points[k] = nearest.points;
            pr.walls.normals[k] = nearest.normals;
            pr.walls.counts[k] = nearest.count;
        }
    }

    /// Prepares and solves at `time_s`; the plan then starts at `time_s`.
    #[allow(clippy::too_many_arguments)]
    pub fn replan(
        &mut self,
        time_s: f64,
        position_m: Vector3<f64>,
        velocity_mps: Vector3<f64>,
        flown_accel_mps2: Vector3<f64>,
        reference: &ReferencePath,
        map: &Map,
        band: Option<(f64, f64)>,
        neighbours: &NeighbourTable,
    ) -> Result<SolveReport, AgentError> {
        self.prepare(
            time_s,
            position_m,
            velocity_mps,
            flown_accel_mps2,
            reference,
            map,
            band,
            neighbours,
        );
        self.solve_prepared(time_s)
    }

    /// Solves the prepared problem from the prepared warm start.
    pub fn solve_prepared(&mut self, time_s: f64) -> Result<SolveReport, AgentError> {
        let n = self.problem.horizon;
        let u = &mut self.warm[..3 * n];
        let scratch = &mut *self.scratch;
        let report = match &mut self.solver {
            SolverChoice::ProjectedGradient(s) => {
                solver::solve_constrained(&mut **s, &mut self.problem, u, &self.limits, scratch)
            }
            SolverChoice::Panoc(s) => {
                solver::solve_constrained(&mut **s, &mut self.problem, u, &self.limits, scratch)
            }
            SolverChoice::GaussNewton(s) => {
                solver::solve_constrained(s, &mut self.problem, u, &self.limits, scratch)
            }
        }?;
        self.plan.start_time_s = time_s;
        self.plan.capped = report.exit == solver::SolveExit::IterationCap;
        self.plan.inputs_mps2[..3 * n].copy_from_slice(&self.warm[..3 * n]);
        self.problem.rollout(&self.warm[..3 * n], &mut self.plan.rollout);
        self.has_plan = true;
        Ok(report)
    }

    /// The setpoint the controller tracks at `time_s`: the plan, or hold the given state.
    pub fn setpoint_at(&self, time_s: f64) -> Option<TrackingSetpoint> {
        self.plan().map(|p| p.setpoint_at(time_s))
    }
}

/// How far from a step's predicted position the plan takes map surfaces (m). The map is
/// known, not sensed, so the range is set by what the plan must see: with barriers, a
/// surface must be in the problem before the braking barrier of a vehicle flying at the speed
/// limit v reaches it, v²/(2 a_b) + τ v + clearance, and a solve sees it only when it comes
/// within range, acting on it after the replan period and the lag, over which the vehicle
/// flies v (period + τ) closer. At the sensing range (30 m) the shipped vehicles' reach at
/// 12 m/s, 28.1 m, left 1.9 m (docs/REPLANNER.md §7, "Walls seen in time"); this gives 34.1 m.
pub fn wall_range_m(scenario: &Scenario, set: &InputSet) -> f64 {
    let sensing = scenario.radio.sensing_range_m;
    let Some(spec) = BarrierSpec::for_scenario(scenario) else {
        return sensing;
    };
    let v = scenario.vehicles.max_speed_mps;
    let braking = spec.braking_mps2(set, &Vector3::x());
    let reach = v * v / (2.0 * braking) + spec.lag_s * v + spec.clearance_m;
    let period_s = scenario.replanner.period_ms as f64 / 1000.0;
    sensing.max(reach + v * (period_s + spec.lag_s))
}

/// The input set of a scenario's vehicles under this crate's tracking controller.
pub fn input_set_for(scenario: &Scenario) -> InputSet {
    let max = scenario.vehicles.max_accel_mps2;
    match scenario.replanner.input_set {
        InputSetKind::Tilt => InputSet::for_vehicle(
            max,
            ControllerGains::default().max_tilt_rad,
            helicopter_gravity_mps2(),
        ),
        InputSetKind::Box => InputSet::paper_box(max),
    }
}

fn pr_initial_state(position_m: Vector3<f64>, velocity_mps: Vector3<f64>) -> TranslationalState {
    TranslationalState {
        position_m,
        velocity_mps,
    }
}

#[cfg(test)]
mod tests;
