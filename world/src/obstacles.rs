//! The world's side of unmapped obstacles: their ground truth, each vehicle's simulated sensor,
//! and the cooperative map built from what the vehicles report (paper §II-B, §II-C, Fig. 2).
//!
//! The world is the only process that knows where the obstacles are. Every tick it runs each
//! live vehicle's sensor on the ground truth — range and field of regard of
//! [`config::scenario::SensingSpec`], optional position noise — and publishes the detections
//! to that vehicle alone. Its own planning map, though, holds only what vehicles reported.

use config::obstacles::{SHAPE_BOX, SHAPE_CYLINDER, kind_code, reported_solid, sense};
use config::scenario::BuildingSpec;
use config::scenario::{ObstacleKind, ObstacleShape, ObstacleSpec, SensingSpec};
use config::wire::{ObstacleReport, TelemetrySample};
use config::{Map, ReferencePath, Scenario};
use nalgebra::{Vector2, Vector3};

/// How a vehicle came to be replanned around an obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplanCause {
    /// The vehicle itself found its reference blocked and asked.
    Asked,
    /// Another vehicle shared the obstacle and the vehicle's reference passes through it.
    Shared {
        /// Who shared it.
        by: u32,
    },
}

/// What the world learned from one report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReportOutcome {
    /// The obstacle entered the world's map with this report.
    pub newly_mapped: bool,
    /// Vehicles to replan around it, and why.
    pub replan: Vec<(u32, ReplanCause)>,
}

/// Ground truth, sensors and the cooperative map of one run.
pub struct ObstacleTracker {
    specs: Vec<ObstacleSpec>,
    sensing: SensingSpec,
    seed: u64,
    vehicles: usize,
    /// Whether vehicle v has detected obstacle o yet (v × o).
    detected: Vec<bool>,
    /// The latest report of each obstacle the world's map holds.
    mapped: Vec<Option<ObstacleReport>>,
    /// Obstacles each vehicle reported itself (the only ones its replans use without sharing).
    reported_by: Vec<Vec<Option<ObstacleReport>>>,
    /// Whether vehicle v was already replanned around obstacle o on its current plan.
    replanned: Vec<bool>,
    /// Replans done.
    pub replans: u32,
}

/// Detections of one vehicle at one tick (a sensor sees at most every obstacle once).
pub type Detection = (u32, ObstacleReport, bool);

impl ObstacleTracker {
    /// The tracker of a scenario's obstacles.
    pub fn new(scenario: &Scenario) -> ObstacleTracker {
        let n = scenario.vehicles.count as usize;
        let m = scenario.obstacles.len();
        ObstacleTracker {
            specs: scenario.obstacles.clone(),
            sensing: scenario.sensing.clone(),
            seed: scenario.seed,
            vehicles: n,
            detected: vec![false; n * m],
            mapped: vec![None; m],
            reported_by: vec![vec![None; m]; n],
            replanned: vec![false; n * m],
            replans: 0,
        }
    }

    /// Whether the scenario has any obstacle.
    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// The name of obstacle `track`.
    pub fn name(&self, track: u32) -> &str {
        self.specs.get(track as usize).map_or("?", |s| s.name.as_str())
    }

    /// The obstacles' true solids at `time_s` (those that have appeared) with their names,
    /// for the referee.
    pub fn truth(&self, time_s: f64) -> impl Iterator<Item = (u32, config::obstacles::Solid, &str)> + '_ {
        self.specs
            .iter()
            .enumerate()
            .filter_map(move |(k, o)| o.at(time_s).map(|(s, _)| (k as u32, s, o.name.as_str())))
    }

    /// Runs every live vehicle's sensor at tick `tick` (time `time_s`) on the vehicles' latest
    /// ground truth, calling `out` with (vehicle, detection, first time this vehicle saw it).
    pub fn detect(
        &mut self,
        tick: u64,
        time_s: f64,
        latest: &[Option<TelemetrySample>],
        live: impl Fn(usize) -> bool,
        mut out: impl FnMut(Detection),
    ) {
        let m = self.specs.len();
        for (v, sample) in latest.iter().enumerate() {
            let Some(sample) = sample.filter(|_| live(v)) else {
                continue;
            };
            let p = Vector3::from(sample.position_m);
            let heading = Vector2::new(sample.velocity_mps[0], sample.velocity_mps[1]);
            for (k, spec) in self.specs.iter().enumerate() {
                let Some((solid, velocity)) = spec.at(time_s) else {
                    continue;
                };
                let Some(range_m) = sense(&solid, p, heading, &self.sensing) else {
                    continue;
                };
                let noise = if self.sensing.noise_m > 0.0 {
                    let n = gaussian_pair(self.seed, tick, v as u64, k as u64);
                    Vector2::new(n.0, n.1) * self.sensing.noise_m
                } else {
                    Vector2::zeros()
                };
                let report = ObstacleReport {
                    tick,
                    time_s,
                    center_m: [solid.center_m.x + noise.x, solid.center_m.y + noise.y],
                    velocity_mps: [velocity.x, velocity.y],
                    half_size_m: [solid.half_m.x, solid.half_m.y],
                    base_m: solid.base_m,
                    top_m: solid.top_m,
                    range_m,
                    observer_m: sample.position_m,
                    track: k as u32,
                    shape: match spec.shape {
                        ObstacleShape::Box => SHAPE_BOX,
                        ObstacleShape::Cylinder => SHAPE_CYLINDER,
                    },
                    kind: kind_code(spec.kind),
                    observer: v as u32,
                    blocks_path: 0,
                    reserved: 0,
                };
                let first = !self.detected[v * m + k];
                self.detected[v * m + k] = true;
                out((v as u32, report, first));
            }
        }
    }

    /// Whether a sensor anywhere within `slack_m` of `position_m` could see an obstacle at
    /// `time_s`: the nearest point of every solid there, against the range plus the slack
    /// (the distance to a solid moves no faster than the sensor does).
    pub fn may_sense(&self, time_s: f64, position_m: [f64; 3], slack_m: f64) -> bool {
        let p = Vector3::from(position_m);
        self.specs.iter().any(|spec| {
            spec.at(time_s)
                .is_some_and(|(solid, _)| solid.nearest_point(p).1 <= self.sensing.range_m + slack_m)
        })
    }

    /// Takes a vehicle's report: with sharing on, a new obstacle enters the world's map and
    /// every vehicle whose current reference (in `plans`, from `time_s`) passes within
    /// `clearance_m` of it is to be replanned; a vehicle asking for a replan always gets one.
    pub fn take_report(
        &mut self,
        r: &ObstacleReport,
        plans: &[Option<ReferencePath>],
        live: impl Fn(usize) -> bool,
        time_s: f64,
        clearance_m: f64,
    ) -> ReportOutcome {
        let (v, k, m) = (r.observer as usize, r.track as usize, self.specs.len());
        let mut outcome = ReportOutcome::default();
        if v >= self.vehicles || k >= m {
            return outcome;
        }
        self.reported_by[v][k] = Some(*r);
        if r.blocks_path == 1 && !self.replanned[v * m + k] {
            outcome.replan.push((r.observer, ReplanCause::Asked));
        }
        let fixed = self.specs[k].kind != ObstacleKind::Moving;
        if self.sensing.share && self.mapped[k].is_none() {
            self.mapped[k] = Some(*r);
            outcome.newly_mapped = true;
            if fixed {
                let solid = reported_solid(r);
                for (u, plan) in plans.iter().enumerate() {
                    let Some(plan) = plan else { continue };
                    if u == v || !live(u) || self.replanned[u * m + k] {
                        continue;
                    }
                    if solid.blocks(plan, time_s, plan.end_time_s() - time_s, clearance_m) {
                        outcome
                            .replan
                            .push((u as u32, ReplanCause::Shared { by: r.observer }));
                    }
                }
            }
        }
        outcome
    }

    /// Marks vehicle `v` replanned around `track` (so the same obstacle does not replan it
    /// twice), or forgets every mark of `v` when `track` is `None` (a new mission leg).
    pub fn mark_replanned(&mut self, v: u32, track: Option<u32>) {
        let m = self.specs.len();
        let v = v as usize;
        if v >= self.vehicles {
            return;
        }
        match track {
            Some(k) if (k as usize) < m => self.replanned[v * m + k as usize] = true,
            Some(_) => {}
            None => self.replanned[v * m..(v + 1) * m].fill(false),
        }
    }

    /// The planning map for vehicle `v`: the known buildings plus the fixed obstacles the world
    /// knows of — everything shared, or with sharing off only what `v` reported itself.
    pub fn planning_map(&self, scenario: &Scenario, v: u32) -> Map {
        self.planning_map_with(scenario, v, &[])
    }

    /// [`ObstacleTracker::planning_map`] with `extra` solids added (vehicles parked at their
    /// cells, for a vehicle stuck behind one).
    pub fn planning_map_with(&self, scenario: &Scenario, v: u32, extra: &[BuildingSpec]) -> Map {
        let mut spec = scenario.map.clone();
        spec.buildings.extend_from_slice(extra);
        let own = self.reported_by.get(v as usize);
        for (k, o) in self.specs.iter().enumerate() {
            if o.kind == ObstacleKind::Moving {
                continue;
            }
            let known = self.mapped[k].or_else(|| own.and_then(|r| r[k]));
            if let Some(r) = known {
                spec.buildings
                    .push(reported_solid(&r).to_building(&format!("sensed:{}", o.name)));
            }
        }
        Map::from_spec(&spec)
    }
}

/// Vehicle `id` hovering at `position_m`, as a solid for the global planner: a square of its
/// diameter from the ground up to its top.
pub fn parked_solid(id: u32, position_m: [f64; 3], radius_m: f64) -> BuildingSpec {
    BuildingSpec {
        name: format!("parked:{id}"),
        height_m: position_m[2] + radius_m,
        footprint_m: None,
        center_m: Some([position_m[0], position_m[1]]),
        size_m: Some([2.0 * radius_m, 2.0 * radius_m]),
    }
}

/// Two independent standard normal numbers from (seed, tick, vehicle, track): the sensor
/// noise is a pure function of the run, so a lockstep run stays deterministic.
fn gaussian_pair(seed: u64, tick: u64, vehicle: u64, track: u64) -> (f64, f64) {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let a = mix(seed ^ mix(tick ^ mix(vehicle ^ mix(track))));
    let b = mix(a);
    let u1 = ((a >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
    let u2 = (b >> 11) as f64 / (1u64 << 53) as f64;
    let r = (-2.0 * u1.ln()).sqrt();
    let phi = 2.0 * std::f64::consts::PI * u2;
    (r * phi.cos(), r * phi.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        let text = include_str!("../../tests/scenarios/four_uavs.toml");
        let mut s: Scenario = toml::from_str(text).expect("four_uavs parses");
        s.obstacles = vec![ObstacleSpec {
            name: "crane".into(),
            kind: ObstacleKind::Static,
            shape: ObstacleShape::Cylinder,
            center_m: [0.0, 60.0],
            size_m: None,
            radius_m: Some(2.0),
            base_m: 0.0,
            height_m: 20.0,
            appear_s: 0.0,
            path_m: Vec::new(),
            speed_mps: 0.0,
        }];
        s
    }

    fn sample(id: u32, p: [f64; 3]) -> Option<TelemetrySample> {
        Some(TelemetrySample {
            tick: 1,
            time_s: 0.02,
            position_m: p,
            velocity_mps: [10.0, 0.0, 0.0],
            attitude_rad: [0.0; 3],
            reference_m: p,
            id,
            mode: 0,
            safety: 0,
            reserved: 0,
        })
    }

    #[test]
    fn may_sense_holds_wherever_a_detection_could_happen_within_the_slack() {
        let mut s = scenario();
        let t = ObstacleTracker::new(&s);
        // The crane's surface is 25 m from the first point and 38 m from the second; the
        // sensor reaches 30 m (only_vehicles_within_range_get_a_detection).
        assert!(t.may_sense(0.1, [-27.0, 60.0, 5.0], 0.0));
        assert!(!t.may_sense(0.1, [-40.0, 60.0, 5.0], 0.0));
        assert!(!t.may_sense(0.1, [-40.0, 60.0, 5.0], 7.9));
        assert!(
            t.may_sense(0.1, [-40.0, 60.0, 5.0], 8.1),
            "8 m of flight brings it in range"
        );
        s.obstacles[0].kind = ObstacleKind::Popup;
        s.obstacles[0].appear_s = 10.0;
        let popup = ObstacleTracker::new(&s);
        assert!(
            !popup.may_sense(9.9, [-27.0, 60.0, 5.0], 0.0),
            "nothing before it pops up"
        );
        assert!(popup.may_sense(10.0, [-27.0, 60.0, 5.0], 0.0));
    }

    #[test]
    fn only_vehicles_within_range_get_a_detection() {
        let s = scenario();
        let mut t = ObstacleTracker::new(&s);
        let latest = vec![
            sample(0, [-27.0, 60.0, 5.0]), // 25 m from the crane's surface
            sample(1, [-40.0, 60.0, 5.0]), // 38 m
            sample(2, [0.0, 90.0, 5.0]),   // 28 m
            sample(3, [0.0, 100.0, 5.0]),  // 38 m
        ];
        let mut seen = Vec::new();
        t.detect(
            5,
            0.1,
            &latest,
            |_| true,
            |(v, r, first)| seen.push((v, r.range_m, first)),
        );
        assert_eq!(seen.len(), 2, "{seen:?}");
        assert_eq!((seen[0].0, seen[1].0), (0, 2));
        assert!((seen[0].1 - 25.0).abs() < 1e-9 && seen[0].2);
        let mut again = Vec::new();
        t.detect(
            6,
            0.12,
            &latest,
            |v| v != 0,
            |(v, _, first)| again.push((v, first)),
        );
        assert_eq!(
            again,
            vec![(2, false)],
            "lost vehicles sense nothing; a track is new once"
        );
    }

    #[test]
    fn a_shared_obstacle_replans_the_vehicles_whose_path_it_blocks() {
        let s = scenario();
        let mut t = ObstacleTracker::new(&s);
        let mut report = None;
        t.detect(
            5,
            0.1,
            &[sample(0, [-20.0, 60.0, 5.0])],
            |_| true,
            |(_, r, _)| report = Some(r),
        );
        let r = report.expect("detected");
        let through = ReferencePath {
            start_time_s: 0.0,
            step_s: 1.0,
            positions_m: (0..=10).map(|k| [-50.0 + 10.0 * k as f64, 60.0, 5.0]).collect(),
            velocities_mps: vec![[10.0, 0.0, 0.0]; 11],
        };
        let clear = ReferencePath {
            positions_m: (0..=10).map(|k| [-50.0 + 10.0 * k as f64, 0.0, 5.0]).collect(),
            ..through.clone()
        };
        let plans = vec![Some(through.clone()), Some(through), Some(clear), None];
        let out = t.take_report(&r, &plans, |_| true, 0.1, 2.0);
        assert!(out.newly_mapped);
        assert_eq!(out.replan, vec![(1, ReplanCause::Shared { by: 0 })]);
        let map = t.planning_map(&s, 3);
        assert_eq!(map.buildings.len(), s.map.buildings.len() + 1);
        // Without sharing, nobody else hears of it and only the observer's map holds it.
        let mut quiet = s.clone();
        quiet.sensing.share = false;
        let mut t = ObstacleTracker::new(&quiet);
        let mut asked = r;
        asked.blocks_path = 1;
        let out = t.take_report(&asked, &plans, |_| true, 0.1, 2.0);
        assert_eq!(out.replan, vec![(0, ReplanCause::Asked)]);
        assert_eq!(t.planning_map(&quiet, 1).buildings.len(), s.map.buildings.len());
        assert_eq!(
            t.planning_map(&quiet, 0).buildings.len(),
            s.map.buildings.len() + 1
        );
    }
}
