//! One UAV of the swarm: the vehicle plant (a fifteen-state helicopter, or a point mass), the
//! cascaded tracking controller, the model predictive replanner of Shim & Sastry (Eq. 3–8) and
//! the neighbour table. A library; the process around it lives elsewhere.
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
//! Layers: [`plant`] (the [`Plant`] trait, [`HelicopterPlant`], [`PointMassPlant`]),
//! [`controller`] ([`TrackingController`]), [`replanner`] (cost terms with their gradients,
//! the costate gradient, the [`Solver`] trait with [`ProjectedGradient`] and [`Panoc`]),
//! [`neighbours`] ([`NeighbourTable`]), and [`Vehicle`], which steps them together.

pub mod controller;
pub mod coordination;
pub mod corridor_order;
mod error;
pub mod lateness;
pub mod message_check;
pub mod neighbours;
pub mod obstacle_intake;
pub mod obstacles;
pub mod pacer;
pub mod plant;
pub mod radio;
pub mod radio_link;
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
pub use replanner::{Panoc, ProjectedGradient, Replanner, SolveReport, Solver};
pub use safety::{SafetyFilter, SafetyParams};
pub use vehicle::{PlantKind, StepOutput, Vehicle};
