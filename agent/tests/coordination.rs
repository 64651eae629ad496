//! Corridor coordination in process: two vehicles on one route turn into a 5 m alley, the one
//! planned to enter first slowing for the turn, the other catching up behind it at 6 m/s. Under
//! the paper's constant-velocity prediction the follower pushes in first (an inversion of the
//! plan's order, the paper's Fig. 5); with coordination (slots at the mouth, under
//! constant-velocity prediction or shared intent) the plan's order is kept. The tick below is
//! the one `agent::runtime` runs: pacing and ordering, the vehicle's step, the broadcast.

mod common;

use agent::Vehicle;
use agent::coordination::{self, Coordination};
use agent::neighbours::NeighbourTable;
use config::corridors::{CorridorSettings, PlannedEntry, passed_mouth, planned_before, planned_entries};
use config::scenario::{BuildingSpec, MapSpec, NeighbourPrediction};
use config::wire::VehicleMode;
use config::{Map, ReferencePath, Scenario};
use nalgebra::Vector3;

use common::polyline_reference;

/// A 5 m alley east-west along y = 50 between two 30 m × 15 m blocks, x from 40 to 70.
fn alley() -> Map {
    let block = |name: &str, y: f64| BuildingSpec {
        name: name.into(),
        height_m: 10.0,
        footprint_m: None,
        center_m: Some([55.0, y]),
        size_m: Some([30.0, 15.0]),
    };
    Map::from_spec(&MapSpec {
        min_m: [-40.0, -40.0, 0.0],
        max_m: [140.0, 140.0, 30.0],
        buildings: vec![block("south", 40.0), block("north", 60.0)],
    })
}

/// Vehicle 1 comes up from the south at 4 m/s and turns east into the alley; vehicle 0 comes
/// the same way behind it at `speed_mps`, planned to reach the mouth `later_s` after vehicle 1.
fn references(later_s: f64, speed_mps: f64) -> [ReferencePath; 2] {
    let route = |y0: f64, speed: f64| {
        polyline_reference(
            0.0,
            &[[36.0, y0, 4.0], [36.0, 50.0, 4.0], [100.0, 50.0, 4.0]],
            speed,
        )
    };
    // Vehicle 1 reaches the mouth (x ≈ 40) after 54 m at 4 m/s.
    let y0 = 50.0 + 4.0 - speed_mps * (54.0 / 4.0 + later_s);
    [route(y0, speed_mps), route(0.0, 4.0)]
}

/// The scenario, with the prediction and coordination asked for.
fn scenario(prediction: NeighbourPrediction, coordinate: bool) -> Scenario {
    let mut s = common::scenario();
    s.replanner.prediction = prediction;
    s.replanner.corridor_order = coordinate;
    // The paper's penalties: with the barrier constraints (docs/REPLANNER.md §7) the follower
    // no longer pushes in under constant velocity either (0.2 s later: entries 14.24 s and
    // 16.42 s, in the plan's order), so the inversion this test needs does not arise.
    s.replanner.constraints = config::scenario::PlanConstraints::Penalties;
    s
}

/// One vehicle with its reference and coordination.
struct Flyer {
    vehicle: Vehicle,
    plan: ReferencePath,
    coordination: Coordination,
    /// When it first passed the mouth (s).
    entered_s: Option<f64>,
}

/// Flies both for 30 s; returns each vehicle's entry time and the smallest separation.
fn fly(
    s: &Scenario,
    later_s: f64,
    speed_mps: f64,
) -> ([Option<f64>; 2], f64, PlannedEntry, [PlannedEntry; 2]) {
    let map = alley();
    let settings = CorridorSettings::default();
    let refs = references(later_s, speed_mps);
    let planned: Vec<PlannedEntry> = refs
        .iter()
        .map(|r| planned_entries(r, 0.0, &map, &settings)[0])
        .collect();
    let mut flyers: Vec<Flyer> = refs
        .into_iter()
        .enumerate()
        .map(|(id, plan)| {
            let start = Vector3::from(plan.positions_m[0]);
            let v0 = Vector3::from(plan.velocities_mps[0]);
            let mut vehicle =
                Vehicle::at(s, id as u32, agent::PlantKind::Helicopter, start, v0).expect("vehicle");
            // As in lockstep: no wall-time budget, so the flight does not depend on load.
            vehicle.lift_time_budget();
            *vehicle.neighbours_mut() = NeighbourTable::for_scenario(s);
            let coordination =
                Coordination::new(id as u32, &s.replanner, &plan, &map, vehicle.neighbours_mut());
            Flyer {
                vehicle,
                plan,
                coordination,
                entered_s: None,
            }
        })
        .collect();
    let tick_s = s.clock.tick_ms as f64 / 1000.0;
    let every = u64::from((s.radio.broadcast_period_ms / s.clock.tick_ms).max(1));
    let mouth = planned[1];
    let mut min_sep = f64::INFINITY;
    for tick in 1..=(30.0 / tick_s) as u64 {
        let t0_s = (tick - 1) as f64 * tick_s;
        for f in flyers.iter_mut() {
            let p0 = f.vehicle.position_m();
            f.coordination
                .pace(&mut f.plan, t0_s, tick_s, p0, f.vehicle.neighbours());
            let out = f.vehicle.step(t0_s, tick_s, &f.plan, &map, None).expect("step");
            let into = passed_mouth(
                mouth.at_m,
                mouth.heading,
                1.5_f64.max(mouth.width_m / 2.0),
                out.position_m,
            );
            if into && f.entered_s.is_none() {
                f.entered_s = Some(out.time_s);
            }
        }
        min_sep = min_sep.min((flyers[0].vehicle.position_m() - flyers[1].vehicle.position_m()).norm());
        if tick % every == 0 {
            let states: Vec<_> = flyers
                .iter()
                .map(|f| {
                    let time_s = tick as f64 * tick_s;
                    let p = f.vehicle.position_m();
                    let v = f.vehicle.velocity_mps();
                    coordination::broadcast(
                        f.vehicle.id,
                        tick,
                        time_s,
                        [p.x, p.y, p.z],
                        [v.x, v.y, v.z],
                        VehicleMode::Cruise as u32,
                        f.vehicle.intent(time_s),
                        f.coordination.claims(false),
                    )
                })
                .collect();
            for f in flyers.iter_mut() {
                let own = f.vehicle.id;
                for state in states.iter().filter(|st| st.id != own) {
                    f.vehicle.neighbours_mut().hear(state);
                }
            }
        }
    }
    (
        [flyers[0].entered_s, flyers[1].entered_s],
        min_sep,
        mouth,
        [planned[0], planned[1]],
    )
}

#[test]
fn coordination_keeps_the_plans_order_at_the_alley_where_constant_velocity_inverts_it() {
    let collision_m = 2.0 * common::scenario().vehicles.radius_m;
    // The follower planned 0.2, 0.5 and 1 s after the leader (all beyond a tie of the plan).
    for later_s in [0.2, 0.5, 1.0] {
        let cv = fly(
            &scenario(NeighbourPrediction::ConstantVelocity, false),
            later_s,
            6.0,
        );
        let coordinated = fly(&scenario(NeighbourPrediction::Intent, true), later_s, 6.0);
        let slots_only = fly(
            &scenario(NeighbourPrediction::ConstantVelocity, true),
            later_s,
            6.0,
        );
        let (_, _, mouth, planned) = cv;
        println!(
            "{later_s} s later: mouth at {:?}, planned entries {:.2} s (0) and {:.2} s (1); \
             cv entries {:?}, smallest separation {:.2} m; coordinated entries {:?}, {:.2} m",
            mouth.at_m, planned[0].time_s, planned[1].time_s, cv.0, cv.1, coordinated.0, coordinated.1
        );
        assert!(
            planned_before(planned[1].time_s, planned[0].time_s),
            "vehicle 1 is planned first"
        );
        let entered = |e: [Option<f64>; 2]| e.map(|t| t.expect("both vehicles enter the alley"));
        let [cv0, cv1] = entered(cv.0);
        assert!(
            cv0 < cv1,
            "constant velocity: vehicle 0 pushes in first (the inversion)"
        );
        let [co0, co1] = entered(coordinated.0);
        assert!(co1 < co0, "coordinated: vehicle 1 enters first, as planned");
        let [so0, so1] = entered(slots_only.0);
        assert!(
            so1 < so0,
            "coordinated under cv: vehicle 1 enters first, as planned"
        );
        assert!(
            cv.1 > collision_m && coordinated.1 > collision_m && slots_only.1 > collision_m,
            "separations {} {} {}",
            cv.1,
            coordinated.1,
            slots_only.1
        );
    }
}
