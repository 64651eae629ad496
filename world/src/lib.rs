//! The world: global planner, mission manager, referee and flight recorder of an urban-swarm
//! run. The map and its queries live in `config` (the agents need them too).

#![warn(missing_docs)]

pub mod events;
pub mod generate;
pub mod import;
pub mod live;
pub mod mission;
pub mod mob;
pub mod obstacles;
pub mod planner;
pub mod recorder;
pub mod referee;
pub mod replay;
pub mod runtime;
