//! Faults: scheduled kills and restarts, losing a vehicle, and telling a dead or silent agent
//! from a slow one.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use config::wire::Assignment;
use config::world_lines::WorldLine;
use plumbing::transport::wait_for_event;

use super::ports::Heartbeat;
use super::{AgentOrder, World, WorldArgs, WorldError};
use crate::events::EventKind;

/// The scheduled kills and restarts, each in time order with how far the run has got.
pub(super) struct FaultSchedule {
    kills: DueOrders,
    restarts: DueOrders,
}

impl FaultSchedule {
    pub(super) fn new(args: &WorldArgs) -> FaultSchedule {
        FaultSchedule {
            kills: DueOrders::new(&args.faults.kills),
            restarts: DueOrders::new(&args.faults.restarts),
        }
    }
}

/// Orders sorted by time, taken one by one as they fall due.
struct DueOrders {
    orders: Vec<AgentOrder>,
    next: usize,
}

impl FaultSchedule {
    /// Whether a kill or restart falls due at or before `time_s`.
    pub(super) fn due_by(&self, time_s: f64) -> bool {
        self.kills.due_by(time_s) || self.restarts.due_by(time_s)
    }
}

impl DueOrders {
    fn new(orders: &[AgentOrder]) -> DueOrders {
        let mut orders = orders.to_vec();
        orders.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        DueOrders { orders, next: 0 }
    }

    /// The next order due at or before `time_s`, if any.
    fn due(&mut self, time_s: f64) -> Option<AgentOrder> {
        let order = *self.orders.get(self.next).filter(|o| o.at_s <= time_s + 1e-9)?;
        self.next += 1;
        Some(order)
    }

    /// Whether an order falls due at or before `time_s`.
    fn due_by(&self, time_s: f64) -> bool {
        self.orders
            .get(self.next)
            .is_some_and(|o| o.at_s <= time_s + 1e-9)
    }
}

impl World<'_> {
    /// Kills and restarts due at or before `start_s` happen now, and the tick waits until each
    /// is done (the loss detected, the replacement joined), so a lockstep run with faults stays
    /// deterministic.
    pub(super) fn apply_faults(
        &mut self,
        faults: &mut FaultSchedule,
        start_s: f64,
        request: &mut impl FnMut(WorldLine),
        stop: &AtomicBool,
    ) -> Result<(), WorldError> {
        while let Some(order) = faults.kills.due(start_s) {
            self.kill(order.id, start_s, request)?;
        }
        while let Some(order) = faults.restarts.due(start_s) {
            self.restart(order.id, start_s, request, stop)?;
        }
        Ok(())
    }

    /// Asks the launcher to kill agent `id` and waits until iceoryx2 sees its node dead.
    pub(super) fn kill(
        &mut self,
        id: u32,
        time_s: f64,
        request: &mut impl FnMut(WorldLine),
    ) -> Result<(), WorldError> {
        if !self.fleet.is_live(id) {
            return Ok(());
        }
        self.judge
            .events
            .note(time_s, EventKind::Kill, id, None, "scheduled kill (SIGKILL)");
        let asked = Instant::now();
        request(WorldLine::Kill { id });
        let deadline = asked + self.args.timeouts.silence;
        loop {
            let dead = if self.fleet.watch.is_remote(id) {
                self.fleet.watch.has_departed(id)?
            } else {
                self.transport
                    .agent_nodes(true)?
                    .iter()
                    .any(|n| n.id == id && !n.alive)
            };
            if dead || Instant::now() > deadline {
                let how = match (dead, self.fleet.watch.is_remote(id)) {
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
        if self.fleet.is_live(id) {
            self.judge.events.note(
                time_s,
                EventKind::Restart,
                id,
                None,
                "not restarted: the vehicle is not lost",
            );
            return Ok(());
        }
        let start = s.start_state(id);
        let rejoined = self.routes.mission.rejoin(
            s,
            &mut self.routes.planner,
            id,
            start.position_m,
            start.velocity_mps,
            time_s,
        );
        let (assignment, plan) = match rejoined {
            Ok(Some(found)) => found,
            Ok(None) => {
                self.judge.events.note(
                    time_s,
                    EventKind::Restart,
                    id,
                    None,
                    "not restarted: its team has no uncovered cell",
                );
                return Ok(());
            }
            Err(e) => {
                self.judge.events.note(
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
        self.sensing.tracker.mark_replanned(id, None);
        self.send_assignment(id, &assignment)?;
        request(WorldLine::Restart { id });
        let asked = Instant::now();
        if !self.wait_for_replacement(id, stop)? {
            self.fleet.agents[id as usize].lost = true;
            self.judge.events.note(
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
        self.judge.revive(id, a.target_m, time_s, &detail);
        Ok(())
    }

    /// Sends vehicle `id` its new assignment, with the reference path it has.
    fn send_assignment(&mut self, id: u32, a: &crate::mission::CellAssignment) -> Result<(), WorldError> {
        let Some(reference) = self.routes.reference(id) else {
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
        self.fleet.reset(id);
        while !self.fleet.agents[id as usize].joined {
            if stop.load(Ordering::Relaxed) || asked.elapsed() > self.args.timeouts.join {
                return Ok(false);
            }
            heartbeat.beat()?;
            self.ports.welcome_late_joiners()?;
            self.inbox.pump(&mut self.fleet.agents)?;
            let fleet = &mut self.fleet;
            self.inbox.reports.release(
                u64::MAX,
                |r| r.tick,
                |r| {
                    if r.id == id && r.tick == 0 {
                        fleet.agents[id as usize].joined = true;
                    }
                    fleet.take_report(&r);
                },
            );
            wait_for_event(&self.ports.report_event, Duration::from_millis(10))?;
        }
        Ok(true)
    }

    /// Declares `id` lost: the referee stops judging it, and its cell goes to a survivor of its
    /// team by cell priority, with a fresh plan from where that survivor is.
    pub(super) fn lose(&mut self, id: u32, time_s: f64, detail: &str) -> Result<(), WorldError> {
        let Some(agent) = self.fleet.agents.get_mut(id as usize) else {
            return Ok(());
        };
        if agent.lost {
            return Ok(());
        }
        agent.lost = true;
        // A lost vehicle's process may still end later: that is no news.
        self.fleet.watch.forget(id);
        tracing::warn!(vehicle = id, "lost: {detail}");
        self.judge.lose(id, time_s, detail);
        let survivors = self.fleet.survivors();
        let routes = &mut self.routes;
        match routes
            .mission
            .on_vehicle_lost(&mut routes.planner, id, &survivors, time_s)
        {
            Ok(Some(r)) => {
                self.send_plan(r.vehicle, r.plan.reference)?;
                self.sensing.tracker.mark_replanned(r.vehicle, None);
                let a = &r.assignment;
                self.send_assignment(r.vehicle, a)?;
                self.judge.referee.set_target(r.vehicle, a.target_m);
                let note = format!(
                    "takes over cell {} of lost vehicle {id}; leaves cell {}",
                    r.to_cell, r.from_cell
                );
                self.judge
                    .events
                    .note(time_s, EventKind::Reassignment, r.vehicle, Some(id), &note);
            }
            Ok(None) => {}
            Err(e) => {
                tracing::warn!(vehicle = id, "no survivor could be replanned to its cell: {e}");
                self.judge.events.note(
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
        let dead = self.fleet.dead_agents(&self.transport)?;
        let timeout = self.args.timeouts.silence;
        for i in 0..self.fleet.len() {
            let (lost, last_heard) = (self.fleet.agents[i].lost, self.fleet.agents[i].last_heard);
            if lost {
                continue;
            }
            let since = match (last_heard, asked_at) {
                (Some(t), Some(asked)) => Some(t.max(asked)),
                (t, _) => t,
            };
            let silent_ms = since.map_or(0.0, |t| t.elapsed().as_secs_f64() * 1e3);
            if dead.contains(&(i as u32)) {
                let how = if self.fleet.watch.is_remote(i as u32) {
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_fall_due_in_time_order_whatever_order_they_were_given_in() {
        let order = |id, at_s| AgentOrder { id, at_s };
        let mut due = DueOrders::new(&[order(7, 25.0), order(3, 20.0), order(5, 20.0)]);
        assert!(!due.due_by(19.99) && due.due(19.99).is_none());
        assert!(due.due_by(20.0));
        assert_eq!(due.due(20.0).map(|o| o.id), Some(3), "ties keep their order");
        assert_eq!(due.due(20.0).map(|o| o.id), Some(5));
        assert_eq!(due.due(20.0), None);
        assert_eq!(due.due(30.0).map(|o| o.id), Some(7));
        assert!(!due.due_by(1e9), "each order once");
    }
}
