//! One vehicle's part in the coordination among neighbours (issue 16; docs/COORDINATION.md):
//! the reference pacing every vehicle does, and, with coordination on, the corridor ordering
//! and the prioritised use of shared intent. The multi-process agent ([`crate::runtime`]) and
//! the in-process tests run this same code each tick.

pub mod corridor_order;
pub mod pacer;

use config::corridors::Rank;
use config::scenario::ReplannerSpec;
use config::wire::{INTENT_POINTS, NO_MOUTH, VehicleState};
use config::{Map, ReferencePath};
use nalgebra::Vector3;

use crate::coordination::corridor_order::CorridorOrder;
use crate::coordination::pacer::ReferencePacer;
use crate::neighbours::NeighbourTable;
use crate::replanner::cost::SIGMA_MIN_PLANNING_FACTOR;

/// The fields of a broadcast the coordination fills in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Claims {
    /// The next corridor mouth (m) and when its reference gets there: the plan's time, delayed
    /// by the pacing so far (s; negative: none).
    pub mouth: ([f32; 3], f32),
    /// When the plan reaches the goal (s; negative: arrived).
    pub goal_plan_s: f32,
}

/// Pacing, corridor ordering and intent priority of one vehicle.
#[derive(Debug, Clone)]
pub struct Coordination {
    pacer: ReferencePacer,
    corridors: CorridorOrder,
    /// Whether the vehicle coordinates (`replanner.corridor_order`): holds at mouths for those
    /// before it and keeps only the intents of neighbours that rank before it.
    enabled: bool,
    id: u32,
}

impl Coordination {
    /// Vehicle `id`'s coordination for its first plan under `replanner` (on when its
    /// `corridor_order` is); sets the table's rank when enabled. At a mouth the vehicle ahead
    /// is let through until it is the replanner's planning separation past it; as it claims
    /// the time its reference gets there, and it may trail its reference by the pacer's lead
    /// before the reference waits for it, the slot allows for that lead too.
    pub fn new(
        id: u32,
        replanner: &ReplannerSpec,
        plan: &ReferencePath,
        map: &Map,
        table: &mut NeighbourTable,
    ) -> Coordination {
        let pacer = ReferencePacer::default();
        let spacing_m = replanner.sigma_min_m * SIGMA_MIN_PLANNING_FACTOR;
        let mut c = Coordination {
            corridors: CorridorOrder::new(spacing_m, pacer.max_lead_s),
            pacer,
            enabled: replanner.corridor_order,
            id,
        };
        c.new_plan(plan, 0.0, map, table);
        c
    }

    /// A new plan from the world, followed from `from_s`.
    pub fn new_plan(&mut self, plan: &ReferencePath, from_s: f64, map: &Map, table: &mut NeighbourTable) {
        self.pacer = ReferencePacer::default();
        self.corridors.new_plan(plan, from_s, map);
        if self.enabled {
            table.own_rank = Some(self.rank());
        }
    }

    /// This vehicle's rank under its current plan.
    pub fn rank(&self) -> Rank {
        self.corridors.rank(self.id)
    }

    /// The corridor ordering.
    pub fn corridors(&self) -> &CorridorOrder {
        &self.corridors
    }

    /// Paces `plan` for the tick of `tick_s` from `t0_s` with the vehicle at `p0`: behind a
    /// vehicle lagging its reference, and, with coordination on, for its slot at the mouth
    /// ahead, after the neighbours that enter it before it. The reference never runs back: the
    /// two together delay it by at most the tick.
    pub fn pace(
        &mut self,
        plan: &mut ReferencePath,
        t0_s: f64,
        tick_s: f64,
        p0: Vector3<f64>,
        table: &NeighbourTable,
    ) {
        let paced_s = self.pacer.pace(plan, t0_s, tick_s, p0);
        if !self.enabled {
            self.corridors.advance(p0);
            return;
        }
        let delay_s = self.pacer.delay_s;
        let fraction = (self.corridors).hold_fraction(t0_s, tick_s, self.id, p0, delay_s, table);
        if fraction > 0.0 {
            self.pacer.hold(plan, (fraction * tick_s).min(tick_s - paced_s));
        }
    }

    /// What the broadcast claims. An arrived vehicle enters no more mouths and has no goal
    /// ahead: it claims none, so that nobody waits for a vehicle hovering at its cell.
    pub fn claims(&self, arrived: bool) -> Claims {
        if arrived {
            return Claims {
                mouth: NO_MOUTH,
                goal_plan_s: -1.0,
            };
        }
        let delay_s = self.pacer.delay_s;
        let mouth = (self.corridors.next_mouth()).map_or(NO_MOUTH, |m| {
            (m.at_m.map(|v| v as f32), (m.time_s + delay_s) as f32)
        });
        Claims {
            mouth,
            goal_plan_s: self.corridors.goal_plan_s() as f32,
        }
    }
}

/// A broadcast of vehicle `id` at `time_s` from its state, its intent and its claims.
#[allow(clippy::too_many_arguments)]
pub fn broadcast(
    id: u32,
    tick: u64,
    time_s: f64,
    position_m: [f64; 3],
    velocity_mps: [f64; 3],
    mode: u32,
    intent: ([[f32; 3]; INTENT_POINTS], u32),
    claims: Claims,
) -> VehicleState {
    VehicleState {
        mode,
        intent_m: intent.0,
        intent_step_ms: intent.1,
        goal_plan_s: claims.goal_plan_s,
        mouth_m: claims.mouth.0,
        mouth_plan_s: claims.mouth.1,
        ..VehicleState::plain(id, tick, time_s, position_m, velocity_mps)
    }
}
