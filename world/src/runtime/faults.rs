//! Faults: scheduled kills and restarts, losing a vehicle, and telling a dead or silent agent
//! from a slow one.

use super::*;

impl World<'_> {
    /// Asks the launcher to kill agent `id` and waits until iceoryx2 sees its node dead.
    pub(super) fn kill(
        &mut self,
        id: u32,
        time_s: f64,
        request: &mut impl FnMut(WorldLine),
    ) -> Result<(), WorldError> {
        if self.agents.get(id as usize).is_none_or(|a| a.lost) {
            return Ok(());
        }
        self.events
            .note(time_s, EventKind::Kill, id, None, "scheduled kill (SIGKILL)");
        let asked = Instant::now();
        request(WorldLine::Kill { id });
        let deadline = asked + self.args.silence_timeout;
        loop {
            let dead = if self.watch.is_remote(id) {
                self.watch.has_departed(id)?
            } else {
                self.transport
                    .agent_nodes(true)?
                    .iter()
                    .any(|n| n.id == id && !n.alive)
            };
            if dead || Instant::now() > deadline {
                let how = match (dead, self.watch.is_remote(id)) {
                    (true, false) => "dead node detected",
                    (true, true) => "its host reported its process ended",
                    (false, _) => "silent past the timeout",
                };
                let detail = format!(
                    "{how} {:.0} ms (wall) after the kill; sim delay 0.00 s",
                    asked.elapsed().as_secs_f64() * 1e3
                );
                return self.lose(id, time_s, &detail);
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Launches a replacement for lost vehicle `id` from its start position: plans it to the
    /// team's highest-priority uncovered cell, asks the launcher for the process and waits
    /// until it has joined, so the run stays deterministic.
    pub(super) fn restart(
        &mut self,
        id: u32,
        time_s: f64,
        request: &mut impl FnMut(WorldLine),
        stop: &AtomicBool,
    ) -> Result<(), WorldError> {
        let s = &self.args.scenario;
        if self.agents.get(id as usize).is_none_or(|a| !a.lost) {
            self.events.note(
                time_s,
                EventKind::Restart,
                id,
                None,
                "not restarted: the vehicle is not lost",
            );
            return Ok(());
        }
        let start = s.start_state(id);
        let rejoined = self.mission.rejoin(
            s,
            &mut self.planner,
            id,
            start.position_m,
            start.velocity_mps,
            time_s,
        );
        let (assignment, plan) = match rejoined {
            Ok(Some(found)) => found,
            Ok(None) => {
                self.events.note(
                    time_s,
                    EventKind::Restart,
                    id,
                    None,
                    "not restarted: its team has no uncovered cell",
                );
                return Ok(());
            }
            Err(e) => {
                self.events.note(
                    time_s,
                    EventKind::Restart,
                    id,
                    None,
                    &format!("not restarted: {e}"),
                );
                return Ok(());
            }
        };
        self.send_plan(id, plan.reference)?;
        // A new mission leg: every obstacle may block it again.
        self.obstacles.mark_replanned(id, None);
        self.send_assignment(id, &assignment)?;
        request(WorldLine::Restart { id });
        let asked = Instant::now();
        if !self.wait_for_replacement(id, stop)? {
            self.agents[id as usize].lost = true;
            self.events.note(
                time_s,
                EventKind::Restart,
                id,
                None,
                "restart failed: the replacement never joined",
            );
            return Ok(());
        }
        let a = assignment;
        let detail = format!(
            "replacement launched from the start area, joined after {:.0} ms (wall); flies to cell {}",
            asked.elapsed().as_secs_f64() * 1e3,
            a.cell
        );
        self.mob.revive(id);
        if self.referee.revive(id, a.target_m) {
            self.events.note(time_s, EventKind::Restart, id, None, &detail);
        }
        Ok(())
    }

    /// Sends vehicle `id` its new assignment, with the reference path it has.
    fn send_assignment(&mut self, id: u32, a: &crate::mission::CellAssignment) -> Result<(), WorldError> {
        let Some(Some(reference)) = self.plans.get(id as usize) else {
            return Ok(());
        };
        let new = Assignment {
            version: a.version,
            target_m: a.target_m,
            id,
            cell: a.cell,
            team: a.team as u32,
            reserved: 0,
        };
        self.ports
            .send_orders(id, reference, |assignment, _| *assignment = new)
    }

    /// Waits until the replacement for `id` has reported "ready", welcoming it and taking the
    /// others' reports meanwhile; false when it never joined within the join timeout. The
    /// clock stands still meanwhile, so the world tells the waiting agents it is alive.
    fn wait_for_replacement(&mut self, id: u32, stop: &AtomicBool) -> Result<bool, WorldError> {
        let asked = Instant::now();
        let mut heartbeat = Heartbeat::open(&self.transport)?;
        self.agents[id as usize] = AgentStatus::default();
        while !self.agents[id as usize].joined {
            if stop.load(Ordering::Relaxed) || asked.elapsed() > self.args.join_timeout {
                return Ok(false);
            }
            heartbeat.beat()?;
            self.ports.welcome_late_joiners()?;
            self.inbox.pump(&mut self.agents)?;
            let (agents, solve_ms) = (&mut self.agents, &mut self.solve_ms);
            self.inbox.reports.release(
                u64::MAX,
                |r| r.tick,
                |r| {
                    if r.id == id && r.tick == 0 {
                        agents[id as usize].joined = true;
                    }
                    take_report(&r, agents, solve_ms);
                },
            );
            wait_for_event(&self.ports.report_event, Duration::from_millis(10))?;
        }
        Ok(true)
    }

    /// Declares `id` lost: the referee stops judging it, and its cell goes to a survivor of its
    /// team by cell priority, with a fresh plan from where that survivor is.
    pub(super) fn lose(&mut self, id: u32, time_s: f64, detail: &str) -> Result<(), WorldError> {
        let Some(agent) = self.agents.get_mut(id as usize) else {
            return Ok(());
        };
        if agent.lost {
            return Ok(());
        }
        agent.lost = true;
        // A lost vehicle's process may still end later: that is no news.
        self.watch.forget(id);
        tracing::warn!(vehicle = id, "lost: {detail}");
        self.mob.mark_lost(id);
        if self.referee.mark_lost(id) {
            self.events.note(time_s, EventKind::Lost, id, None, detail);
        }
        let survivors: Vec<SurvivorState> = self
            .last_sample
            .iter()
            .zip(&self.agents)
            .filter_map(|(s, a)| s.filter(|_| !a.lost))
            .map(|s| SurvivorState {
                id: s.id,
                position_m: s.position_m,
                velocity_mps: s.velocity_mps,
            })
            .collect();
        match self
            .mission
            .on_vehicle_lost(&mut self.planner, id, &survivors, time_s)
        {
            Ok(Some(r)) => {
                self.send_plan(r.vehicle, r.plan.reference)?;
                self.obstacles.mark_replanned(r.vehicle, None);
                let a = &r.assignment;
                self.send_assignment(r.vehicle, a)?;
                self.referee.set_target(r.vehicle, a.target_m);
                let note = format!(
                    "takes over cell {} of lost vehicle {id}; leaves cell {}",
                    r.to_cell, r.from_cell
                );
                self.events
                    .note(time_s, EventKind::Reassignment, r.vehicle, Some(id), &note);
            }
            Ok(None) => {}
            Err(e) => {
                tracing::warn!(vehicle = id, "no survivor could be replanned to its cell: {e}");
                self.events.note(
                    time_s,
                    EventKind::Reassignment,
                    id,
                    None,
                    &format!("not reallocated: {e}"),
                );
            }
        }
        Ok(())
    }

    /// Declares lost every agent whose node iceoryx2 sees dead, or that is silent past the
    /// timeout, counted from its last report or from `asked_at`, the instant the world asked
    /// for the report it waits for, whichever is later.
    ///
    /// In lockstep an agent can report nothing before it has its tick: without `asked_at`, a
    /// world that spent longer than the timeout on a scheduled kill (8.6 s once, on a machine
    /// loaded with a 257-process run) declared every other agent silent at the next tick.
    pub(super) fn check_liveness(
        &mut self,
        time_s: f64,
        asked_at: Option<Instant>,
    ) -> Result<(), WorldError> {
        let dead = self.dead_agents()?;
        let timeout = self.args.silence_timeout;
        for i in 0..self.agents.len() {
            let (lost, last_heard) = (self.agents[i].lost, self.agents[i].last_heard);
            if lost {
                continue;
            }
            let since = match (last_heard, asked_at) {
                (Some(t), Some(asked)) => Some(t.max(asked)),
                (t, _) => t,
            };
            let silent_ms = since.map_or(0.0, |t| t.elapsed().as_secs_f64() * 1e3);
            if dead.contains(&(i as u32)) {
                let how = if self.watch.is_remote(i as u32) {
                    "its host reported it gone"
                } else {
                    "dead node detected"
                };
                self.lose(
                    i as u32,
                    time_s,
                    &format!("{how} {silent_ms:.0} ms (wall) after its last report"),
                )?;
            } else if since.is_some_and(|t| t.elapsed() > timeout) {
                self.lose(
                    i as u32,
                    time_s,
                    &format!("silent for {silent_ms:.0} ms (wall), past the timeout"),
                )?;
            }
        }
        Ok(())
    }

    /// The vehicles whose node iceoryx2 sees dead, and those of other hosts reported gone. The node list is read, and dead nodes cleaned
    /// up, only when a watched process has ended or a live vehicle's process is not watched
    /// yet (before its first look, after a restart, or where the kernel has no pidfds).
    fn dead_agents(&mut self) -> Result<Vec<u32>, WorldError> {
        // Vehicles of other hosts: their host saw them go, and the relay said so.
        let mut dead = self.watch.take_departed()?;
        let unwatched = self
            .agents
            .iter()
            .enumerate()
            .any(|(id, a)| !a.lost && !self.watch.is_watched(id as u32));
        if !unwatched && !self.watch.any_local_ended() {
            return Ok(dead);
        }
        let nodes = self.transport.agent_nodes(true)?;
        for n in &nodes {
            if !n.alive {
                // Its watch, if any, is dropped when the caller loses it.
                dead.push(n.id);
            } else if self.agents.get(n.id as usize).is_some_and(|a| !a.lost) && !self.watch.is_watched(n.id)
            {
                self.watch.watch(n.id, n.pid);
            }
        }
        Ok(dead)
    }
}
