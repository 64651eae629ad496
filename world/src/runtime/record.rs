//! Recording each tick, and the end of a run: summary statistics, `summary.json`, `agents.csv`
//! and the end of `flight.mcap`.

use super::*;

impl World<'_> {
    /// Writes the tick's samples and the log's new events (CSV and MCAP) and records arrivals.
    pub(super) fn record_tick(
        &mut self,
        tick: u64,
        time_s: f64,
        tick_samples: &[TelemetrySample],
    ) -> Result<(), WorldError> {
        for sample in tick_samples {
            self.recorder.record_sample(sample)?;
            if let Some(a) = self.agents.get_mut(sample.id as usize) {
                a.control_steps += 1;
            }
        }
        let mut recorded = Ok(());
        let mcap = &mut self.mcap;
        self.inbox.pump(&mut self.agents)?;
        self.inbox.predictions.release(
            tick,
            |p| p.tick,
            |p| {
                if recorded.is_ok()
                    && let Some(m) = mcap.as_mut()
                {
                    recorded = m.record_prediction(&p);
                }
            },
        );
        recorded?;
        if let Some(m) = &mut self.mcap {
            m.record_tick(time_s, tick_samples, self.referee.tick_min_separation())?;
            m.record_obstacles(tick, time_s, self.obstacles.truth(time_s))?;
        }
        for event in self.events.unwritten() {
            self.recorder.record_event(event)?;
            if let Some(m) = &mut self.mcap {
                m.record_event(event)?;
            }
            if event.kind == EventKind::Arrival {
                self.mission.record_arrival(event.vehicle);
            }
        }
        Ok(())
    }

    pub(super) fn finish(
        mut self,
        wall_start: Instant,
        sim_s: f64,
        interrupted: bool,
        progress: &mut impl FnMut(&Progress),
    ) -> Result<WorldOutcome, WorldError> {
        let s = &self.args.scenario;
        let referee_summary = self.referee.summary();
        let cells_covered = self.mission.cells_covered().len() as u32;
        let mut summary = RunSummary::new(s, &referee_summary, cells_covered);
        summary.mpc_solve_ms = percentiles(&mut self.solve_ms);
        summary.messages = message_counts(&self.agents);
        summary.deadline_misses = self
            .agents
            .iter()
            .filter_map(|a| a.last_report)
            .map(|r| r.deadline_misses as u64)
            .sum();
        summary.sim_s = sim_s;
        summary.clock_windows = self.windows;
        summary.join_s = self.join_s;
        summary.wall_s = wall_start.elapsed().as_secs_f64();
        summary.interrupted = interrupted;
        summary.replans = self.obstacles.replans;
        summary.mob = self.mob.summary();
        summary.loop_late_ms = loop_lateness(&self.agents);
        for r in self.agents.iter().filter_map(|a| a.last_report) {
            summary.mpc_solves.add(&r.solve_exits);
            summary.safety_interventions += u64::from(r.safety_interventions);
        }
        summary.control_steps = self.agents.iter().map(|a| a.control_steps).sum();
        summary.safety_interventions_per_1000_steps =
            crate::recorder::per_thousand(summary.safety_interventions, summary.control_steps);
        progress(&Progress {
            time_s: sim_s,
            time_limit_s: s.mission.time_limit_s,
            arrived: referee_summary.arrived,
            lost: referee_summary.lost,
            min_separation_m: referee_summary.min_separation_m,
        });
        self.events.extend(self.referee.new_events());
        for event in self.events.unwritten() {
            self.recorder.record_event(event)?;
            if let Some(m) = &mut self.mcap {
                m.record_event(event)?;
            }
        }
        let rows = agent_rows(s, &self.agents, &self.referee, &self.mission, &self.mob);
        write_agent_table(&self.args.out_dir, &rows).map_err(WorldError::Recorder)?;
        self.recorder.finish(&summary)?;
        if let Some(m) = self.mcap.take() {
            m.finish(&summary)?;
        }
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

pub(super) fn percentiles(values: &mut [f64]) -> SolveTimes {
    if values.is_empty() {
        return SolveTimes::default();
    }
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    SolveTimes {
        p50: at(0.5),
        p99: at(0.99),
        max: values[values.len() - 1],
    }
}

pub(super) fn message_counts(agents: &[AgentStatus]) -> MessageCounts {
    let mut m = MessageCounts::default();
    for r in agents.iter().filter_map(|a| a.last_report) {
        m.sent += r.messages_sent as u64;
        m.received += r.messages_received as u64;
        m.out_of_range += r.messages_out_of_range as u64;
        m.lost += r.messages_lost as u64;
        m.rejected.add(&r.messages_rejected);
    }
    m
}
/// The worst agent's 99th-percentile and maximum step-start lateness (wall mode), in ms.
pub(super) fn loop_lateness(agents: &[AgentStatus]) -> crate::recorder::LoopLateness {
    let reports = agents.iter().filter_map(|a| a.last_report);
    let mut l = crate::recorder::LoopLateness::default();
    for r in reports {
        l.p99 = l.p99.max(f64::from(r.loop_late_p99_us) / 1e3);
        l.max = l.max.max(f64::from(r.loop_late_max_us) / 1e3);
    }
    l
}
