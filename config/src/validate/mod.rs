//! Semantic checks of a parsed scenario: every number in range, every reference resolvable,
//! every place reachable. The first failure is reported with the field's dotted path.

//!
//! Files: this one holds the scalar checks (timing, radio, replanner, safety, sensing, cells);
//! [`geometry`] the map, its buildings and the obstacles; [`fleet`] the vehicles, their starts
//! and the teams.

mod fleet;
mod geometry;

use crate::map::Map;
use crate::scenario::Scenario;
use fleet::{check_start_positions, check_teams, check_vehicles};
use geometry::{check_map, check_obstacles};

/// A semantic error before the file name is attached.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Dotted path of the offending field.
    pub field: String,
    /// What is wrong.
    pub reason: String,
}

/// A check's outcome: the first failing field and why.
pub(crate) type Check = Result<(), FieldError>;

pub(crate) fn fail(field: impl Into<String>, reason: impl Into<String>) -> Check {
    Err(FieldError {
        field: field.into(),
        reason: reason.into(),
    })
}

pub(crate) fn positive(field: &str, value: f64) -> Check {
    if !value.is_finite() {
        return fail(field, format!("must be a finite number, got {value}"));
    }
    if value <= 0.0 {
        return fail(field, format!("must be greater than zero, got {value}"));
    }
    Ok(())
}

pub(crate) fn non_negative(field: &str, value: f64) -> Check {
    if !value.is_finite() || value < 0.0 {
        return fail(field, format!("must be a finite number ≥ 0, got {value}"));
    }
    Ok(())
}

pub(crate) fn finite(field: &str, values: &[f64]) -> Check {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => fail(field, format!("must be finite numbers, got {v}")),
        None => Ok(()),
    }
}

pub(crate) fn all_positive(field: &str, values: &[f64]) -> Check {
    for (k, &v) in values.iter().enumerate() {
        positive(&format!("{field}[{k}]"), v)?;
    }
    Ok(())
}

pub(crate) fn nonzero_ms(field: &str, value: u32) -> Check {
    if value == 0 {
        fail(field, "must be greater than zero")
    } else {
        Ok(())
    }
}

/// Checks `s`; `Ok` means every process may rely on it without further checks.
pub fn check(s: &Scenario) -> Check {
    if s.name.trim().is_empty() {
        return fail("name", "must not be empty");
    }
    check_map(s)?;
    check_cells(s)?;
    check_vehicles(s)?;
    check_timing(s)?;
    check_replanner(s)?;
    check_sensing(s)?;
    check_safety(s)?;
    check_obstacles(s)?;
    let map = Map::from_spec(&s.map);
    check_start_positions(s, &map)?;
    check_teams(s, &map)
}

fn check_sensing(s: &Scenario) -> Check {
    let k = &s.sensing;
    positive("sensing.range_m", k.range_m)?;
    positive("sensing.field_of_regard_deg", k.field_of_regard_deg)?;
    if k.field_of_regard_deg > 360.0 {
        return fail(
            "sensing.field_of_regard_deg",
            format!("must be at most 360, got {}", k.field_of_regard_deg),
        );
    }
    non_negative("sensing.noise_m", k.noise_m)
}

/// The largest map side (m): the map's spatial index and the planner's lattice grow with it.
pub const MAX_MAP_SIDE_M: f64 = 10_000.0;

/// The largest map height (m).
pub const MAX_MAP_HEIGHT_M: f64 = 1_000.0;

/// The largest map volume (m³): the global planner keeps one byte per cubic metre of its 1 m
/// lattice, and builds a lattice for every replan.
pub const MAX_MAP_VOLUME_M3: f64 = 5.0e8;

/// The most cells a grid may have along one side.
pub const MAX_CELLS_PER_SIDE: u32 = 1_000;

/// The most vehicles a scenario may have (one process each; the referee judges every pair).
pub const MAX_VEHICLES: u32 = 1_024;

fn check_cells(s: &Scenario) -> Check {
    let c = &s.cells;
    finite("cells.origin_m", &c.origin_m)?;
    positive("cells.size_m", c.size_m)?;
    if c.columns == 0 {
        return fail("cells.columns", "must be at least 1");
    }
    if c.rows == 0 {
        return fail("cells.rows", "must be at least 1");
    }
    for (field, n) in [("cells.columns", c.columns), ("cells.rows", c.rows)] {
        if n > MAX_CELLS_PER_SIDE {
            return fail(field, format!("at most {MAX_CELLS_PER_SIDE}, got {n}"));
        }
    }
    let (lo, hi) = c.extent_m();
    if lo[0] < s.map.min_m[0] || lo[1] < s.map.min_m[1] || hi[0] > s.map.max_m[0] || hi[1] > s.map.max_m[1] {
        return fail(
            "cells",
            format!("the grid [{:?} .. {:?}] reaches outside the map bounds", lo, hi),
        );
    }
    Ok(())
}

fn check_safety(s: &Scenario) -> Check {
    let f = &s.safety;
    non_negative("safety.margin_m", f.margin_m)?;
    non_negative("safety.lag_s", f.lag_s)?;
    positive("safety.rate_ps", f.rate_ps)?;
    positive("safety.braking_share", f.braking_share)?;
    if f.braking_share > 1.0 {
        return fail(
            "safety.braking_share",
            format!(
                "{} is more than the controller can deliver (at most 1)",
                f.braking_share
            ),
        );
    }
    Ok(())
}

fn check_timing(s: &Scenario) -> Check {
    nonzero_ms("clock.tick_ms", s.clock.tick_ms)?;
    let tick = s.clock.tick_ms;
    nonzero_ms("radio.broadcast_period_ms", s.radio.broadcast_period_ms)?;
    if !s.radio.broadcast_period_ms.is_multiple_of(tick) {
        return fail(
            "radio.broadcast_period_ms",
            format!(
                "{} ms is not a multiple of clock.tick_ms ({tick} ms)",
                s.radio.broadcast_period_ms
            ),
        );
    }
    if !s.radio.latency_ms.is_multiple_of(tick) {
        return fail(
            "radio.latency_ms",
            format!(
                "{} ms is not a multiple of clock.tick_ms ({tick} ms)",
                s.radio.latency_ms
            ),
        );
    }
    positive("radio.sensing_range_m", s.radio.sensing_range_m)?;
    if !s.radio.jitter_ms.is_multiple_of(tick) {
        return fail(
            "radio.jitter_ms",
            format!(
                "{} ms is not a multiple of clock.tick_ms ({tick} ms)",
                s.radio.jitter_ms
            ),
        );
    }
    check_cell_capacity(s)?;
    let burst = s.radio.burst_length;
    if !burst.is_finite() || burst < 0.0 {
        return fail(
            "radio.burst_length",
            format!("must be a finite number ≥ 0, got {burst}"),
        );
    }
    if burst > 1.0 && !(s.radio.loss_probability > 0.0 && s.radio.loss_probability < 1.0) {
        return fail(
            "radio.burst_length",
            "burst losses need radio.loss_probability strictly between 0 and 1",
        );
    }
    // A Gilbert channel with bursts of mean length L reaches a loss rate of at most L/(L+1).
    if burst > 1.0 && s.radio.loss_probability > burst / (burst + 1.0) {
        return fail(
            "radio.loss_probability",
            format!(
                "{} cannot be reached with bursts of mean length {burst} (at most {:.3})",
                s.radio.loss_probability,
                burst / (burst + 1.0)
            ),
        );
    }
    let loss = s.radio.loss_probability;
    if !(0.0..=1.0).contains(&loss) {
        return fail(
            "radio.loss_probability",
            format!("must lie in [0, 1], got {loss}"),
        );
    }
    positive("mission.arrival_radius_m", s.mission.arrival_radius_m)?;
    positive("mission.time_limit_s", s.mission.time_limit_s)?;
    nonzero_ms("replanner.period_ms", s.replanner.period_ms)?;
    if !s.replanner.period_ms.is_multiple_of(tick) {
        return fail(
            "replanner.period_ms",
            format!(
                "{} ms is not a multiple of clock.tick_ms ({tick} ms)",
                s.replanner.period_ms
            ),
        );
    }
    Ok(())
}

fn check_replanner(s: &Scenario) -> Check {
    let r = &s.replanner;
    positive("replanner.dt_s", r.dt_s)?;
    if r.horizon == 0 {
        return fail("replanner.horizon", "must be at least 1 step");
    }
    all_positive("replanner.q_position", &r.q_position)?;
    all_positive("replanner.q_velocity", &r.q_velocity)?;
    all_positive("replanner.r_accel", &r.r_accel)?;
    positive("replanner.s_weight", r.s_weight)?;
    positive("replanner.terminal_weight", r.terminal_weight)?;
    all_positive("replanner.vehicle_g", &r.vehicle_g)?;
    positive("replanner.vehicle_epsilon", r.vehicle_epsilon)?;
    all_positive("replanner.wall_g", &r.wall_g)?;
    positive("replanner.wall_epsilon", r.wall_epsilon)?;
    positive("replanner.wall_influence_m", r.wall_influence_m)?;
    non_negative("replanner.contact_weight", r.contact_weight)?;
    non_negative("replanner.pass_right_bias_m", r.pass_right_bias_m)?;
    non_negative("replanner.pass_right_sight_mps", r.pass_right_sight_mps)?;
    // Finite: the brief travels as JSON, which has no infinity (1e6 m or more is the paper's
    // quadratic, see `QUADRATIC_TRACKING_BEYOND_M`).
    if !r.tracking_linear_beyond_m.is_finite() || r.tracking_linear_beyond_m <= 0.0 {
        return fail(
            "replanner.tracking_linear_beyond_m",
            format!(
                "must be a finite number greater than zero (1e6 or more for the paper's quadratic), got {}",
                r.tracking_linear_beyond_m
            ),
        );
    }
    if let Some(catch_up) = r.catch_up_mps {
        non_negative("replanner.catch_up_mps", catch_up)?;
    }
    non_negative("replanner.contact_margin_m", r.contact_margin_m)?;
    if r.contact_margin_m > r.wall_influence_m {
        return fail(
            "replanner.contact_margin_m",
            format!(
                "{} m exceeds wall_influence_m ({} m): the contact penalty is the last metre of defence, not the wall term",
                r.contact_margin_m, r.wall_influence_m
            ),
        );
    }
    positive("replanner.sigma_min_m", r.sigma_min_m)?;
    let diameter = 2.0 * s.vehicles.radius_m;
    if r.sigma_min_m <= diameter {
        return fail(
            "replanner.sigma_min_m",
            format!(
                "{} m does not exceed the collision distance (2 × radius = {diameter} m)",
                r.sigma_min_m
            ),
        );
    }
    if r.max_iterations == 0 {
        return fail("replanner.max_iterations", "must be at least 1");
    }
    positive("replanner.time_budget_ms", r.time_budget_ms)
}

/// `radio.cell_capacity`, when given: 1 to the largest swarm.
fn check_cell_capacity(s: &Scenario) -> Check {
    match s.radio.cell_capacity {
        Some(c) if !(1..=MAX_VEHICLES).contains(&c) => fail(
            "radio.cell_capacity",
            format!("must be 1 to {MAX_VEHICLES} vehicles, got {c}"),
        ),
        _ => Ok(()),
    }
}
