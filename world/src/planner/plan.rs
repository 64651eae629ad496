//! The planner proper: routing between two points and the assembly of team commons and
//! vehicle legs into timed reference paths.

use config::scenario::TeamSpec;
use config::{Map, Scenario};
use nalgebra::Vector3;

use super::error::PlanError;
use super::lattice::{BandRegion, FreeSpaceLattice};
use super::output::{LegRequest, MissionPlan, TeamPlan, VehiclePlan};
use super::search::{SearchFailure, lattice_path, open_nodes_near};
use super::settings::PlannerSettings;
use super::shortcut::{PathCheck, round_corners, shortcut};
use super::timing::{SpeedLimits, TimedCurve};

/// Search radius of the clearance figures reported per vehicle (m).
const REPORT_SEARCH_M: f64 = 30.0;

/// A route between two points: its corner points and its search effort.
struct Route {
    waypoints: Vec<Vector3<f64>>,
    expanded: usize,
}

/// Why a route failed, before it is named after a vehicle or a team.
enum RouteFailure {
    NoNodeNear(&'static str),
    Exhausted(usize),
    Budget(usize),
}

impl RouteFailure {
    fn reason(&self) -> String {
        match self {
            RouteFailure::NoNodeNear(end) => format!("no free node in the band near the {end}"),
            RouteFailure::Exhausted(n) => {
                format!("it is walled in: the search expanded all {n} free nodes connected to it in the band")
            }
            RouteFailure::Budget(n) => format!("the search expanded its budget of {n} nodes"),
        }
    }
}

/// A planner for one scenario: holds the free-space lattice so searches share its cache.
pub struct Planner<'a> {
    scenario: &'a Scenario,
    map: &'a Map,
    settings: PlannerSettings,
    lattice: FreeSpaceLattice,
    expanded: usize,
}

impl<'a> Planner<'a> {
    /// A planner over `map` for the vehicles and teams of `scenario`.
    pub fn new(scenario: &'a Scenario, map: &'a Map, settings: PlannerSettings) -> Planner<'a> {
        let node_clearance = scenario.vehicles.radius_m + settings.margin_m + settings.lattice_allowance_m;
        Planner {
            scenario,
            map,
            settings,
            lattice: FreeSpaceLattice::new(
                map,
                settings.resolution_m,
                node_clearance,
                settings.open_clearance_m,
            ),
            expanded: 0,
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &PlannerSettings {
        &self.settings
    }

    /// Clearance the planned paths keep from every building (m): radius + margin.
    pub fn required_clearance_m(&self) -> f64 {
        self.scenario.vehicles.radius_m + self.settings.margin_m
    }

    /// Altitudes team `team` may use: its band inside the town, anything clear outside.
    pub fn band_of(&self, team: &TeamSpec) -> BandRegion {
        let (lo, hi) = self.scenario.cells.extent_m();
        let m = self.settings.town_margin_m;
        let clear = self.required_clearance_m();
        BandRegion {
            town_min_m: [lo[0] - m, lo[1] - m],
            town_max_m: [hi[0] + m, hi[1] + m],
            altitude_min_m: team.altitude_min_m,
            altitude_max_m: team.altitude_max_m,
            floor_m: clear,
            ceiling_m: self.map.max_m[2] - clear,
        }
    }

    fn limits(&self) -> SpeedLimits {
        let v = &self.scenario.vehicles;
        SpeedLimits {
            cruise_mps: v.cruise_speed_mps.min(v.max_speed_mps),
            narrow_mps: self.settings.narrow_speed_mps,
            narrow_clearance_m: self.settings.narrow_clearance_m,
            open_clearance_m: self.settings.open_clearance_m,
            climb_mps: v.max_climb_mps,
            accel_mps2: v.max_accel_mps2 * self.settings.accel_fraction,
        }
    }

    /// Plans every team's common reference and every member's leg.
    pub fn plan_scenario(&mut self) -> Result<MissionPlan, PlanError> {
        let s = self.scenario;
        let limits = self.limits();
        let mut teams = Vec::with_capacity(s.teams.len());
        let mut vehicles: Vec<Option<VehiclePlan>> = vec![None; s.vehicles.count as usize];
        for (t, team) in s.teams.iter().enumerate() {
            let band = self.band_of(team);
            let (mut common, common_waypoints) = self.common_curve(team, &band, &limits)?;
            let split = Vector3::from(team.split_m);
            let lead_out = self.split_lead_out(&band, &common_waypoints);
            let mut legs = Vec::with_capacity(team.members.len());
            for (&id, &cell) in team.members.iter().zip(&team.cells) {
                let goal = self.goal_of(id, team, cell)?;
                let mut route = self
                    .route(&band, lead_out.unwrap_or(split), Vector3::from(goal))
                    .map_err(|f| self.vehicle_error(id, cell, goal, f))?;
                if lead_out.is_some() {
                    route.waypoints.insert(0, split);
                }
                let curve = round_corners(&route.waypoints, &self.check(&band), self.settings.max_blend_m);
                let timed = TimedCurve::with_limits(&curve, self.map, &limits);
                tracing::debug!(
                    vehicle = id,
                    cell,
                    expanded = route.expanded,
                    corners = route.waypoints.len(),
                    "planned leg"
                );
                legs.push((id, cell, goal, route, timed));
            }
            // One split speed for the whole team, so the common part is the same for all and
            // every leg continues it without a jump in velocity.
            let common_end = common.limit_mps.last().copied().unwrap_or(0.0);
            let split_speed = legs
                .iter()
                .map(|l| l.4.max_start_speed_mps(limits.accel_mps2, 0.0))
                .fold(common_end, f64::min);
            let start_speed = s.vehicles.formation.speed_mps;
            common.profile(limits.accel_mps2, start_speed, split_speed, 0.0);
            let split_time = common.end_time_s();
            for (id, cell, goal, route, mut timed) in legs {
                timed.profile(limits.accel_mps2, split_speed, 0.0, split_time);
                let mut whole = common.clone();
                whole.append(&timed);
                vehicles[id as usize] =
                    Some(self.vehicle_plan(id, t, cell, goal, &route, &whole, split_time));
            }
            teams.push(TeamPlan {
                team: t,
                name: team.name.clone(),
                common: common.sample(self.settings.step_s),
                waypoints_m: common_waypoints.iter().map(|&p| p.into()).collect(),
                split_time_s: split_time,
                split_speed_mps: split_speed,
            });
        }
        let vehicles = vehicles
            .into_iter()
            .enumerate()
            .map(|(id, v)| {
                v.ok_or_else(|| PlanError::BadRequest {
                    vehicle: id as u32,
                    reason: "the vehicle is in no team".into(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(MissionPlan {
            teams,
            vehicles,
            expanded_nodes: self.expanded,
            tested_nodes: self.lattice.tested_nodes(),
        })
    }

    /// Plans a leg from an arbitrary state to a designated cell of the vehicle's team.
    pub fn plan_leg(&mut self, request: &LegRequest) -> Result<VehiclePlan, PlanError> {
        let s = self.scenario;
        let id = request.vehicle;
        let Some((t, _)) = s.team_of(id) else {
            return Err(PlanError::BadRequest {
                vehicle: id,
                reason: "the vehicle is in no team".into(),
            });
        };
        let team = &s.teams[t];
        let goal = self.goal_of(id, team, request.cell)?;
        let band = self.band_of(team);
        let limits = self.limits();
        let route = self
            .route(&band, Vector3::from(request.from_m), Vector3::from(goal))
            .map_err(|f| self.vehicle_error(id, request.cell, goal, f))?;
        let curve = round_corners(&route.waypoints, &self.check(&band), self.settings.max_blend_m);
        let mut timed = TimedCurve::with_limits(&curve, self.map, &limits);
        let v = Vector3::from(request.velocity_mps);
        let start_speed = match (curve.first(), curve.get(1)) {
            (Some(a), Some(b)) if (b - a).norm() > 1e-9 => v.dot(&((b - a) / (b - a).norm())).max(0.0),
            _ => 0.0,
        };
        timed.profile(limits.accel_mps2, start_speed, 0.0, request.start_time_s);
        Ok(self.vehicle_plan(id, t, request.cell, goal, &route, &timed, request.start_time_s))
    }

    fn goal_of(&self, id: u32, team: &TeamSpec, cell: u32) -> Result<[f64; 3], PlanError> {
        self.scenario
            .designated_point(team, cell)
            .ok_or_else(|| PlanError::BadRequest {
                vehicle: id,
                reason: format!("cell {cell} does not exist"),
            })
    }

    fn vehicle_error(&self, vehicle: u32, cell: u32, goal_m: [f64; 3], f: RouteFailure) -> PlanError {
        match f {
            RouteFailure::Budget(budget_nodes) => PlanError::BudgetExhausted {
                vehicle,
                cell,
                budget_nodes,
            },
            other => PlanError::Unreachable {
                vehicle,
                cell,
                goal_m,
                expanded_nodes: match other {
                    RouteFailure::Exhausted(n) => n,
                    _ => 0,
                },
                reason: other.reason(),
            },
        }
    }

    fn check<'b>(&'b self, band: &'b BandRegion) -> PathCheck<'b> {
        PathCheck {
            map: self.map,
            band,
            clearance_m: self.required_clearance_m() + self.settings.sample_allowance_m,
        }
    }

    /// The team's common curve (not yet timed) and its corner points.
    fn common_curve(
        &mut self,
        team: &TeamSpec,
        band: &BandRegion,
        limits: &SpeedLimits,
    ) -> Result<(TimedCurve, Vec<Vector3<f64>>), PlanError> {
        let s = self.scenario;
        let n = team.members.len().max(1) as f64;
        let centroid = team
            .members
            .iter()
            .map(|&id| Vector3::from(s.start_state(id).position_m))
            .sum::<Vector3<f64>>()
            / n;
        let f = &s.vehicles.formation;
        let heading = f.heading_deg.to_radians();
        let lead = Vector3::new(heading.cos(), heading.sin(), 0.0) * (f.speed_mps * self.settings.lead_in_s);
        let split = Vector3::from(team.split_m);
        let check = self.check(band);
        let lead_end = centroid + lead;
        let from = if lead.norm() > 0.0 && check.segment_ok(centroid, lead_end) {
            lead_end
        } else {
            centroid
        };
        let route = self
            .route(band, from, split)
            .map_err(|e| PlanError::SplitUnreachable {
                team: team.name.clone(),
                split_m: team.split_m,
                reason: e.reason(),
            })?;
        let mut waypoints = vec![centroid];
        waypoints.extend(
            route
                .waypoints
                .iter()
                .copied()
                .filter(|p| (p - centroid).norm() > 1e-9),
        );
        // Finish level along the last heading, so each leg can start on the same line.
        if let Some(run_in) = self.split_run(band, &waypoints, -1.0) {
            let last = waypoints.len() - 1;
            waypoints.insert(last, run_in);
        }
        let curve = round_corners(&waypoints, &self.check(band), self.settings.max_blend_m);
        Ok((TimedCurve::with_limits(&curve, self.map, limits), waypoints))
    }

    /// The point `split_run_m` before (`sign` −1) or after (+1) the split on the common's last
    /// horizontal heading, at the split's altitude, when the straight piece to it is clear.
    fn split_run(&self, band: &BandRegion, waypoints: &[Vector3<f64>], sign: f64) -> Option<Vector3<f64>> {
        let n = waypoints.len();
        if n < 2 {
            return None;
        }
        let (q, split) = (waypoints[n - 2], waypoints[n - 1]);
        let mut heading = split - q;
        heading.z = 0.0;
        let length = heading.norm();
        let run = self.settings.split_run_m.min(length / 2.0);
        if run < 1e-3 {
            return None;
        }
        let point = split + heading / length * (sign * run);
        let check = self.check(band);
        // Before the split the run replaces the last piece's end: q → run-in must be clear too.
        let joins = sign > 0.0 || check.segment_ok(q, point);
        (joins && check.segment_ok(split, point)).then_some(point)
    }

    /// Where each leg of a team starts its own route: straight on from the split.
    fn split_lead_out(&self, band: &BandRegion, common_waypoints: &[Vector3<f64>]) -> Option<Vector3<f64>> {
        self.split_run(band, common_waypoints, 1.0)
    }

    /// Corner points of a clear path from `from` to `to` in the band.
    fn route(
        &mut self,
        band: &BandRegion,
        from: Vector3<f64>,
        to: Vector3<f64>,
    ) -> Result<Route, RouteFailure> {
        let check = PathCheck {
            map: self.map,
            band,
            clearance_m: self.required_clearance_m() + self.settings.sample_allowance_m,
        };
        if check.segment_ok(from, to) {
            return Ok(Route {
                waypoints: vec![from, to],
                expanded: 0,
            });
        }
        let start = self.snap(band, from).ok_or(RouteFailure::NoNodeNear("start"))?;
        let goal = self.snap(band, to).ok_or(RouteFailure::NoNodeNear("goal"))?;
        // From the goal: a walled-in goal is found out after its own small pocket.
        let limits = self.limits();
        let (nodes, expanded) = lattice_path(
            &mut self.lattice,
            self.map,
            band,
            (goal, start),
            &limits,
            self.settings.node_budget,
        )
        .map_err(|f| match f {
            SearchFailure::Exhausted { expanded } => RouteFailure::Exhausted(expanded),
            SearchFailure::Budget { expanded } => RouteFailure::Budget(expanded),
        })?;
        self.expanded += expanded;
        let mut points = vec![from];
        for &n in nodes.iter().rev() {
            let p = self.lattice.position(n);
            if points.last().is_none_or(|q| (q - p).norm() > 1e-9) {
                points.push(p);
            }
        }
        if points.last().is_none_or(|q| (q - to).norm() > 1e-9) {
            points.push(to);
        }
        let check = PathCheck {
            map: self.map,
            band,
            clearance_m: self.required_clearance_m() + self.settings.sample_allowance_m,
        };
        Ok(Route {
            waypoints: shortcut(&points, &check, &limits),
            expanded,
        })
    }

    /// The nearest open lattice node joined to `p` by a clear straight connector.
    ///
    /// The connector keeps radius + margin, or as much as `p` itself has if less (never
    /// under the radius): a reallocated vehicle may have been pushed close to a wall.
    fn snap(&mut self, band: &BandRegion, p: Vector3<f64>) -> Option<super::lattice::Node> {
        let radius = self.scenario.vehicles.radius_m;
        let wanted = self.required_clearance_m() + self.settings.sample_allowance_m;
        let own = self.map.clearance(p, wanted).map_or(wanted, |s| s.distance_m);
        let connector_clearance = wanted.min(own - 1e-6).max(radius);
        let reach = self.settings.snap_reach_nodes;
        let candidates = open_nodes_near(&mut self.lattice, self.map, band, p, reach);
        let check = PathCheck {
            map: self.map,
            band,
            clearance_m: wanted,
        };
        candidates
            .into_iter()
            .find(|&n| check.connector_ok(p, self.lattice.position(n), connector_clearance))
    }

    #[allow(clippy::too_many_arguments)]
    fn vehicle_plan(
        &self,
        id: u32,
        team: usize,
        cell: u32,
        goal: [f64; 3],
        route: &Route,
        whole: &TimedCurve,
        leg_start_s: f64,
    ) -> VehiclePlan {
        let reference = whole.sample(self.settings.step_s);
        let min_clearance = whole
            .points_m
            .iter()
            .filter_map(|&p| self.map.clearance(p, REPORT_SEARCH_M))
            .map(|c| c.distance_m)
            .fold(f64::INFINITY, f64::min);
        VehiclePlan {
            id,
            team,
            cell,
            target_m: goal,
            leg_start_s,
            length_m: whole.length_m(),
            duration_s: reference.end_time_s() - reference.start_time_s,
            min_clearance_m: min_clearance,
            expanded_nodes: route.expanded,
            leg_waypoints_m: route.waypoints.iter().map(|&p| p.into()).collect(),
            reference,
        }
    }
}
