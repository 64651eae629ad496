//! The keys of a run's `summary.json`, flattened (`messages_sent` for `messages.sent`), in the
//! order of a run's report: the world writes them and the launcher's sweep reads them, so the
//! list lives here once.

/// The object a run across hosts adds to `summary.json` (the launcher writes it after the
/// world's summary): `hosts`, `answered_at_end`, `world_side` and `per_host[]`, the link
/// counts of `hosts::control::LinkCounts`. Not flattened into a sweep's columns.
pub const HOSTS_KEY: &str = "hosts";

/// What the command the safety filter changed would have broken, in the order of
/// [`crate::wire::StepReport::safety_causes`] and as the keys of `summary.json`'s
/// `safety_causes`: a building's or a sensed obstacle's barrier, the ground's, a neighbour's.
pub const SAFETY_CAUSES: [&str; SAFETY_CAUSE_KINDS] = ["surfaces", "ground", "neighbours"];

/// How many kinds of barrier an intervention can be for.
pub const SAFETY_CAUSE_KINDS: usize = 3;

/// [`SAFETY_CAUSES`] index of a building's or a sensed obstacle's barrier.
pub const SAFETY_SURFACES: usize = 0;

/// [`SAFETY_CAUSES`] index of the ground's barrier.
pub const SAFETY_GROUND: usize = 1;

/// [`SAFETY_CAUSES`] index of a neighbour's barrier.
pub const SAFETY_NEIGHBOURS: usize = 2;

/// Every key of `summary.json`, flattened with `_`, in report order.
pub const SUMMARY_KEYS: [&str; 68] = [
    "scenario",
    "seed",
    "clock",
    "broadcast_ms",
    "sensing_m",
    "agents",
    "arrived",
    "lost",
    "cells_covered",
    "vehicle_collisions",
    "building_collisions",
    "ground_collisions",
    "min_altitude_m",
    "conflicts",
    "min_separation_m",
    "min_building_clearance_m",
    "obstacle_collisions",
    "min_threat_clearance_m",
    "replans",
    "mob_corridor_mouths",
    "mob_entries",
    "mob_inversions",
    "mob_pushed_away",
    "mob_time_lost_s",
    "mob_stop_and_go",
    "mission_time_s",
    "tracking_error_mean_m",
    "tracking_error_max_m",
    "mpc_solve_ms_p50",
    "mpc_solve_ms_p99",
    "mpc_solve_ms_max",
    "mpc_solve_cpu_ms_p50",
    "mpc_solve_cpu_ms_p99",
    "mpc_solve_cpu_ms_max",
    "mpc_iterations_p50",
    "mpc_iterations_p99",
    "mpc_iterations_max",
    "mpc_iterations_mean",
    "mpc_solves_converged",
    "mpc_solves_iteration_cap",
    "mpc_solves_time_budget",
    "mpc_solves_stalled",
    "safety_interventions",
    "control_steps",
    "safety_interventions_per_1000_steps",
    "safety_causes_surfaces",
    "safety_causes_ground",
    "safety_causes_neighbours",
    "messages_sent",
    "messages_received",
    "messages_out_of_range",
    "messages_lost",
    "messages_rejected_total",
    "messages_rejected_not_finite",
    "messages_rejected_bad_id",
    "messages_rejected_outside_map",
    "messages_rejected_too_fast",
    "messages_rejected_wrong_service",
    "messages_rejected_replayed",
    "messages_rejected_bad_time",
    "deadline_misses",
    "loop_late_ms_p99",
    "loop_late_ms_max",
    "sim_s",
    "clock_windows",
    "join_s",
    "wall_s",
    "interrupted",
];

/// The keys measured on a clock (the wall's, or a thread's CPU time): the only ones that
/// differ between two lockstep runs of the same scenario and seed.
pub const WALL_TIME_KEYS: [&str; 8] = [
    "mpc_solve_ms_p50",
    "mpc_solve_ms_p99",
    "mpc_solve_ms_max",
    "mpc_solve_cpu_ms_p50",
    "mpc_solve_cpu_ms_p99",
    "mpc_solve_cpu_ms_max",
    "join_s",
    "wall_s",
];
