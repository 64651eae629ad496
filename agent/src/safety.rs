//! The safety layer between the replanner and the tracking controller: a control-barrier-function
//! filter on the commanded acceleration that no neighbour term can override.
//!
//! The replanner's walls are penalties (Eq. 7 and the contact term) weighed against neighbours
//! and the reference, so a crowd can push a plan into a building (docs/REPLANNER.md §5). This
//! filter puts the map, the ground and the sensed obstacles first. For each surface point q
//! within reach, with
//! outward normal n, it keeps the braking-aware barrier
//!
//! ```text
//! h = n·(p − q) + τ v_n + ½ τ² a_t − (r + margin) − max(0, −v_n')² / (2 a_b),
//! v_n = n·v,  a_t = min(0, n·a_now),  v_n' = v_n + τ a_t
//! ```
//!
//! non-negative: the clearance left when the flown acceleration a_now goes on towards the
//! surface for the reaction lag τ (the helicopter tilts back through level before it brakes;
//! docs/REPLANNER.md §6 gives the lag measured on the model) and the vehicle then
//! stops at the braking acceleration a_b along n. With the command a acting on that state,
//! the condition ḣ ≥ −α h reads, linear in a,
//!
//! ```text
//! (τ + max(0, −v_n')/a_b) n·a ≥ −α h − v_n',
//! ```
//!
//! so the filter moves the controller's acceleration the least it can (alternating projections
//! onto these half-spaces and the set the controller can deliver) until every one holds; when a
//! half-space asks for more than a_b the vehicle brakes at a_b along n (the fallback). Inside the
//! margin (h < 0) the same rule pushes the vehicle out. The filter is idle (returns the
//! command bit for bit) whenever no barrier is at stake.
//!
//! Neighbours get the same barrier on their horizontal centre distance (2r + margin) while the
//! vertical gap is less than 2r + margin + [`VERTICAL_OVERLAP_M`] (a vertical cylinder), with
//! the relative velocity, both vehicles braking (2 a_b), and each vehicle taking half of the relative
//! acceleration the condition asks for (the reciprocal split of multi-robot CBFs: the other
//! vehicle's filter takes the other half). A neighbour's position is its table estimate
//! (Eq. 8 from its last report); since that report it may have braked or turned towards us at
//! up to the deliverable acceleration a, so the barrier's distance shrinks by ½ a age² and the
//! closing speed grows by a age.

use config::Map;
use config::summary::{SAFETY_CAUSE_KINDS, SAFETY_GROUND, SAFETY_NEIGHBOURS, SAFETY_SURFACES};
use nalgebra::Vector3;

use crate::neighbours::NeighbourTable;
use crate::obstacles::ObstacleSet;
use crate::replanner::{InputSet, guard_normal, outward_normal};

/// Largest number of surfaces and of neighbours the filter guards at once (the most demanding
/// of each are kept).
pub const MAX_GUARDED: usize = 8;

/// Parameters of the barrier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyParams {
    /// Vehicle radius (m).
    pub radius_m: f64,
    /// Clearance kept beyond the radius (m).
    pub margin_m: f64,
    /// Reaction lag τ between a commanded and a flown acceleration (s).
    pub lag_s: f64,
    /// Class-K gain α of ḣ ≥ −α h (1/s).
    pub rate_ps: f64,
    /// Share of the deliverable acceleration along n assumed for braking.
    pub braking_share: f64,
}

impl SafetyParams {
    /// The parameters a scenario gives (its `[safety]` table) for its vehicles.
    pub fn for_scenario(s: &config::Scenario) -> SafetyParams {
        SafetyParams::from_spec(s.vehicles.radius_m, &s.safety)
    }

    /// The parameters of `spec` for a vehicle of radius `radius_m`.
    pub fn from_spec(radius_m: f64, spec: &config::scenario::SafetySpec) -> SafetyParams {
        SafetyParams {
            radius_m,
            margin_m: spec.margin_m,
            lag_s: spec.lag_s,
            rate_ps: spec.rate_ps,
            braking_share: spec.braking_share,
        }
    }
}

/// One guarded surface: a half-space n·a ≥ bound on the acceleration.
#[derive(Debug, Clone, Copy, Default)]
struct HalfSpace {
    normal: Vector3<f64>,
    bound_mps2: f64,
    /// What it guards: an index of [`config::summary::SAFETY_CAUSES`].
    cause: usize,
}

/// The filter of one vehicle, with its intervention count.
#[derive(Debug, Clone)]
pub struct SafetyFilter {
    /// Barrier parameters.
    pub params: SafetyParams,
    /// What the controller can deliver (m/s²): the filter's output stays inside it.
    pub deliverable: InputSet,
    /// Whether the filter acts (off: the controller's command passes unchanged, for ablations).
    pub enabled: bool,
    /// Control steps at which the filter changed the command.
    pub interventions: u32,
    /// Those steps by what the command would have broken, per
    /// [`config::summary::SAFETY_CAUSES`] (a step counts under every kind it broke).
    pub causes: [u32; SAFETY_CAUSE_KINDS],
    /// Barriers of buildings, the ground and obstacles.
    surfaces: Guarded,
    /// Barriers of neighbours.
    vehicles: Guarded,
    /// Time and measured velocity of the last filtered step, for the flown acceleration.
    last_velocity: Option<(f64, Vector3<f64>)>,
    /// Where the vehicle is headed: the plan's position [`HEADING_LOOKAHEAD_S`] ahead, set
    /// before each step; at a corner, the plane kept clear of it ([`guard_normal`]).
    pub heading_m: Option<Vector3<f64>>,
}

/// How far ahead along its plan the filter takes a vehicle's heading (s).
pub const HEADING_LOOKAHEAD_S: f64 = 1.0;

/// A fixed-capacity set of half-spaces that keeps the most demanding ones.
#[derive(Debug, Clone, Copy, Default)]
struct Guarded {
    halves: [HalfSpace; MAX_GUARDED],
    count: usize,
}

impl Guarded {
    fn as_slice(&self) -> &[HalfSpace] {
        &self.halves[..self.count]
    }

    /// Keeps `half`, replacing the least demanding one when full.
    fn push(&mut self, half: HalfSpace) {
        if self.count < MAX_GUARDED {
            self.halves[self.count] = half;
            self.count += 1;
        } else if let Some(weakest) = self.halves[..self.count]
            .iter_mut()
            .min_by(|a, b| a.bound_mps2.total_cmp(&b.bound_mps2))
            .filter(|w| w.bound_mps2 < half.bound_mps2)
        {
            *weakest = half;
        }
    }
}

pub use crate::replanner::barriers::VERTICAL_OVERLAP_M;

/// Longest gap between two filtered steps over which the flown acceleration is estimated (s).
const MAX_VELOCITY_GAP_S: f64 = 0.1;

/// Alternating projections per filtered command (a handful converge for a few walls).
const MAX_PROJECTION_ROUNDS: usize = 16;

impl SafetyFilter {
    /// A filter with `params` whose output stays in `deliverable`.
    pub fn new(params: SafetyParams, deliverable: InputSet) -> SafetyFilter {
        SafetyFilter {
            params,
            deliverable,
            enabled: true,
            interventions: 0,
            causes: [0; SAFETY_CAUSE_KINDS],
            surfaces: Guarded::default(),
            vehicles: Guarded::default(),
            last_velocity: None,
            heading_m: None,
        }
    }

    /// The braking acceleration assumed along the unit normal `n` (m/s²).
    pub fn braking_mps2(&self, n: &Vector3<f64>) -> f64 {
        self.params.braking_share * self.deliverable.support(n)
    }

    /// How far from a surface the filter looks at speed `speed_mps` (m): the margin, the lag's
    /// travel and the stopping distance at the weakest braking, plus a metre.
    pub fn reach_m(&self, speed_mps: f64) -> f64 {
        let weakest = self.params.braking_share
            * self
                .deliverable
                .horizontal_mps2
                .min(self.deliverable.vertical_mps2)
                .max(1e-3);
        self.params.radius_m
            + self.params.margin_m
            + self.params.lag_s * speed_mps
            + speed_mps * speed_mps / (2.0 * weakest)
            + 1.0
    }

    /// The barrier h of a surface point `q` at signed distance `dist_m` (negative inside) from
    /// a vehicle at `p` moving at `v` and accelerating at `a_now`, with the outward normal and
    /// the normal closing speed after the lag; `None` where the normal is undefined.
    ///
    /// The lag is counted on the state it leads to: an acceleration towards the surface goes
    /// on for τ before braking starts (the helicopter must tilt back through level first), so
    /// h is the clearance left at the end of a full stop from p + τ v + ½ τ² a_t, v + τ a_t,
    /// a_t = min(0, n·a_now); an acceleration away from the surface earns no credit.
    pub fn barrier(
        &self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        a_now: &Vector3<f64>,
        q: &Vector3<f64>,
        dist_m: f64,
    ) -> Option<(f64, Vector3<f64>, f64)> {
        let n = outward_normal(p, q, dist_m)?;
        let (h, vn) = self.barrier_along(v, a_now, (dist_m, &n));
        Some((h, n, vn))
    }

    /// [`Self::barrier`] of a plane with the unit normal `n` at `clearance_m` from the vehicle
    /// along it: h and the normal closing speed after the lag.
    pub fn barrier_along(
        &self,
        v: &Vector3<f64>,
        a_now: &Vector3<f64>,
        (clearance_m, n): (f64, &Vector3<f64>),
    ) -> (f64, f64) {
        let sp = &self.params;
        let toward = n.dot(a_now).min(0.0);
        let vn = n.dot(v) + sp.lag_s * toward;
        let closing = (-vn).max(0.0);
        let a_b = self.braking_mps2(n);
        let dist_after_lag = clearance_m + sp.lag_s * n.dot(v) + 0.5 * sp.lag_s * sp.lag_s * toward;
        let h = dist_after_lag - (sp.radius_m + sp.margin_m) - closing * closing / (2.0 * a_b);
        (h, vn)
    }

    /// The acceleration flown at `time_s` with the measured velocity `v`: the change of
    /// velocity since the last filtered control step (zero after a gap or at the start).
    pub fn flown_acceleration(&self, time_s: f64, v: Vector3<f64>) -> Vector3<f64> {
        match self.last_velocity {
            Some((t, v_last)) if time_s > t && time_s - t <= MAX_VELOCITY_GAP_S => {
                (v - v_last) / (time_s - t)
            }
            _ => Vector3::zeros(),
        }
    }

    /// Adds the half-space of one surface point, keeping the most demanding ones; `cause`
    /// says what the surface is ([`SAFETY_SURFACES`] or [`SAFETY_GROUND`]).
    fn guard(
        &mut self,
        v: &Vector3<f64>,
        a_now: &Vector3<f64>,
        (clearance_m, normal): (f64, Option<Vector3<f64>>),
        cause: usize,
    ) {
        let Some(n) = normal else {
            return;
        };
        let (h, vn) = self.barrier_along(v, a_now, (clearance_m, &n));
        let a_b = self.braking_mps2(&n);
        let sp = &self.params;
        let gain = sp.lag_s + (-vn).max(0.0) / a_b;
        let bound = ((-sp.rate_ps * h - vn) / gain).min(a_b);
        self.surfaces.push(HalfSpace {
            normal: n,
            bound_mps2: bound,
            cause,
        });
    }

    /// Adds the reciprocal half-space of one neighbour at `q` moving at `vq`, last heard
    /// `age_s` ago.
    fn guard_neighbour(
        &mut self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        q: &Vector3<f64>,
        vq: &Vector3<f64>,
        age_s: f64,
    ) {
        let sp = &self.params;
        // A vertical cylinder around the neighbour: separations are kept horizontally, so a
        // crowd below the roofs spreads out rather than pushing its members up or down out of
        // their team's band (and into the ground, which a sphere's normal did on slow radios).
        if (p.z - q.z).abs() >= 2.0 * sp.radius_m + sp.margin_m + VERTICAL_OVERLAP_M {
            return;
        }
        let level = |x: &Vector3<f64>| Vector3::new(x.x, x.y, 0.0);
        let span = (level(p) - level(q)).norm();
        let Some(n) = outward_normal(&level(p), &level(q), span) else {
            return;
        };
        let a_b = self.braking_mps2(&n);
        // Since its report the neighbour may have accelerated towards us (braking in front of
        // us, for a wall) at up to what a vehicle delivers: its estimate may be ½ a age² too far
        // and its closing speed a age too slow.
        let age = age_s.max(0.0);
        let a_max = self.deliverable.support(&n);
        let vn = n.dot(&(v - vq)) - a_max * age;
        let closing = (-vn).max(0.0);
        let uncertainty = 0.5 * a_max * age * age;
        let h = span - (2.0 * sp.radius_m + sp.margin_m + uncertainty) + sp.lag_s * vn
            - closing * closing / (4.0 * a_b);
        let gain = sp.lag_s + closing / (2.0 * a_b);
        let bound = (0.5 * (-sp.rate_ps * h - vn) / gain).min(a_b);
        self.vehicles.push(HalfSpace {
            normal: n,
            bound_mps2: bound,
            cause: SAFETY_NEIGHBOURS,
        });
    }

    /// Adds the half-spaces of the building surfaces within `reach_m` of a vehicle at `p`
    /// moving at `v`, a corner's along the plane that keeps the heading clear.
    fn guard_buildings(
        &mut self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        a_now: &Vector3<f64>,
        map: &Map,
        reach_m: f64,
    ) {
        let toward = self.heading_m.unwrap_or(*p);
        let keep_m = self.params.radius_m + self.params.margin_m;
        map.for_each_surface_within(*p, reach_m, |s| {
            let corner = s.corner_normals.map(|walls| (walls, keep_m));
            let n = guard_normal((p, &toward), (&s.point_m, s.distance_m), corner);
            // Along a corner's chosen plane the clearance is the plane's, not the distance.
            let clearance = match (n, s.corner_normals) {
                (Some(n), Some(_)) => n.dot(&(p - s.point_m)),
                _ => s.distance_m,
            };
            self.guard(v, a_now, (clearance, n), SAFETY_SURFACES)
        });
    }

    /// The acceleration to command instead of `desired_mps2` for a vehicle at `p` moving at `v`
    /// at time `time_s`, near `map`, the sensed `obstacles` and the `neighbours` heard; counts
    /// an intervention when it differs.
    #[allow(clippy::too_many_arguments)]
    pub fn filter(
        &mut self,
        p: Vector3<f64>,
        v: Vector3<f64>,
        desired_mps2: Vector3<f64>,
        time_s: f64,
        map: &Map,
        obstacles: &ObstacleSet,
        neighbours: &NeighbourTable,
    ) -> Vector3<f64> {
        let a_now = self.flown_acceleration(time_s, v);
        // Kept when off too: the replanner reads the flown acceleration from here.
        self.last_velocity = Some((time_s, v));
        if !self.enabled {
            return desired_mps2;
        }
        self.surfaces.count = 0;
        self.vehicles.count = 0;
        let reach = self.reach_m(v.norm() + self.params.lag_s * a_now.norm());
        self.guard_buildings(&p, &v, &a_now, map, reach);
        // The ground is a surface too (the map's floor, z = 0): a crowd must not press a
        // vehicle into it either.
        if p.z <= reach {
            let q = Vector3::new(p.x, p.y, 0.0);
            self.guard(&v, &a_now, (p.z, outward_normal(&p, &q, p.z)), SAFETY_GROUND);
        }
        for o in obstacles.iter() {
            let (q, d) = o.solid_at(time_s).nearest_point(p);
            // Inside an obstacle its nearest point is p itself: no normal to push along.
            if d > 0.0 && d <= reach {
                self.guard(&v, &a_now, (d, outward_normal(&p, &q, d)), SAFETY_SURFACES);
            }
        }
        for nb in neighbours.iter() {
            let age = nb.age_s(time_s);
            if age > neighbours.expiry_s {
                continue;
            }
            let q = nb.predicted_position_m(time_s);
            if (q - p).norm() <= 2.0 * reach {
                self.guard_neighbour(&p, &v, &q, &nb.velocity_mps, age);
            }
        }
        let holds = |a: &Vector3<f64>, h: &HalfSpace| h.normal.dot(a) >= h.bound_mps2 - 1e-9;
        let satisfied = |a: &Vector3<f64>, hs: &[HalfSpace]| hs.iter().all(|h| holds(a, h));
        let (surfaces, vehicles) = (self.surfaces.as_slice(), self.vehicles.as_slice());
        if satisfied(&desired_mps2, surfaces) && satisfied(&desired_mps2, vehicles) {
            return desired_mps2;
        }
        let mut broken = [false; SAFETY_CAUSE_KINDS];
        for h in surfaces
            .iter()
            .chain(vehicles)
            .filter(|h| !holds(&desired_mps2, h))
        {
            broken[h.cause] = true;
        }
        for (count, _) in self.causes.iter_mut().zip(broken).filter(|(_, b)| *b) {
            *count = count.saturating_add(1);
        }
        // Every barrier first, surfaces last in each round; then, if they conflict (a
        // neighbour pushing towards a wall), the surfaces alone: a building is never traded
        // for a neighbour.
        let mut a = self.project_onto(desired_mps2, vehicles, surfaces);
        if !satisfied(&a, surfaces) {
            a = self.project_onto(a, &[], surfaces);
        }
        self.interventions = self.interventions.saturating_add(1);
        a
    }

    /// Alternating projections of `a` onto the half-spaces and the deliverable set.
    fn project_onto(&self, mut a: Vector3<f64>, first: &[HalfSpace], then: &[HalfSpace]) -> Vector3<f64> {
        for _ in 0..MAX_PROJECTION_ROUNDS {
            let mut violated = false;
            for h in first.iter().chain(then) {
                let slack = h.normal.dot(&a) - h.bound_mps2;
                if slack < 0.0 {
                    a -= h.normal * slack;
                    violated = true;
                }
            }
            a = self.deliverable.project(a);
            if !violated {
                break;
            }
        }
        a
    }
}

#[cfg(test)]
mod tests;
