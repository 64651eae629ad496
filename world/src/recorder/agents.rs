//! `agents.csv`: one row per vehicle with its team, cell, arrival, counters and closest
//! approaches, written once at the end of a run (to a temporary file, then renamed).

use std::fmt::Write as _;
use std::path::Path;

use config::wire::StepReport;

use super::RecorderError;

/// Header of `agents.csv`.
pub const AGENTS_HEADER: &str = "id,team,cell,arrival_s,lost,messages_sent,messages_received,messages_out_of_range,messages_lost,messages_rejected,deadline_misses,loop_late_p99_ms,loop_late_max_ms,min_separation_m,min_building_clearance_m,mpc_converged,mpc_iteration_cap,mpc_time_budget,mpc_stalled,safety_interventions,control_steps,safety_per_1000_steps,safety_surfaces,safety_ground,safety_neighbours,mob_entries,mob_overtook,mob_pushed_away,mob_time_lost_s,mob_stop_and_go";

/// One vehicle's row of `agents.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentRow<'a> {
    /// Vehicle id.
    pub id: u32,
    /// Its team's name (empty when in none).
    pub team: &'a str,
    /// The cell it holds at the end (after reallocations), or the one it held when lost.
    pub cell: u32,
    /// When it arrived (s).
    pub arrival_s: Option<f64>,
    /// Whether it was lost.
    pub lost: bool,
    /// Its last step report (its counters), if it ever reported.
    pub report: Option<StepReport>,
    /// Control steps it flew (telemetry samples recorded).
    pub control_steps: u64,
    /// Its smallest distance to another vehicle (m).
    pub min_separation_m: Option<f64>,
    /// Its smallest clearance to a building (m).
    pub min_building_clearance_m: Option<f64>,
    /// Its mob figures at corridor mouths.
    pub mob: crate::mob::VehicleMob,
}

/// An empty cell where nothing was measured.
fn cell_of(v: Option<f64>, decimals: usize) -> String {
    v.map_or(String::new(), |x| format!("{x:.decimals$}"))
}

/// `count` per 1 000 of `steps`; `None` without steps.
pub fn per_thousand(count: u64, steps: u64) -> Option<f64> {
    (steps > 0).then(|| 1000.0 * count as f64 / steps as f64)
}

/// The text of `agents.csv` for `rows`.
pub fn agent_table(rows: &[AgentRow]) -> String {
    let mut text = format!("{AGENTS_HEADER}\n");
    for row in rows {
        let r = row.report.unwrap_or(StepReport {
            id: row.id,
            ..StepReport::default()
        });
        // Writing to a String cannot fail.
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{},{},{},{},{},{:.2},{:.2},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.2},{}",
            row.id,
            row.team,
            row.cell,
            cell_of(row.arrival_s, 2),
            row.lost,
            r.messages_sent,
            r.messages_received,
            r.messages_out_of_range,
            r.messages_lost,
            r.messages_rejected.iter().sum::<u32>(),
            r.deadline_misses,
            f64::from(r.loop_late_p99_us) / 1e3,
            f64::from(r.loop_late_max_us) / 1e3,
            cell_of(row.min_separation_m, 3),
            cell_of(row.min_building_clearance_m, 3),
            r.solve_exits[0],
            r.solve_exits[1],
            r.solve_exits[2],
            r.solve_exits[3],
            r.safety_interventions,
            row.control_steps,
            cell_of(
                per_thousand(u64::from(r.safety_interventions), row.control_steps),
                2
            ),
            r.safety_causes[config::summary::SAFETY_SURFACES],
            r.safety_causes[config::summary::SAFETY_GROUND],
            r.safety_causes[config::summary::SAFETY_NEIGHBOURS],
            row.mob.entries,
            row.mob.overtook,
            row.mob.pushed_away,
            row.mob.time_lost_s,
            row.mob.stop_and_go
        );
    }
    text
}

/// Writes `agents.csv` for `rows` into `dir`.
pub fn write_agent_table(dir: &Path, rows: &[AgentRow]) -> Result<(), RecorderError> {
    let path = dir.join("agents.csv");
    plumbing::files::write_atomic(&path, agent_table(rows))
        .map_err(|source| RecorderError::Io { path, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vehicle_that_never_reported_gets_zero_counters_and_empty_measurements() {
        let rows = [AgentRow {
            id: 4,
            team: "B",
            cell: 17,
            arrival_s: None,
            lost: true,
            report: None,
            control_steps: 0,
            min_separation_m: Some(4.12345),
            min_building_clearance_m: None,
            mob: Default::default(),
        }];
        let text = agent_table(&rows);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(AGENTS_HEADER));
        assert_eq!(
            lines.next(),
            Some("4,B,17,,true,0,0,0,0,0,0,0.00,0.00,4.123,,0,0,0,0,0,0,,0,0,0,0,0,0,0.00,0")
        );
        assert_eq!(lines.next(), None);
        assert_eq!(AGENTS_HEADER.split(',').count(), 30);
    }
}
