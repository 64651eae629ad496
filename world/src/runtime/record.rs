//! Recording each tick, and the end of a run: summary statistics, `summary.json`, `agents.csv`
//! and the end of `flight.mcap`.

use std::time::Instant;

use config::Scenario;
use config::wire::TelemetrySample;
use config::world_lines::Progress;

use super::fleet::AgentStatus;
use super::{World, WorldError, WorldOutcome};
use crate::events::EventKind;
use crate::mission::Mission;
use crate::mob::MobMeter;
use crate::recorder::{AgentRow, RunSummary, write_agent_table};
use crate::referee::Referee;

impl World<'_> {
    /// Writes the tick's samples and the log's new events (CSV and MCAP) and records arrivals.
    pub(super) fn record_tick(
        &mut self,
        tick: u64,
        time_s: f64,
        tick_samples: &[TelemetrySample],
    ) -> Result<(), WorldError> {
        self.fleet.count_steps(tick_samples);
        let mut recorded = Ok(());
        let recorders = &mut self.recorders;
        self.inbox.pump(&mut self.fleet.agents)?;
        self.inbox.predictions.release(
            tick,
            |p| p.tick,
            |p| {
                if recorded.is_ok() {
                    recorded = recorders.record_prediction(&p);
                }
            },
        );
        recorded?;
        let closest = self.judge.referee.tick_min_separation();
        let truth = self.sensing.tracker.truth(time_s);
        self.recorders
            .record_tick(tick, time_s, tick_samples, closest, truth)?;
        let events = self.judge.events.unwritten();
        self.recorders.record_events(events)?;
        for event in events.iter().filter(|e| e.kind == EventKind::Arrival) {
            self.routes.mission.record_arrival(event.vehicle);
        }
        Ok(())
    }

    pub(super) fn finish(
        self,
        wall_start: Instant,
        sim_s: f64,
        interrupted: bool,
        progress: &mut impl FnMut(&Progress),
    ) -> Result<WorldOutcome, WorldError> {
        let World {
            args,
            mut fleet,
            mut judge,
            mut recorders,
            routes,
            sensing,
            clock,
            ..
        } = self;
        let s = &args.scenario;
        let referee_summary = judge.referee.summary();
        let cells_covered = routes.mission.cells_covered().len() as u32;
        let mut summary = RunSummary::new(s, &referee_summary, cells_covered);
        summary.mpc_solve_ms = fleet.solve_times();
        summary.mpc_solve_cpu_ms = fleet.solve_cpu_times();
        summary.mpc_iterations = fleet.solve_iterations();
        summary.messages = fleet.message_counts();
        summary.deadline_misses = fleet.reports().map(|r| r.deadline_misses as u64).sum();
        summary.sim_s = sim_s;
        summary.clock_windows = clock.windows;
        summary.join_s = clock.join_s;
        summary.wall_s = wall_start.elapsed().as_secs_f64();
        summary.interrupted = interrupted;
        summary.replans = sensing.tracker.replans;
        summary.mob = judge.mob.summary();
        summary.loop_late_ms = fleet.loop_lateness();
        for r in fleet.reports() {
            summary.mpc_solves.add(&r.solve_exits);
            summary.safety_interventions += u64::from(r.safety_interventions);
            summary.safety_causes.add(&r.safety_causes);
        }
        summary.control_steps = fleet.control_steps();
        summary.safety_interventions_per_1000_steps =
            crate::recorder::per_thousand(summary.safety_interventions, summary.control_steps);
        progress(&Progress {
            time_s: sim_s,
            time_limit_s: s.mission.time_limit_s,
            arrived: referee_summary.arrived,
            lost: referee_summary.lost,
            min_separation_m: referee_summary.min_separation_m,
        });
        judge.conclude();
        recorders.record_events(judge.events.unwritten())?;
        let rows = agent_rows(s, &fleet.agents, &judge.referee, &routes.mission, &judge.mob);
        write_agent_table(&args.out_dir, &rows).map_err(WorldError::Recorder)?;
        recorders.finish(&summary)?;
        // A mission in which every vehicle was lost has not succeeded, even though every
        // survivor (none) arrived.
        let success = !interrupted
            && referee_summary.arrived > 0
            && referee_summary.all_arrived
            && referee_summary.vehicle_collisions == 0
            && referee_summary.building_collisions == 0
            && referee_summary.ground_collisions == 0
            && referee_summary.obstacle_collisions == 0;
        Ok(WorldOutcome { summary, success })
    }
}

/// Each vehicle's row of `agents.csv`: its team, the cell it holds now (after reallocations,
/// or the one it first held when lost), and what the referee and the mob meter measured of it.
fn agent_rows<'a>(
    s: &'a Scenario,
    agents: &[AgentStatus],
    referee: &Referee,
    mission: &Mission,
    mob: &MobMeter,
) -> Vec<AgentRow<'a>> {
    (0..agents.len() as u32)
        .map(|id| {
            let (team, first_cell) = s
                .team_of(id)
                .map_or(("", 0), |(t, k)| (s.teams[t].name.as_str(), s.teams[t].cells[k]));
            let a = &agents[id as usize];
            AgentRow {
                id,
                team,
                cell: mission.assignment(id).map_or(first_cell, |a| a.cell),
                arrival_s: referee.arrival_time_s(id),
                lost: a.lost,
                report: a.last_report,
                control_steps: a.control_steps,
                min_separation_m: referee.vehicle_min_separation_m(id),
                min_building_clearance_m: referee.vehicle_min_building_clearance_m(id),
                mob: mob.vehicle(id),
            }
        })
        .collect()
}
