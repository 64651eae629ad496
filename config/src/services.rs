//! Names of the iceoryx2 services of one run, all under a per-run prefix.

/// Builds the service names of one run; two runs with different prefixes never share one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    run: String,
}

impl ServiceNames {
    /// Names for the run called `run` (letters, digits, `-` and `_`).
    pub fn new(run: &str) -> ServiceNames {
        ServiceNames { run: run.to_string() }
    }

    /// The run's identifier.
    pub fn run(&self) -> &str {
        &self.run
    }

    /// Radio broadcasts of the vehicles inside horizontal radio cell (ix, iy).
    pub fn radio_cell(&self, ix: i32, iy: i32) -> String {
        format!("urban-swarm/{}/radio/cell/{ix}/{iy}", self.run)
    }

    /// Ground-truth telemetry of all vehicles.
    pub fn telemetry(&self) -> String {
        format!("urban-swarm/{}/telemetry", self.run)
    }

    /// Lockstep clock ticks from the world.
    pub fn clock(&self) -> String {
        format!("urban-swarm/{}/clock", self.run)
    }

    /// Agents' step reports to the world.
    pub fn step_reports(&self) -> String {
        format!("urban-swarm/{}/step-reports", self.run)
    }

    /// Mission assignments from the world.
    pub fn assignments(&self) -> String {
        format!("urban-swarm/{}/assignments", self.run)
    }

    /// The world's brief to the agents: the run's effective scenario, map included, as JSON bytes.
    pub fn brief(&self) -> String {
        format!("urban-swarm/{}/brief", self.run)
    }

    /// Event: the world published a clock tick (or the brief); agents wake on it.
    pub fn clock_event(&self) -> String {
        format!("urban-swarm/{}/clock-event", self.run)
    }

    /// Event: an agent sent a step report or telemetry; the world wakes on it.
    pub fn report_event(&self) -> String {
        format!("urban-swarm/{}/report-event", self.run)
    }

    /// What one vehicle's onboard obstacle sensor detects, from the world's sensor model.
    pub fn sensor(&self, vehicle: u32) -> String {
        format!("urban-swarm/{}/sensor/{vehicle}", self.run)
    }

    /// Obstacles the vehicles share (cooperative map) and replans around them they ask the
    /// world for.
    pub fn obstacle_reports(&self) -> String {
        format!("urban-swarm/{}/obstacle-reports", self.run)
    }

    /// Replans the vehicles ask the world for from where they are stuck.
    pub fn replan_requests(&self) -> String {
        format!("urban-swarm/{}/replan-requests", self.run)
    }

    /// The reference path of one vehicle, as JSON bytes.
    pub fn plan(&self, vehicle: u32) -> String {
        format!("urban-swarm/{}/plan/{vehicle}", self.run)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_of_two_runs_never_collide() {
        let (a, b) = (ServiceNames::new("r1"), ServiceNames::new("r2"));
        assert_ne!(a.clock(), b.clock());
        assert_ne!(a.radio_cell(-1, 2), b.radio_cell(-1, 2));
        assert_ne!(a.radio_cell(-1, 2), a.radio_cell(2, -1));
        assert!(a.plan(3).starts_with("urban-swarm/r1/"));
    }
}
