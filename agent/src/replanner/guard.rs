//! Filling the barrier constraints of a solve (docs/REPLANNER.md §7): the planes of the
//! ground, the band and the walls, and the neighbours' cylinders, from the measured state and
//! the warm-start rollout, with the safety filter's parameters.

use config::Scenario;
use config::scenario::PlanConstraints;
use nalgebra::Vector3;

use super::barriers::{
    Barrier, Barriers, MAX_BARRIERS_PER_STEP, NeighbourBarrier, Node, UNSHARED, VERTICAL_OVERLAP_M,
};
use super::{HorizonProblem, InputSet, Replanner, Rollout, model};
use crate::controller::ControllerGains;

/// Share of the filter's class-K rate α the plan's barriers may use: the plan approaches a
/// barrier slower than the filter would allow, so a plan held between replans (up to one
/// period old) and tracked with a small error still satisfies the filter.
pub const PLAN_RATE_SHARE: f64 = 0.5;

/// A barrier whose value along the warm start exceeds this (m) is left out of the solve: one
/// solve moves a plan by much less, so it stays slack.
pub const BARRIER_REACH_M: f64 = 25.0;

/// The safety filter's parameters as the plan's constraints use them (the `[safety]` table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarrierSpec {
    /// Vehicle radius plus the filter's margin: the clearance kept from a surface (m).
    pub clearance_m: f64,
    /// Vehicle radius (m): a neighbour is kept `clearance_m + radius_m` away.
    pub radius_m: f64,
    /// Reaction lag τ (s).
    pub lag_s: f64,
    /// Class-K rate α (1/s).
    pub rate_ps: f64,
    /// Share of the deliverable acceleration counted on for braking.
    pub braking_share: f64,
    /// What the controller delivers: the filter brakes at `braking_share` of it.
    pub deliverable: InputSet,
    /// Whether the pair of steps (k − 1, k) keeps the walls found at step k − 1 (else k).
    pub walls_from_step_start: bool,
}

impl BarrierSpec {
    /// The barriers of a scenario, or `None` when it plans with penalties only.
    pub fn for_scenario(scenario: &Scenario) -> Option<BarrierSpec> {
        let s = &scenario.safety;
        (scenario.replanner.constraints == PlanConstraints::Barriers).then_some(BarrierSpec {
            clearance_m: scenario.vehicles.radius_m + s.margin_m,
            radius_m: scenario.vehicles.radius_m,
            lag_s: s.lag_s,
            rate_ps: s.rate_ps,
            braking_share: s.braking_share,
            deliverable: deliverable_for(scenario),
            walls_from_step_start: scenario.replanner.walls_from_step_start,
        })
    }

    /// The braking the plan counts on along `n`: the filter's, but no more than the plan's
    /// own input set `set` can command.
    pub fn braking_mps2(&self, set: &InputSet, n: &Vector3<f64>) -> f64 {
        (self.braking_share * self.deliverable.support(n))
            .min(set.support(n))
            .max(1e-3)
    }
}

impl Replanner {
    /// Fills the barrier constraints of the prepared problem for a solve, or switches them off
    /// when the scenario plans with penalties only.
    pub(super) fn guard_barriers(&mut self, band: Option<(f64, f64)>) {
        let pr = &mut *self.problem;
        let Some(spec) = self.barrier_spec else {
            pr.barriers.enabled = false;
            return;
        };
        pr.barriers.enabled = true;
        pr.barriers.lag_s = spec.lag_s;
        let set = &self.limits.input_set;
        let warm = &self.warm[..3 * pr.horizon];
        guard_planes(pr, &spec, set, &self.plan.rollout, warm, band);
        guard_neighbours(pr, &spec, set, &self.plan.rollout);
    }
}

/// The class-K decay 1 − α Δt the plan keeps, with its share of the filter's rate.
fn decay(spec: &BarrierSpec, dt_s: f64) -> f64 {
    1.0 - PLAN_RATE_SHARE * spec.rate_ps * dt_s
}

/// The planes of every step: the ground, the band (when active) and the walls found for that
/// step, each with the filter's braking and the class-K rate, or α = 0 where the measured
/// state (with the acceleration flown now) already violates it. `warm` are the inputs of
/// `rollout`.
fn guard_planes(
    pr: &mut HorizonProblem,
    spec: &BarrierSpec,
    set: &InputSet,
    rollout: &Rollout,
    warm: &[f64],
    band: Option<(f64, f64)>,
) {
    let n = pr.horizon;
    let dt_s = pr.dt_s;
    let decay = decay(spec, dt_s);
    let x0 = pr.initial;
    let flown = pr.barriers.flown_accel_mps2;
    let b = &mut pr.barriers;
    let now = Node {
        x: &x0,
        accel_mps2: flown,
    };
    // Node k of the warm start.
    let warm_node = |k: usize| Node {
        x: &rollout.states[k],
        accel_mps2: if k == 0 {
            flown
        } else {
            model::input_at(warm, k - 1)
        },
    };
    let plane = |normal: Vector3<f64>, offset_m: f64, counts_acceleration: bool| {
        plane_barrier(
            spec,
            set,
            (normal, offset_m),
            counts_acceleration,
            (decay, dt_s),
            now,
        )
    };
    for k in 1..=n {
        let mut count = 0;
        let mut push = |p: Barrier| {
            if count < MAX_BARRIERS_PER_STEP {
                b.planes[k][count] = p;
                count += 1;
            }
        };
        // A plane whose barrier along the warm start stays above the reach is slack in
        // any plan near it: leaving it out changes nothing but the solve time.
        let near = |p: &Barrier| {
            p.value(warm_node(k - 1), spec.lag_s) < BARRIER_REACH_M
                || p.value(warm_node(k), spec.lag_s) < BARRIER_REACH_M
        };
        let mut push = |p: Barrier| {
            if near(&p) {
                push(p);
            }
        };
        push(plane(Vector3::z(), spec.clearance_m, true));
        if let Some((lo, hi)) = band {
            push(plane(Vector3::z(), lo, false));
            push(plane(-Vector3::z(), -hi, false));
        }
        // The filter at the state of step k − 1 sees each surface along the normal from
        // there; the walls of step k have the normals from the next state, which turn away
        // from a corner the plan passes.
        let src = if spec.walls_from_step_start { k - 1 } else { k };
        for j in 0..pr.walls.counts[src] {
            let normal = pr.walls.normals[src][j];
            if normal != Vector3::zeros() {
                push(plane(
                    normal,
                    normal.dot(&pr.walls.points[src][j]) + spec.clearance_m,
                    true,
                ));
            }
        }
        b.counts[k] = count;
        share_planes(b, k);
    }
}

/// Marks each plane of step k with the plane of step k − 1 that has the same h, if any.
fn share_planes(b: &mut Barriers, k: usize) {
    let (before, at) = b.planes.split_at(k);
    let before = &before[k - 1][..b.counts[k - 1]];
    for (id, plane) in b.plane_ids[k].iter_mut().zip(&at[0][..b.counts[k]]) {
        // Fewer than MAX_BARRIERS_PER_STEP (11) planes fit a u8 below UNSHARED.
        *id = before
            .iter()
            .position(|p| p.same_value_as(plane))
            .map_or(UNSHARED, |i| i as u8);
    }
}

/// One plane (`normal`, offset) with the filter's braking and the plan's `decay` over steps of
/// `dt_s`, counting the flown acceleration or not, and α = 0 where the measured node `now`
/// already violates it.
fn plane_barrier(
    spec: &BarrierSpec,
    set: &InputSet,
    (normal, offset_m): (Vector3<f64>, f64),
    counts_acceleration: bool,
    (decay, dt_s): (f64, f64),
    now: Node<'_>,
) -> Barrier {
    let mut p = Barrier {
        normal,
        offset_m,
        braking_mps2: spec.braking_mps2(set, &normal),
        keep: decay,
        counts_acceleration,
        lead_s2: if counts_acceleration {
            spec.lag_s * dt_s
        } else {
            0.0
        },
    };
    if p.value(now, spec.lag_s) < 0.0 {
        p.keep = 1.0;
    }
    p
}

/// The neighbours' cylinders of every step (the filter's), where the warm start is within
/// its vertical reach, against each neighbour's own track (without the pass-right bias).
///
/// The track follows the neighbour's shared intent where it has one, which the filter (on
/// Eq. 8 from the last report) does not know. Extrapolating at the reported velocity as the
/// filter does was measured and not kept (docs/REPLANNER.md §7): over the acceptance sets it
/// did no better, and without the filter two of 320 vehicles in the hard towns did not arrive.
fn guard_neighbours(pr: &mut HorizonProblem, spec: &BarrierSpec, set: &InputSet, rollout: &Rollout) {
    let n = pr.horizon;
    let decay = decay(spec, pr.dt_s);
    let x0 = pr.initial;
    let horizontal = Vector3::x();
    let a_rel = 2.0 * spec.braking_mps2(set, &horizontal);
    let a_max = spec.deliverable.support(&horizontal);
    let vertical_reach = spec.clearance_m + spec.radius_m + VERTICAL_OVERLAP_M;
    for k in 1..=n {
        let mut count = 0;
        for j in 0..pr.neighbours.count {
            let eta = |i: usize| pr.neighbours.tracks[j][i] - pr.neighbours.bias_m[j];
            if (rollout.states[k].position_m.z - eta(k).z).abs() >= vertical_reach {
                continue;
            }
            let velocity = |i: usize| {
                if i < n {
                    (eta(i + 1) - eta(i)) / pr.dt_s
                } else {
                    (eta(i) - eta(i - 1)) / pr.dt_s
                }
            };
            let age = pr.neighbours.age_s[j];
            let coast = |i: usize| x0.position_m + x0.velocity_mps * (i as f64 * pr.dt_s);
            let mut nbar = NeighbourBarrier {
                eta_m: [eta(k - 1), eta(k)],
                velocity_mps: [velocity(k - 1), velocity(k)],
                coast_m: [coast(k - 1), coast(k)],
                coast_velocity_mps: x0.velocity_mps,
                distance_m: spec.clearance_m + spec.radius_m + 0.5 * a_max * age * age,
                closing_bias_mps: a_max * age,
                braking_mps2: a_rel,
                keep: decay,
            };
            let now = NeighbourBarrier {
                eta_m: [eta(0); 2],
                velocity_mps: [velocity(0); 2],
                coast_m: [x0.position_m; 2],
                ..nbar
            };
            if now.value(&x0, 0, spec.lag_s) < 0.0 {
                nbar.keep = 1.0;
            }
            let states = &rollout.states;
            if nbar.value(&states[k - 1], 0, spec.lag_s) >= BARRIER_REACH_M
                && nbar.value(&states[k], 1, spec.lag_s) >= BARRIER_REACH_M
            {
                continue;
            }
            pr.barriers.neighbours[k][count] = nbar;
            // j < MAX_PROBLEM_NEIGHBOURS (16) fits a u8 below UNSHARED.
            pr.barriers.neighbour_ids[k][count] = j as u8;
            count += 1;
        }
        pr.barriers.neighbour_counts[k] = count;
    }
}

/// What this crate's tracking controller delivers to a scenario's vehicles: the safety
/// filter's output set.
pub fn deliverable_for(scenario: &Scenario) -> InputSet {
    InputSet::deliverable_by(&controller_gains_for(scenario))
}

/// The tracking controller's gains for a scenario's vehicles.
pub fn controller_gains_for(scenario: &Scenario) -> ControllerGains {
    ControllerGains {
        max_accel_mps2: ControllerGains::default()
            .max_accel_mps2
            .max(scenario.vehicles.max_accel_mps2),
        ..ControllerGains::default()
    }
}
