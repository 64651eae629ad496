//! What the world does with the vehicles' sensing and requests: runs their obstacle sensors,
//! takes shared obstacles into its map, and replans blocked, stuck and reassigned vehicles.

use config::ReferencePath;
use config::wire::ObstacleReport;
use plumbing::transport::TransportError;

use super::sensing::Intake;
use super::{World, WorldError};
use crate::events::EventKind;
use crate::obstacles::{ReplanCause, parked_solid};
use crate::planner::{LegRequest, plan_leg};

impl World<'_> {
    /// Runs every live vehicle's sensor on the ground truth at `time_s` (the start of tick
    /// `tick`) and sends each its detections; a vehicle's first detection of an obstacle is an
    /// event. Returns how many detections it sent.
    pub(super) fn sense(&mut self, tick: u64, time_s: f64) -> Result<usize, WorldError> {
        if self.sensing.tracker.is_empty() {
            return Ok(0);
        }
        let agents = &self.fleet.agents;
        // A buffer kept across ticks: detections are sent every tick, allocations are not.
        let mut found = std::mem::take(&mut self.sensing.detections);
        self.sensing.tracker.detect(
            tick,
            time_s,
            &self.fleet.last_sample,
            |v| !agents[v].lost,
            |d| found.push(d),
        );
        let sent = found.len();
        for (v, report, first) in found.drain(..) {
            if let Some(sensor) = self.ports.sensors.get(v as usize) {
                sensor
                    .send_copy(report)
                    .map_err(|e| TransportError::send("sensor", e))?;
            }
            if first {
                let what = config::obstacles::kind_of(report.kind).map_or("?", kind_name);
                let detail = format!("sensed {} ({what})", self.sensing.tracker.name(report.track));
                self.judge.events.note_distance(
                    time_s,
                    EventKind::Detection,
                    v,
                    Some(report.track),
                    report.range_m,
                    &detail,
                );
            }
        }
        self.sensing.detections = found;
        Ok(sent)
    }

    /// Takes what the vehicles reported this tick: shared obstacles enter the map, every
    /// vehicle blocked by one gets a new global plan around it, and a stuck vehicle one from
    /// where it is.
    pub(super) fn take_obstacle_reports(&mut self, tick: u64, time_s: f64) -> Result<(), WorldError> {
        let s = &self.args.scenario;
        let clearance_m = s.vehicles.radius_m + config::layout::PATH_BLOCK_MARGIN_M;
        let mut reports = std::mem::take(&mut self.sensing.intake);
        self.inbox.pump(&mut self.fleet.agents)?;
        self.inbox
            .obstacle_reports
            .release(tick, |r| r.tick, |r| reports.push(Intake::Obstacle(r)));
        self.inbox
            .replan_requests
            .release(tick, |q| q.tick, |q| reports.push(Intake::Stuck(q)));
        // Agents step in any order; sorting makes the world's reaction deterministic.
        reports.sort_by_key(Intake::order);
        for intake in reports.drain(..) {
            let r = match intake {
                Intake::Stuck(q) => {
                    if self.fleet.is_live(q.vehicle) {
                        self.replan_around(
                            q.vehicle,
                            None,
                            "from where it was stuck",
                            ReplanCause::Asked,
                            time_s,
                        )?;
                    }
                    continue;
                }
                Intake::Obstacle(r) => r,
            };
            if s.sensing.share {
                self.relay(&r)?;
            }
            let (fleet, judge) = (&self.fleet, &self.judge);
            let outcome = self.sensing.tracker.take_report(
                &r,
                self.routes.plans(),
                |v| fleet.is_live(v as u32) && !judge.arrived(v as u32),
                time_s,
                clearance_m,
            );
            let name = self.sensing.tracker.name(r.track).to_string();
            if outcome.newly_mapped {
                self.judge.events.note(
                    time_s,
                    EventKind::Shared,
                    r.observer,
                    Some(r.track),
                    &format!("{name} mapped from vehicle {}'s report", r.observer),
                );
            }
            for (v, cause) in outcome.replan {
                self.replan_around(v, Some(r.track), &format!("around {name}"), cause, time_s)?;
            }
        }
        self.sensing.intake = reports;
        Ok(())
    }

    /// Relays vehicle `r.observer`'s report to every other live vehicle near enough to hear it
    /// (its position at this tick's end within the radio range of the observer, plus a metre:
    /// the vehicle applies the range itself), on its sensor topic, which it reads next tick.
    fn relay(&self, r: &ObstacleReport) -> Result<(), WorldError> {
        let reach_m = self.args.scenario.radio.sensing_range_m + RELAY_MARGIN_M;
        let observer = nalgebra::Vector3::from(r.observer_m);
        for (v, a) in self.fleet.agents.iter().enumerate() {
            let here = self.fleet.latest(v);
            let near =
                here.is_some_and(|x| (nalgebra::Vector3::from(x.position_m) - observer).norm() <= reach_m);
            if v as u32 != r.observer && !a.lost && near {
                self.ports.sensors[v]
                    .send_copy(*r)
                    .map_err(|e| TransportError::send("relayed obstacle report", e))?;
            }
        }
        Ok(())
    }

    /// Plans vehicle `v` anew from where it is to its cell, around the obstacles it may know;
    /// `track` is the obstacle that caused it, `name` says what for the event.
    pub(super) fn replan_around(
        &mut self,
        v: u32,
        track: Option<u32>,
        name: &str,
        cause: ReplanCause,
        time_s: f64,
    ) -> Result<(), WorldError> {
        let s = &self.args.scenario;
        let (Some(sample), Some(cell)) = (
            self.fleet.last_sample.get(v as usize).copied().flatten(),
            self.routes.mission.assignment(v).map(|a| a.cell),
        ) else {
            return Ok(());
        };
        if track.is_some() {
            self.sensing.tracker.mark_replanned(v, track);
        }
        let why = match cause {
            ReplanCause::Asked => "asked by the vehicle".to_string(),
            ReplanCause::Shared { by } => format!("shared by vehicle {by}"),
        };
        let map = self.sensing.tracker.planning_map(s, v);
        let request = LegRequest {
            vehicle: v,
            cell,
            from_m: sample.position_m,
            velocity_mps: sample.velocity_mps,
            start_time_s: time_s,
        };
        // A vehicle stuck behind a team-mate hovering at its cell in a narrow street would be
        // sent down the same street again: its new plan goes around the parked vehicles when
        // there is a way around, and through them (as before) when there is none.
        let around_parked = match (cause, track) {
            (ReplanCause::Asked, None) => {
                let parked = self.parked_vehicles(v);
                (!parked.is_empty())
                    .then(|| {
                        plan_leg(
                            s,
                            &self.sensing.tracker.planning_map_with(s, v, &parked),
                            &request,
                        )
                        .ok()
                    })
                    .flatten()
            }
            _ => None,
        };
        match around_parked.map_or_else(|| plan_leg(s, &map, &request), Ok) {
            Ok(plan) => {
                self.send_plan(v, plan.reference)?;
                self.sensing.tracker.replans += 1;
                self.judge.events.note(
                    time_s,
                    EventKind::Replan,
                    v,
                    track,
                    &format!("new plan to cell {cell} {name} ({why})"),
                );
            }
            Err(e) => self.judge.events.note(
                time_s,
                EventKind::Replan,
                v,
                track,
                &format!("no plan {name} ({why}): {e}"),
            ),
        }
        Ok(())
    }

    /// Every vehicle but `v` that has arrived and still flies, as a solid the global planner
    /// keeps clear of: a square of its diameter from the ground to its top.
    pub(super) fn parked_vehicles(&self, v: u32) -> Vec<config::scenario::BuildingSpec> {
        let r = self.args.scenario.vehicles.radius_m;
        (0..self.fleet.len() as u32)
            .filter(|&u| u != v && self.fleet.is_live(u) && self.judge.arrived(u))
            .filter_map(|u| self.fleet.last_sample[u as usize].map(|sample| (u, sample)))
            .map(|(u, sample)| parked_solid(u, sample.position_m, r))
            .collect()
    }

    /// Sends vehicle `id` a new reference path and keeps it as the vehicle's current one.
    pub(super) fn send_plan(&mut self, id: u32, reference: ReferencePath) -> Result<(), WorldError> {
        self.ports
            .send_orders(id, &reference, |_, plan_version| *plan_version += 1)?;
        self.judge.follow(id, &reference, self.routes.map);
        self.routes.set(id, reference);
        Ok(())
    }
}

/// How much farther than the radio range the world relays a report: the receiving vehicle
/// applies the range itself, so the relay only has to reach a superset.
const RELAY_MARGIN_M: f64 = 1.0;

fn kind_name(kind: config::scenario::ObstacleKind) -> &'static str {
    match kind {
        config::scenario::ObstacleKind::Static => "static",
        config::scenario::ObstacleKind::Popup => "pop-up threat",
        config::scenario::ObstacleKind::Moving => "moving",
    }
}
