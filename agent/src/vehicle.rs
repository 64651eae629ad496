//! One vehicle: plant, tracking controller, replanner and neighbour table, stepped together.

use config::{Map, ReferencePath, Scenario};
use nalgebra::Vector3;

use crate::controller::{TrackingController, TrackingSetpoint};
use crate::error::AgentError;
use crate::neighbours::NeighbourTable;
use crate::plant::{HelicopterParams, HelicopterPlant, Plant, PointMassPlant, RotorInputs};
use crate::replanner::{HorizonProblem, Replanner, SolveReport};
use crate::safety::{SafetyFilter, SafetyParams};

/// Which plant a vehicle flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlantKind {
    /// The fifteen-state helicopter (default).
    #[default]
    Helicopter,
    /// The point mass (faster, for sweeps).
    PointMass,
}

/// What one step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// Simulated time at the end of the step (s).
    pub time_s: f64,
    /// Position at the end of the step (m).
    pub position_m: Vector3<f64>,
    /// Velocity at the end of the step (m/s).
    pub velocity_mps: Vector3<f64>,
    /// Euler angles [φ, θ, ψ] at the end of the step (rad).
    pub attitude_rad: Vector3<f64>,
    /// The setpoint tracked during the step.
    pub setpoint: TrackingSetpoint,
    /// Rotor inputs applied during the step.
    pub rotor: RotorInputs,
    /// The solve of this step, if one was due.
    pub solve: Option<SolveReport>,
}

/// One UAV's agent.
pub struct Vehicle {
    /// Vehicle id.
    pub id: u32,
    plant: Box<dyn Plant + Send>,
    controller: TrackingController,
    replanner: Replanner,
    neighbours: NeighbourTable,
    safety: SafetyFilter,
    yaw_rad: f64,
}

impl std::fmt::Debug for Vehicle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Vehicle")
            .field("id", &self.id)
            .finish_non_exhaustive()
    }
}

impl Vehicle {
    /// Vehicle `id` of `scenario` with the helicopter plant at its formation start state.
    pub fn new(scenario: &Scenario, id: u32) -> Result<Vehicle, AgentError> {
        if id >= scenario.vehicles.count {
            return Err(AgentError::UnknownVehicle {
                id,
                count: scenario.vehicles.count,
            });
        }
        let start = scenario.start_state(id);
        Vehicle::at(
            scenario,
            id,
            PlantKind::Helicopter,
            start.position_m.into(),
            start.velocity_mps.into(),
        )
    }

    /// Vehicle `id` with the chosen plant at an explicit start state (heading along the velocity,
    /// east when hovering).
    pub fn at(
        scenario: &Scenario,
        id: u32,
        kind: PlantKind,
        position_m: Vector3<f64>,
        velocity_mps: Vector3<f64>,
    ) -> Result<Vehicle, AgentError> {
        let params = HelicopterParams::default();
        let yaw_rad = if velocity_mps.xy().norm() > 0.1 {
            velocity_mps.y.atan2(velocity_mps.x)
        } else {
            0.0
        };
        let plant: Box<dyn Plant + Send> = match kind {
            PlantKind::Helicopter => {
                Box::new(HelicopterPlant::new(params, position_m, velocity_mps, yaw_rad))
            }
            PlantKind::PointMass => Box::new(PointMassPlant::new(position_m, velocity_mps)),
        };
        let gains = crate::replanner::controller_gains_for(scenario);
        let controller = TrackingController::new(gains, params);
        let mut safety = SafetyFilter::new(
            SafetyParams::for_scenario(scenario),
            crate::replanner::InputSet::deliverable_by(&controller.gains),
        );
        safety.enabled = scenario.safety.enabled;
        Ok(Vehicle {
            id,
            plant,
            safety,
            controller,
            replanner: Replanner::new(scenario)?,
            neighbours: NeighbourTable::for_scenario(scenario),
            yaw_rad,
        })
    }

    /// The neighbour table, to record received states.
    pub fn neighbours_mut(&mut self) -> &mut NeighbourTable {
        &mut self.neighbours
    }

    /// The neighbour table.
    pub fn neighbours(&self) -> &NeighbourTable {
        &self.neighbours
    }

    /// The replanner.
    pub fn replanner(&self) -> &Replanner {
        &self.replanner
    }

    /// Its intent at `time_s` for the broadcast: where its replanner's current plan puts it at
    /// [`config::wire::INTENT_POINTS`] instants spread over the horizon, and their spacing (ms);
    /// no intent (spacing 0) before the first solve.
    pub fn intent(&self, time_s: f64) -> ([[f32; 3]; config::wire::INTENT_POINTS], u32) {
        let mut intent = config::wire::NO_INTENT;
        let Some(plan) = self.replanner.plan() else {
            return (intent, 0);
        };
        let step_ms =
            (plan.dt_s * plan.horizon as f64 * 1000.0 / config::wire::INTENT_POINTS as f64).round() as u32;
        for (k, point) in intent.iter_mut().enumerate() {
            let p = plan
                .setpoint_at(time_s + (k + 1) as f64 * f64::from(step_ms) / 1000.0)
                .position_m;
            *point = [p.x as f32, p.y as f32, p.z as f32];
        }
        (intent, step_ms)
    }

    /// The current plan's predicted trajectory for the recording: up to
    /// [`config::wire::PREDICTION_POINTS`] positions spread evenly over the horizon, how many, and
    /// their spacing (s); `None` before the first solve.
    pub fn prediction(&self) -> Option<([[f32; 3]; config::wire::PREDICTION_POINTS], u32, f64)> {
        let plan = self.replanner.plan()?;
        let mut points = [[0.0_f32; 3]; config::wire::PREDICTION_POINTS];
        let count = (plan.horizon + 1).min(config::wire::PREDICTION_POINTS);
        let last = (count - 1).max(1) as f64;
        for (k, point) in points.iter_mut().take(count).enumerate() {
            let step = ((k as f64 * plan.horizon as f64) / last).round() as usize;
            let p = plan.rollout.states[step.min(plan.horizon)].position_m;
            *point = [p.x as f32, p.y as f32, p.z as f32];
        }
        Some((points, count as u32, plan.dt_s * plan.horizon as f64 / last))
    }

    /// Lets every solve run to its iteration cap: in lockstep a wall-time budget would make
    /// the results depend on the machine's load.
    pub fn lift_time_budget(&mut self) {
        self.replanner.limits.time_budget = std::time::Duration::MAX;
    }

    /// The obstacles the vehicle knows (the replanner avoids them).
    pub fn obstacles(&self) -> &crate::obstacles::ObstacleSet {
        &self.replanner.obstacles
    }

    /// The obstacles the vehicle knows (the replanner avoids them), to take detections and
    /// shared reports into.
    pub fn obstacles_mut(&mut self) -> &mut crate::obstacles::ObstacleSet {
        &mut self.replanner.obstacles
    }

    /// The safety filter between the replanner and the controller.
    pub fn safety(&self) -> &SafetyFilter {
        &self.safety
    }

    /// The safety filter, to switch it off for an ablation.
    pub fn safety_mut(&mut self) -> &mut SafetyFilter {
        &mut self.safety
    }

    /// The plant.
    pub fn plant(&self) -> &dyn Plant {
        &*self.plant
    }

    /// Position (m).
    pub fn position_m(&self) -> Vector3<f64> {
        self.plant.position_m()
    }

    /// Velocity (m/s).
    pub fn velocity_mps(&self) -> Vector3<f64> {
        self.plant.velocity_mps()
    }

    /// Advances from `time_s` by `dt_s`: expire silent neighbours, replan when due, track the
    /// plan through the safety filter, integrate the plant.
    pub fn step(
        &mut self,
        time_s: f64,
        dt_s: f64,
        reference: &ReferencePath,
        map: &Map,
        band: Option<(f64, f64)>,
    ) -> Result<StepOutput, AgentError> {
        self.step_observed(time_s, dt_s, reference, map, band, |_, _| {})
    }

    /// [`Self::step`], showing `before_solve` each due problem with its warm start as the
    /// solver gets them (for benches that re-solve flown problems).
    pub fn step_observed(
        &mut self,
        time_s: f64,
        dt_s: f64,
        reference: &ReferencePath,
        map: &Map,
        band: Option<(f64, f64)>,
        mut before_solve: impl FnMut(&HorizonProblem, &[f64]),
    ) -> Result<StepOutput, AgentError> {
        self.neighbours.expire(time_s);
        let (p, v) = (self.plant.position_m(), self.plant.velocity_mps());
        let solve = if self.replanner.due(time_s) {
            let flown = self.safety.flown_acceleration(time_s, v);
            let r = &mut self.replanner;
            r.prepare(time_s, p, v, flown, reference, map, band, &self.neighbours);
            before_solve(r.problem(), r.warm_start());
            Some(r.solve_prepared(time_s)?)
        } else {
            None
        };
        let mut setpoint = self.replanner.setpoint_at(time_s).unwrap_or(TrackingSetpoint {
            position_m: p,
            velocity_mps: v,
            accel_mps2: Vector3::zeros(),
            yaw_rad: self.yaw_rad,
        });
        setpoint.yaw_rad = self.yaw_rad;
        let desired = self.controller.desired_acceleration(&*self.plant, &setpoint);
        self.safety.heading_m = self
            .replanner
            .setpoint_at(time_s + crate::safety::HEADING_LOOKAHEAD_S)
            .map(|s| s.position_m);
        // The crowd's terms live in the plan; this filter sees only the map and obstacles.
        let safe = self.safety.filter(
            p,
            v,
            desired,
            time_s,
            map,
            &self.replanner.obstacles,
            &self.neighbours,
        );
        let command = self
            .controller
            .command_acceleration(&*self.plant, safe, self.yaw_rad);
        self.plant.step(dt_s, &command);
        Ok(StepOutput {
            time_s: time_s + dt_s,
            position_m: self.plant.position_m(),
            velocity_mps: self.plant.velocity_mps(),
            attitude_rad: self.plant.attitude_rad(),
            setpoint,
            rotor: command.rotor,
            solve,
        })
    }
}
