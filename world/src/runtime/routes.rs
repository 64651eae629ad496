//! Where each vehicle is to go and by which path: the mission's cell assignments, the global
//! planner that plans legs on the building map, and each vehicle's reference as last sent.

use config::{Map, ReferencePath, Scenario};

use crate::mission::Mission;
use crate::planner::{MissionPlan, Planner, PlannerSettings};

/// The mission's assignments and every vehicle's current reference.
pub(super) struct Routes<'a> {
    pub(super) mission: Mission,
    pub(super) planner: Planner<'a>,
    /// The buildings, for finding corridors on new plans.
    pub(super) map: &'a Map,
    /// Each vehicle's current reference path, as last sent, by id.
    plans: Vec<Option<ReferencePath>>,
}

impl<'a> Routes<'a> {
    /// The routes of `plan`, the mission's first plan of `s` on `map`.
    pub(super) fn new(s: &'a Scenario, map: &'a Map, plan: &MissionPlan) -> Routes<'a> {
        let mut plans = vec![None; s.vehicles.count as usize];
        for v in &plan.vehicles {
            if let Some(slot) = plans.get_mut(v.id as usize) {
                *slot = Some(v.reference.clone());
            }
        }
        Routes {
            mission: Mission::new(s),
            planner: Planner::new(s, map, PlannerSettings::default()),
            map,
            plans,
        }
    }

    /// Every vehicle's current reference, by id.
    pub(super) fn plans(&self) -> &[Option<ReferencePath>] {
        &self.plans
    }

    /// Vehicle `id`'s current reference.
    pub(super) fn reference(&self, id: u32) -> Option<&ReferencePath> {
        self.plans.get(id as usize).and_then(Option::as_ref)
    }

    /// Makes `reference` vehicle `id`'s current one.
    pub(super) fn set(&mut self, id: u32, reference: ReferencePath) {
        if let Some(slot) = self.plans.get_mut(id as usize) {
            *slot = Some(reference);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_plan_is_every_vehicle_s_reference_until_a_new_one_is_set() {
        let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../config/scenarios/fort_benning.toml");
        let s = config::load_scenario(&file).expect("scenario");
        let map = Map::from_spec(&s.map);
        let plan = crate::planner::plan_scenario(&s, &map).expect("plan");
        let mut routes = Routes::new(&s, &map, &plan);
        assert_eq!(routes.plans().iter().flatten().count(), s.vehicles.count as usize);
        assert_eq!(routes.reference(3), Some(&plan.vehicles[3].reference));
        let hover = ReferencePath {
            start_time_s: 12.0,
            step_s: 0.1,
            positions_m: vec![[1.0, 2.0, 3.0]],
            velocities_mps: vec![[0.0; 3]],
        };
        routes.set(3, hover.clone());
        assert_eq!(routes.reference(3), Some(&hover));
        assert_eq!(routes.reference(99), None);
    }
}
