//! The referee: judges a run from ground-truth telemetry, one tick at a time.
//!
//! Per tick it checks every pair of vehicles (O(n²), n = 16: 120 pairs) and every vehicle
//! against the buildings, and keeps running figures. All state lives in arrays sized at
//! construction; a tick allocates nothing except when it pushes an event.
//!
//! Encounters are counted once: a pair (or a vehicle and the buildings) enters an encounter
//! when the distance drops under the threshold and leaves it only when the distance is back
//! over the threshold plus a hysteresis, so jitter around the threshold counts once.

use config::obstacles::MAX_OBSTACLES;
use config::wire::TelemetrySample;
use config::{Map, Scenario};
use nalgebra::Vector3;

use crate::events::{Event, EventKind, EventLog};

/// Hysteresis of the referee's encounter counting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefereeSettings {
    /// Distance over the threshold at which an encounter ends (m).
    pub hysteresis_m: f64,
    /// Building clearances are measured up to this distance (m); farther counts as open.
    pub building_search_m: f64,
}

impl Default for RefereeSettings {
    fn default() -> Self {
        RefereeSettings {
            hysteresis_m: 0.5,
            building_search_m: 30.0,
        }
    }
}

/// The referee's figures of a run so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefereeSummary {
    /// Vehicles judged.
    pub agents: u32,
    /// Vehicles that reached their designated point.
    pub arrived: u32,
    /// Vehicles declared lost.
    pub lost: u32,
    /// Vehicle–vehicle collision encounters.
    pub vehicle_collisions: u32,
    /// Vehicle–building collision encounters.
    pub building_collisions: u32,
    /// Vehicle–ground collision encounters (centre lower than the radius).
    pub ground_collisions: u32,
    /// Lowest altitude of a vehicle centre (m); infinite without samples.
    pub min_altitude_m: f64,
    /// Vehicles that met an unmapped obstacle or entered a threat's keep-out.
    pub obstacle_collisions: u32,
    /// Smallest distance from a vehicle's surface to an unmapped obstacle or threat (m),
    /// infinite when none was ever present.
    pub min_threat_clearance_m: f64,
    /// Encounters closer than σ_min.
    pub conflicts: u32,
    /// Smallest centre distance between two vehicles (m); infinite with fewer than two.
    pub min_separation_m: f64,
    /// The pair of that smallest distance.
    pub min_separation_pair: Option<(u32, u32)>,
    /// Smallest distance from a vehicle centre to a building (m); infinite when none was near.
    pub min_building_clearance_m: f64,
    /// Time every surviving vehicle had arrived (s), or the last sample's time if not all did.
    pub mission_time_s: f64,
    /// Whether every surviving vehicle arrived.
    pub all_arrived: bool,
    /// Mean distance from the reference position over all samples (m).
    pub tracking_error_mean_m: f64,
    /// Largest distance from the reference position (m).
    pub tracking_error_max_m: f64,
}

/// Ground-truth judge of collisions, conflicts, separations, arrivals and tracking.
pub struct Referee {
    map: Map,
    settings: RefereeSettings,
    limits: Limits,
    present: Vec<bool>,
    positions: Vec<Vector3<f64>>,
    lost: Vec<bool>,
    pairs: Pairs,
    contacts: Contacts,
    tracks: Tracks,
    last_time_s: f64,
    judged: EventLog,
}

/// The swarm's size and the distances the referee judges by (m).
#[derive(Debug, Clone, Copy)]
struct Limits {
    count: usize,
    collision_m: f64,
    radius_m: f64,
    sigma_min_m: f64,
    arrival_radius_m: f64,
}

/// Every pair (i × count + j, i < j): contact, conflict, closest distance; counts, closest pair.
struct Pairs {
    collision: Vec<bool>,
    conflict: Vec<bool>,
    min_m: Vec<f64>,
    vehicle_collisions: u32,
    conflicts: u32,
    min_separation_m: f64,
    min_separation_pair: Option<(u32, u32)>,
    /// The smallest separation of the last tick judged, and its pair.
    tick_min_separation: Option<(f64, [u32; 2])>,
}

/// Each vehicle against the buildings, the ground and the unmapped obstacles.
struct Contacts {
    building: Vec<bool>,
    ground: Vec<bool>,
    min_altitude_m: f64,
    ground_collisions: u32,
    building_min_m: Vec<f64>, // each centre's smallest building clearance (m), < 0 inside
    building_collisions: u32,
    /// Whether vehicle v is touching obstacle o (v × MAX_OBSTACLES).
    obstacle: Vec<bool>,
    obstacle_collisions: u32,
    min_threat_clearance_m: f64,
}

/// Each vehicle's designated point, arrival and tracking error.
struct Tracks {
    targets: Vec<Option<Vector3<f64>>>,
    arrival_s: Vec<Option<f64>>,
    sum_m: Vec<f64>,
    samples: Vec<u64>,
    max_m: Vec<f64>,
}

impl Referee {
    /// A referee for the scenario's vehicles, each targeting its team's designated point.
    pub fn new(scenario: &Scenario, map: &Map, settings: RefereeSettings) -> Referee {
        let n = scenario.vehicles.count as usize;
        let mut targets = vec![None; n];
        for team in &scenario.teams {
            for (&id, &cell) in team.members.iter().zip(&team.cells) {
                if let (Some(slot), Some(p)) = (
                    targets.get_mut(id as usize),
                    scenario.designated_point(team, cell),
                ) {
                    *slot = Some(Vector3::from(p));
                }
            }
        }
        let r = scenario.vehicles.radius_m;
        Referee {
            map: map.clone(),
            settings,
            limits: Limits {
                count: n,
                collision_m: 2.0 * r,
                radius_m: r,
                sigma_min_m: scenario.replanner.sigma_min_m,
                arrival_radius_m: scenario.mission.arrival_radius_m,
            },
            present: vec![false; n],
            positions: vec![Vector3::zeros(); n],
            lost: vec![false; n],
            pairs: Pairs {
                collision: vec![false; n * n],
                conflict: vec![false; n * n],
                min_m: vec![f64::INFINITY; n * n],
                vehicle_collisions: 0,
                conflicts: 0,
                min_separation_m: f64::INFINITY,
                min_separation_pair: None,
                tick_min_separation: None,
            },
            contacts: Contacts {
                building: vec![false; n],
                ground: vec![false; n],
                min_altitude_m: f64::INFINITY,
                ground_collisions: 0,
                building_min_m: vec![f64::INFINITY; n],
                building_collisions: 0,
                obstacle: vec![false; n * MAX_OBSTACLES],
                obstacle_collisions: 0,
                min_threat_clearance_m: f64::INFINITY,
            },
            tracks: Tracks {
                targets,
                arrival_s: vec![None; n],
                sum_m: vec![0.0; n],
                samples: vec![0; n],
                max_m: vec![0.0; n],
            },
            last_time_s: 0.0,
            judged: EventLog::new(),
        }
    }

    /// Sets vehicle `id`'s designated point (after a reassignment); its arrival is reset.
    pub fn set_target(&mut self, id: u32, target_m: [f64; 3]) {
        if let Some(t) = self.tracks.targets.get_mut(id as usize) {
            *t = Some(Vector3::from(target_m));
            self.tracks.arrival_s[id as usize] = None;
        }
    }

    /// A replacement for lost vehicle `id` joins, heading for `target_m`: it is judged again.
    /// False when `id` was not lost.
    pub fn revive(&mut self, id: u32, target_m: [f64; 3]) -> bool {
        let i = id as usize;
        if i < self.limits.count && self.lost[i] {
            self.lost[i] = false;
            self.present[i] = false;
            self.set_target(id, target_m);
            return true;
        }
        false
    }

    /// Judges the live vehicles of the last tick against the unmapped obstacles' true solids
    /// (`(track, solid, name)`): clearance and collisions.
    pub fn observe_obstacles<'n>(
        &mut self,
        solids: impl Iterator<Item = (u32, config::obstacles::Solid, &'n str)>,
    ) {
        let time_s = self.last_time_s;
        for (track, solid, name) in solids {
            let k = track as usize;
            if k >= MAX_OBSTACLES {
                continue;
            }
            for i in 0..self.limits.count {
                if !self.present[i] {
                    continue;
                }
                let clearance = solid.nearest_point(self.positions[i]).1 - self.limits.radius_m;
                self.contacts.min_threat_clearance_m = self.contacts.min_threat_clearance_m.min(clearance);
                let contact = &mut self.contacts.obstacle[i * MAX_OBSTACLES + k];
                if !*contact && clearance < 0.0 {
                    *contact = true;
                    self.contacts.obstacle_collisions += 1;
                    self.judged.record(
                        time_s,
                        EventKind::ObstacleCollision,
                        i as u32,
                        Some(track),
                        Some(clearance),
                        name,
                    );
                } else if *contact && clearance >= self.settings.hysteresis_m {
                    *contact = false;
                }
            }
        }
    }

    /// Vehicle `id` is lost: it is judged no more and need not arrive. False when it already was.
    pub fn mark_lost(&mut self, id: u32) -> bool {
        let i = id as usize;
        if i < self.limits.count && !self.lost[i] {
            self.lost[i] = true;
            return true;
        }
        false
    }

    /// Judges one tick: the ground truth of every live vehicle at the same time.
    ///
    /// Samples with an unknown id or from a lost vehicle are ignored.
    pub fn observe_tick(&mut self, samples: &[TelemetrySample]) {
        let n = self.limits.count;
        self.present.iter_mut().for_each(|p| *p = false);
        let mut time_s = self.last_time_s;
        for s in samples {
            let i = s.id as usize;
            if i >= n || self.lost[i] {
                continue;
            }
            self.present[i] = true;
            self.positions[i] = Vector3::from(s.position_m);
            time_s = s.time_s;
            let err = (Vector3::from(s.position_m) - Vector3::from(s.reference_m)).norm();
            self.tracks.sum_m[i] += err;
            self.tracks.samples[i] += 1;
            self.tracks.max_m[i] = self.tracks.max_m[i].max(err);
        }
        self.last_time_s = time_s;
        self.pairs.tick_min_separation = None;
        for i in 0..n {
            if self.present[i] {
                self.judge_vehicle(i, time_s);
            }
        }
        for i in 0..n {
            if !self.present[i] {
                continue;
            }
            for j in i + 1..n {
                if self.present[j] {
                    self.judge_pair(i, j, time_s);
                }
            }
        }
    }

    fn judge_vehicle(&mut self, i: usize, time_s: f64) {
        let p = self.positions[i];
        if let Some(c) = self.map.clearance(p, self.settings.building_search_m) {
            let own = &mut self.contacts.building_min_m[i];
            *own = own.min(c.distance_m);
            if !self.contacts.building[i] && c.distance_m < self.limits.radius_m {
                self.contacts.building[i] = true;
                self.contacts.building_collisions += 1;
                let name = self.map.buildings[c.building].name.clone();
                self.judged.record(
                    time_s,
                    EventKind::BuildingCollision,
                    i as u32,
                    None,
                    Some(c.distance_m),
                    &name,
                );
            } else if self.contacts.building[i]
                && c.distance_m >= self.limits.radius_m + self.settings.hysteresis_m
            {
                self.contacts.building[i] = false;
            }
        } else {
            self.contacts.building[i] = false;
        }
        // The ground is the map's floor: a sphere whose centre is lower than its radius has
        // struck it, whatever the state penalty of the replanner says.
        self.contacts.min_altitude_m = self.contacts.min_altitude_m.min(p.z);
        if !self.contacts.ground[i] && p.z < self.limits.radius_m {
            self.contacts.ground[i] = true;
            self.contacts.ground_collisions += 1;
            self.judged.record(
                time_s,
                EventKind::GroundCollision,
                i as u32,
                None,
                Some(p.z),
                "ground",
            );
        } else if self.contacts.ground[i] && p.z >= self.limits.radius_m + self.settings.hysteresis_m {
            self.contacts.ground[i] = false;
        }
        if let (None, Some(target)) = (self.tracks.arrival_s[i], self.tracks.targets[i]) {
            let d = (p - target).norm();
            if d <= self.limits.arrival_radius_m {
                self.tracks.arrival_s[i] = Some(time_s);
                self.judged
                    .record(time_s, EventKind::Arrival, i as u32, None, Some(d), "");
            }
        }
    }

    fn judge_pair(&mut self, i: usize, j: usize, time_s: f64) {
        let d = (self.positions[i] - self.positions[j]).norm();
        let k = i * self.limits.count + j;
        if d < self.pairs.min_m[k] {
            self.pairs.min_m[k] = d;
        }
        if d < self.pairs.min_separation_m {
            self.pairs.min_separation_m = d;
            self.pairs.min_separation_pair = Some((i as u32, j as u32));
        }
        if self.pairs.tick_min_separation.is_none_or(|(m, _)| d < m) {
            self.pairs.tick_min_separation = Some((d, [i as u32, j as u32]));
        }
        let h = self.settings.hysteresis_m;
        if !self.pairs.collision[k] && d < self.limits.collision_m {
            self.pairs.collision[k] = true;
            self.pairs.vehicle_collisions += 1;
            self.judged.record(
                time_s,
                EventKind::VehicleCollision,
                i as u32,
                Some(j as u32),
                Some(d),
                "",
            );
        } else if self.pairs.collision[k] && d >= self.limits.collision_m + h {
            self.pairs.collision[k] = false;
        }
        if !self.pairs.conflict[k] && d < self.limits.sigma_min_m {
            self.pairs.conflict[k] = true;
            self.pairs.conflicts += 1;
            self.judged
                .record(time_s, EventKind::Conflict, i as u32, Some(j as u32), Some(d), "");
        } else if self.pairs.conflict[k] && d >= self.limits.sigma_min_m + h {
            self.pairs.conflict[k] = false;
        }
    }

    /// Every event the referee judged so far, in the order they happened.
    pub fn events(&self) -> &[Event] {
        self.judged.events()
    }

    /// The events judged since the last call (the world appends them to its log).
    pub fn new_events(&mut self) -> &[Event] {
        self.judged.unwritten()
    }

    /// The smallest centre distance between two live vehicles at the last tick judged (m), and
    /// the two; `None` with fewer than two.
    pub fn tick_min_separation(&self) -> Option<(f64, [u32; 2])> {
        self.pairs.tick_min_separation
    }

    /// Smallest distance ever seen between vehicles `a` and `b` (m); infinite if never both.
    pub fn pair_min_separation_m(&self, a: u32, b: u32) -> f64 {
        let (i, j) = (a.min(b) as usize, a.max(b) as usize);
        if j >= self.limits.count || i == j {
            return f64::INFINITY;
        }
        self.pairs.min_m[i * self.limits.count + j]
    }

    /// Smallest distance between vehicle `id` and any other vehicle (m); `None` if it was
    /// never seen beside another.
    pub fn vehicle_min_separation_m(&self, id: u32) -> Option<f64> {
        let d = (0..self.limits.count as u32)
            .map(|other| self.pair_min_separation_m(id, other))
            .fold(f64::INFINITY, f64::min);
        d.is_finite().then_some(d)
    }

    /// Smallest clearance of vehicle `id`'s centre to a building (m; negative inside, so the
    /// depth of a contact is radius − this); `None` if it never came within the search range.
    pub fn vehicle_min_building_clearance_m(&self, id: u32) -> Option<f64> {
        let d = *self.contacts.building_min_m.get(id as usize)?;
        d.is_finite().then_some(d)
    }

    /// Time vehicle `id` first reached its designated point (s).
    pub fn arrival_time_s(&self, id: u32) -> Option<f64> {
        self.tracks.arrival_s.get(id as usize).copied().flatten()
    }

    /// Mean and max tracking error of vehicle `id` (m), if it was seen.
    pub fn tracking_error_m(&self, id: u32) -> Option<(f64, f64)> {
        let i = id as usize;
        let n = *self.tracks.samples.get(i)?;
        (n > 0).then(|| (self.tracks.sum_m[i] / n as f64, self.tracks.max_m[i]))
    }

    /// The figures so far.
    pub fn summary(&self) -> RefereeSummary {
        let n = self.limits.count;
        let survivors = (0..n).filter(|&i| !self.lost[i]);
        let all_arrived = survivors.clone().all(|i| self.tracks.arrival_s[i].is_some());
        let last_arrival = survivors
            .filter_map(|i| self.tracks.arrival_s[i])
            .fold(0.0, f64::max);
        let samples: u64 = self.tracks.samples.iter().sum();
        RefereeSummary {
            agents: n as u32,
            // Vehicles lost after arriving no longer hold their cell: only survivors count.
            arrived: self
                .tracks
                .arrival_s
                .iter()
                .zip(&self.lost)
                .filter(|(a, lost)| a.is_some() && !**lost)
                .count() as u32,
            lost: self.lost.iter().filter(|&&l| l).count() as u32,
            vehicle_collisions: self.pairs.vehicle_collisions,
            building_collisions: self.contacts.building_collisions,
            ground_collisions: self.contacts.ground_collisions,
            min_altitude_m: self.contacts.min_altitude_m,
            obstacle_collisions: self.contacts.obstacle_collisions,
            min_threat_clearance_m: self.contacts.min_threat_clearance_m,
            conflicts: self.pairs.conflicts,
            min_separation_m: self.pairs.min_separation_m,
            min_separation_pair: self.pairs.min_separation_pair,
            min_building_clearance_m: self
                .contacts
                .building_min_m
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            mission_time_s: if all_arrived {
                last_arrival
            } else {
                self.last_time_s
            },
            all_arrived,
            tracking_error_mean_m: if samples > 0 {
                self.tracks.sum_m.iter().sum::<f64>() / samples as f64
            } else {
                0.0
            },
            tracking_error_max_m: self.tracks.max_m.iter().copied().fold(0.0, f64::max),
        }
    }
}
