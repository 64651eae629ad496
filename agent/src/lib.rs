//! One UAV of the swarm: the vehicle plant (a fifteen-state helicopter, or a point mass), the
//! cascaded tracking controller, the model predictive replanner of Shim & Sastry (Eq. 3–8) with
//! its safety filter, the neighbour table, the radio and the coordination among neighbours; and
//! the agent process around them ([`runtime`]), which the launcher's `swarm agent` runs.
//!
//! # Using it
//!
//! ```no_run
//! # fn run(scenario: &config::Scenario, map: &config::Map, reference: &config::ReferencePath)
//! # -> Result<(), agent::AgentError> {
//! use nalgebra::Vector3;
//! let mut vehicle = agent::Vehicle::new(scenario, 0)?;          // helicopter at its start state
//! let dt_s = scenario.clock.tick_ms as f64 / 1000.0;
//! let mut time_s = 0.0;
//! for _ in 0..100 {
//!     // States heard from other vehicles (every broadcast period):
//!     vehicle.neighbours_mut().update(7, time_s, Vector3::new(1.0, 2.0, 4.0), Vector3::zeros());
//!     // One tick: replans when `[replanner] period_ms` has passed, tracks, integrates the plant.
//!     let out = vehicle.step(time_s, dt_s, reference, map, Some((3.0, 5.0)))?;
//!     time_s = out.time_s;
//! }
//! # Ok(()) }
//! ```
//!
//! # Modules
//!
//! - the vehicle: [`plant`] (the [`Plant`] trait, [`HelicopterPlant`], [`PointMassPlant`]),
//!   [`controller`] ([`TrackingController`]), [`replanner`] (cost terms with their gradients,
//!   the costate gradient, the barrier constraints, the [`Solver`] trait with
//!   [`ProjectedGradient`] and [`Panoc`]), [`safety`] ([`SafetyFilter`]), and [`Vehicle`],
//!   which steps them together;
//! - what it knows of others: [`neighbours`] ([`NeighbourTable`]: Eq. 8, Kalman, shared
//!   intent) and [`obstacles`] (its local obstacle map; `obstacles::intake`, what its sensor
//!   and the radio deliver);
//! - the radio: [`radio`] (the impairment model, `radio::link` over iceoryx2 cells,
//!   `radio::message_check` for what a message may claim);
//! - working together: [`coordination`] (`coordination::pacer`, the reference pacing;
//!   `coordination::corridor_order`, who enters a corridor first), [`stuck`] (asking the world
//!   for a plan);
//! - the process: [`runtime`] (the agent's ports, clock and step), [`lateness`] (how late wall
//!   steps start).

pub mod controller;
pub mod coordination;
mod error;
pub mod lateness;
pub mod neighbours;
pub mod obstacles;
pub mod plant;
pub mod radio;
pub mod replanner;
pub mod runtime;
pub mod safety;
pub mod stuck;
mod vehicle;

pub use controller::{ControllerGains, TrackingController, TrackingSetpoint};
pub use error::AgentError;
pub use neighbours::{NeighbourTable, Prediction};
pub use plant::{HelicopterParams, HelicopterPlant, Plant, PointMassPlant, RotorInputs};
pub use radio::{Admission, DelayQueue, ImpairedInbox, RadioImpairments, RadioModel};
pub use replanner::{GaussNewton, Panoc, ProjectedGradient, Replanner, SolveReport, Solver};
pub use safety::{SafetyFilter, SafetyParams};
pub use vehicle::{PlantKind, StepOutput, Vehicle};
