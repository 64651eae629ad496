//! The contract every urban-swarm process agrees on: the scenario file (schema, validation,
//! derived layout), the building map and its queries, the wire message types, the service
//! names and the iceoryx2 configuration of a run. No process logic lives here.

pub mod cells;
pub mod corridors;
pub mod events;
pub mod ipc;
pub mod layout;
pub mod load;
pub mod map;
pub mod obstacles;
pub mod plan;
pub mod reference;
pub mod replanner_choices;
pub mod scenario;
pub mod scenario_defaults;
pub mod services;
pub mod summary;
mod validate;
pub mod wire;
pub mod world_lines;

pub use load::{ScenarioError, check_scenario, load_scenario, parse_scenario};
pub use map::Map;
pub use reference::{Orders, OrdersRef, ReferencePath};
pub use scenario::Scenario;
pub use services::ServiceNames;
pub use validate::MAX_VEHICLES;
