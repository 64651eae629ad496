//! The end of a run: summary statistics, `summary.json` and `agents.csv`.

use super::*;

impl World<'_> {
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
        summary.wall_s = wall_start.elapsed().as_secs_f64();
        summary.interrupted = interrupted;
        summary.replans = self.obstacles.replans;
        summary.loop_late_ms = loop_lateness(&self.agents);
        for r in self.agents.iter().filter_map(|a| a.last_report) {
            summary.mpc_solves.add(&r.solve_exits);
            summary.safety_interventions += u64::from(r.safety_interventions);
        }
        progress(&Progress {
            time_s: sim_s,
            time_limit_s: s.mission.time_limit_s,
            arrived: referee_summary.arrived,
            lost: referee_summary.lost,
            min_separation_m: referee_summary.min_separation_m,
        });
        for event in self.referee.new_events() {
            self.recorder.record_event(event)?;
        }
        write_agent_table(&self.args.out_dir, s, &self.agents, &self.referee, &self.mission)?;
        self.recorder.finish(&summary)?;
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

pub(super) fn write_agent_table(
    dir: &std::path::Path,
    s: &Scenario,
    agents: &[AgentStatus],
    referee: &Referee,
    mission: &Mission,
) -> Result<(), WorldError> {
    let mut text = String::from(
        "id,team,cell,arrival_s,lost,messages_sent,messages_received,messages_out_of_range,messages_lost,messages_rejected,deadline_misses,loop_late_p99_ms,loop_late_max_ms,min_separation_m,min_building_clearance_m,mpc_converged,mpc_iteration_cap,mpc_time_budget,mpc_stalled,safety_interventions\n",
    );
    for (i, a) in agents.iter().enumerate() {
        let id = i as u32;
        let (team, first_cell) = s.team_of(id).map_or((String::new(), 0), |(t, k)| {
            (s.teams[t].name.clone(), s.teams[t].cells[k])
        });
        // The cell it holds now (after reallocations), or the one it first held when lost.
        let cell = mission.assignment(id).map_or(first_cell, |a| a.cell);
        // An empty cell where nothing was measured.
        let cell_of =
            |v: Option<f64>, decimals: usize| v.map_or(String::new(), |x| format!("{x:.decimals$}"));
        let arrival = cell_of(referee.arrival_time_s(id), 2);
        let separation = cell_of(referee.vehicle_min_separation_m(id), 3);
        let clearance = cell_of(referee.vehicle_min_building_clearance_m(id), 3);
        let r = a.last_report.unwrap_or(StepReport {
            tick: 0,
            solve_time_ns: 0,
            id,
            iterations: 0,
            messages_sent: 0,
            messages_received: 0,
            messages_out_of_range: 0,
            deadline_misses: 0,
            messages_lost: 0,
            messages_rejected: [0; config::wire::REJECTION_KINDS],
            loop_late_p99_us: 0,
            loop_late_max_us: 0,
            solve_exits: [0; config::wire::SOLVE_EXIT_KINDS],
            safety_interventions: 0,
            reserved: 0,
        });
        text.push_str(&format!(
            "{id},{team},{cell},{arrival},{},{},{},{},{},{},{},{:.2},{:.2},{},{},{},{},{},{},{}\n",
            a.lost,
            r.messages_sent,
            r.messages_received,
            r.messages_out_of_range,
            r.messages_lost,
            r.messages_rejected.iter().sum::<u32>(),
            r.deadline_misses,
            f64::from(r.loop_late_p99_us) / 1e3,
            f64::from(r.loop_late_max_us) / 1e3,
            separation,
            clearance,
            r.solve_exits[0],
            r.solve_exits[1],
            r.solve_exits[2],
            r.solve_exits[3],
            r.safety_interventions
        ));
    }
    let path = dir.join("agents.csv");
    let tmp = dir.join("agents.csv.tmp");
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|source| WorldError::Recorder(RecorderError::Io { path, source }))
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
