//! The world's book of the vehicles: who joined, who is lost, what each last reported and
//! flew, and the watch over their processes. Ground truth comes in as telemetry, a tick at a
//! time; the summary's per-vehicle counters are read from here at the end.

use std::time::Instant;

use config::wire::{StepReport, TelemetrySample};
use plumbing::transport::{Transport, TransportError};

use super::inbox::Inbox;
use super::watch::VehicleWatch;
use crate::mission::SurvivorState;
use crate::recorder::{LoopLateness, MessageCounts, SolveIterations, SolveTimes};

/// Per-agent bookkeeping from step reports.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct AgentStatus {
    pub(super) joined: bool,
    pub(super) lost: bool,
    /// The report of the latest tick the world has reached (later ones wait in the inbox).
    pub(super) last_report: Option<StepReport>,
    /// The latest tick reported, reached or not.
    pub(super) reported_tick: u64,
    /// Telemetry samples recorded: the control steps it flew.
    pub(super) control_steps: u64,
    pub(super) last_heard: Option<Instant>,
}

/// Every vehicle of the run, by id.
pub(super) struct Fleet {
    pub(super) agents: Vec<AgentStatus>,
    /// The latest ground truth of each vehicle (for sensing, relaying and replanning from where
    /// it is).
    pub(super) last_sample: Vec<Option<TelemetrySample>>,
    /// The telemetry of the tick being collected.
    samples: Vec<Option<TelemetrySample>>,
    /// Every solve time reported (ms), for the summary's percentiles.
    solve_ms: Vec<f64>,
    /// CPU time of every solve reported (ms).
    solve_cpu_ms: Vec<f64>,
    /// Iterations of every solve reported.
    solve_iterations: Vec<u32>,
    /// A pidfd per local vehicle process, polled before anything reads the node list, and the
    /// departures of the vehicles of other hosts.
    pub(super) watch: VehicleWatch,
}

impl Fleet {
    /// `n` vehicles, none joined yet, watched by `watch`.
    pub(super) fn new(n: usize, watch: VehicleWatch) -> Fleet {
        Fleet {
            agents: vec![AgentStatus::default(); n],
            last_sample: vec![None; n],
            samples: vec![None; n],
            solve_ms: Vec::with_capacity(n * 2048),
            solve_cpu_ms: Vec::with_capacity(n * 2048),
            solve_iterations: Vec::with_capacity(n * 2048),
            watch,
        }
    }

    /// Number of vehicles.
    pub(super) fn len(&self) -> usize {
        self.agents.len()
    }

    /// Whether vehicle `id` is known and not lost.
    pub(super) fn is_live(&self, id: u32) -> bool {
        self.agents.get(id as usize).is_some_and(|a| !a.lost)
    }

    /// Whether every vehicle is lost.
    pub(super) fn all_lost(&self) -> bool {
        self.agents.iter().all(|a| a.lost)
    }

    /// Whether every live vehicle has reported tick `tick`.
    pub(super) fn all_reported(&self, tick: u64) -> bool {
        self.agents.iter().all(|a| a.lost || a.reported_tick >= tick)
    }

    /// Starts every vehicle's silence clock at `at`.
    pub(super) fn heard_all_at(&mut self, at: Instant) {
        for a in &mut self.agents {
            a.last_heard = Some(at);
        }
    }

    /// Forgets vehicle `id`'s past, for its replacement.
    pub(super) fn reset(&mut self, id: u32) {
        if let Some(a) = self.agents.get_mut(id as usize) {
            *a = AgentStatus::default();
        }
    }

    /// Takes one step report: the vehicle's latest, heard now.
    pub(super) fn take_report(&mut self, r: &StepReport) {
        if let Some(a) = self.agents.get_mut(r.id as usize) {
            a.last_report = Some(*r);
            a.last_heard = Some(Instant::now());
            if r.solve_time_ns > 0 {
                self.solve_ms.push(r.solve_time_ns as f64 / 1e6);
                self.solve_cpu_ms.push(r.solve_cpu_ns as f64 / 1e6);
                self.solve_iterations.push(r.iterations);
            }
        }
    }

    /// Takes every step report in `inbox` of tick `tick` or earlier, holding later ones.
    pub(super) fn drain_reports(&mut self, inbox: &mut Inbox, tick: u64) -> Result<(), TransportError> {
        inbox.pump(&mut self.agents)?;
        inbox.reports.release(tick, |r| r.tick, |r| self.take_report(&r));
        Ok(())
    }

    /// Takes each vehicle's newest telemetry of tick `tick` or earlier; later ones wait in the
    /// inbox for their tick.
    pub(super) fn take_telemetry(&mut self, inbox: &mut Inbox, tick: u64) -> Result<(), TransportError> {
        inbox.pump(&mut self.agents)?;
        let samples = &mut self.samples;
        inbox.telemetry.release(
            tick,
            |t| t.tick,
            |t| {
                if let Some(slot) = samples.get_mut(t.id as usize)
                    && slot.is_none_or(|old| t.tick >= old.tick)
                {
                    *slot = Some(t);
                }
            },
        );
        Ok(())
    }

    /// The tick's telemetry becomes each vehicle's last sample, and `tick_samples`.
    pub(super) fn promote_samples(&mut self, tick_samples: &mut Vec<TelemetrySample>) {
        tick_samples.clear();
        for (slot, last) in self.samples.iter_mut().zip(self.last_sample.iter_mut()) {
            if let Some(sample) = slot.take() {
                *last = Some(sample);
                tick_samples.push(sample);
            }
        }
    }

    /// Where vehicle `v` is: this tick's telemetry if it has come, else the last.
    pub(super) fn latest(&self, v: usize) -> Option<TelemetrySample> {
        self.samples
            .get(v)
            .copied()
            .flatten()
            .or(self.last_sample.get(v).copied().flatten())
    }

    /// Counts a control step flown by each vehicle of `tick_samples`.
    pub(super) fn count_steps(&mut self, tick_samples: &[TelemetrySample]) {
        for sample in tick_samples {
            if let Some(a) = self.agents.get_mut(sample.id as usize) {
                a.control_steps += 1;
            }
        }
    }

    /// The live vehicles that have flown, where they are.
    pub(super) fn survivors(&self) -> Vec<SurvivorState> {
        self.last_sample
            .iter()
            .zip(&self.agents)
            .filter_map(|(s, a)| s.filter(|_| !a.lost))
            .map(|s| SurvivorState {
                id: s.id,
                position_m: s.position_m,
                velocity_mps: s.velocity_mps,
            })
            .collect()
    }

    /// The vehicles whose node iceoryx2 sees dead, and those of other hosts reported gone. The
    /// node list is read, and dead nodes cleaned up, only when a watched process has ended or a
    /// live vehicle's process is not watched yet (before its first look, after a restart, or
    /// where the kernel has no pidfds).
    pub(super) fn dead_agents(&mut self, transport: &Transport) -> Result<Vec<u32>, TransportError> {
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
        for n in &transport.agent_nodes(true)? {
            if !n.alive {
                // Its watch, if any, is dropped when the caller loses it.
                dead.push(n.id);
            } else if self.is_live(n.id) && !self.watch.is_watched(n.id) {
                self.watch.watch(n.id, n.pid);
            }
        }
        Ok(dead)
    }

    /// The p50, p99 and maximum of every solve time reported.
    pub(super) fn solve_times(&mut self) -> SolveTimes {
        percentiles(&mut self.solve_ms)
    }

    /// The p50, p99 and maximum of every solve's CPU time reported.
    pub(super) fn solve_cpu_times(&mut self) -> SolveTimes {
        percentiles(&mut self.solve_cpu_ms)
    }

    /// The p50, p99, maximum and mean of every solve's iterations reported.
    pub(super) fn solve_iterations(&mut self) -> SolveIterations {
        let values = &mut self.solve_iterations;
        if values.is_empty() {
            return SolveIterations::default();
        }
        values.sort_unstable();
        let total: u64 = values.iter().map(|&i| u64::from(i)).sum();
        SolveIterations {
            p50: nearest_rank(values, 0.5),
            p99: nearest_rank(values, 0.99),
            max: values[values.len() - 1],
            mean: total as f64 / values.len() as f64,
        }
    }

    /// The radio counters of every vehicle's last report, added up.
    pub(super) fn message_counts(&self) -> MessageCounts {
        let mut m = MessageCounts::default();
        for r in self.reports() {
            m.sent += r.messages_sent as u64;
            m.received += r.messages_received as u64;
            m.out_of_range += r.messages_out_of_range as u64;
            m.lost += r.messages_lost as u64;
            m.rejected.add(&r.messages_rejected);
        }
        m
    }

    /// The worst agent's 99th-percentile and maximum step-start lateness (wall mode), in ms.
    pub(super) fn loop_lateness(&self) -> LoopLateness {
        let mut l = LoopLateness::default();
        for r in self.reports() {
            l.p99 = l.p99.max(f64::from(r.loop_late_p99_us) / 1e3);
            l.max = l.max.max(f64::from(r.loop_late_max_us) / 1e3);
        }
        l
    }

    /// Control steps flown by all vehicles.
    pub(super) fn control_steps(&self) -> u64 {
        self.agents.iter().map(|a| a.control_steps).sum()
    }

    /// Every vehicle's last step report.
    pub(super) fn reports(&self) -> impl Iterator<Item = &StepReport> {
        self.agents.iter().filter_map(|a| a.last_report.as_ref())
    }
}

/// The value at quantile `q` of the non-empty, sorted `values` (nearest rank).
fn nearest_rank<T: Copy>(values: &[T], q: f64) -> T {
    values[((values.len() - 1) as f64 * q).round() as usize]
}

/// The p50, p99 and maximum of `values` (sorted in place).
fn percentiles(values: &mut [f64]) -> SolveTimes {
    if values.is_empty() {
        return SolveTimes::default();
    }
    values.sort_by(f64::total_cmp);
    SolveTimes {
        p50: nearest_rank(values, 0.5),
        p99: nearest_rank(values, 0.99),
        max: values[values.len() - 1],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fleet(n: usize) -> Fleet {
        Fleet {
            agents: vec![AgentStatus::default(); n],
            last_sample: vec![None; n],
            samples: vec![None; n],
            solve_ms: Vec::new(),
            solve_cpu_ms: Vec::new(),
            solve_iterations: Vec::new(),
            watch: VehicleWatch::local_only(n),
        }
    }

    fn sample(id: u32, tick: u64) -> TelemetrySample {
        TelemetrySample {
            id,
            tick,
            position_m: [id as f64, 0.0, 4.0],
            ..TelemetrySample::default()
        }
    }

    #[test]
    fn a_tick_s_telemetry_becomes_the_last_sample_of_those_that_sent_it() {
        let mut f = fleet(3);
        f.samples[0] = Some(sample(0, 5));
        f.samples[2] = Some(sample(2, 5));
        f.last_sample[1] = Some(sample(1, 4));
        assert_eq!(
            f.latest(0).map(|s| s.tick),
            Some(5),
            "this tick's before it is promoted"
        );
        let mut tick = Vec::new();
        f.promote_samples(&mut tick);
        assert_eq!(tick.iter().map(|s| s.id).collect::<Vec<_>>(), [0, 2]);
        assert_eq!(
            f.last_sample[1].map(|s| s.tick),
            Some(4),
            "a silent vehicle keeps its last"
        );
        assert!(f.samples.iter().all(Option::is_none));
        f.count_steps(&tick);
        assert_eq!(f.control_steps(), 2);
    }

    #[test]
    fn survivors_are_the_live_vehicles_that_have_flown() {
        let mut f = fleet(3);
        f.last_sample = vec![Some(sample(0, 1)), Some(sample(1, 1)), None];
        f.agents[1].lost = true;
        assert_eq!(f.survivors().iter().map(|s| s.id).collect::<Vec<_>>(), [0]);
        assert!(!f.is_live(1) && f.is_live(2) && !f.is_live(7));
        assert!(!f.all_lost());
    }

    #[test]
    fn reports_count_as_heard_and_their_solve_times_make_the_percentiles() {
        let mut f = fleet(2);
        for (k, ns, iterations) in [(1, 2_000_000, 12), (2, 0, 12), (3, 1_000_000, 3)] {
            f.take_report(&StepReport {
                id: 1,
                tick: k,
                solve_time_ns: ns,
                solve_cpu_ns: ns / 2,
                iterations,
                messages_sent: 10,
                ..StepReport::default()
            });
        }
        assert!(f.agents[1].last_heard.is_some() && f.agents[0].last_heard.is_none());
        assert_eq!(f.agents[1].last_report.map(|r| r.tick), Some(3));
        let t = f.solve_times();
        assert_eq!((t.p50, t.max), (2.0, 2.0), "a step without a solve adds no time");
        let cpu = f.solve_cpu_times();
        assert_eq!(
            (cpu.p50, cpu.max),
            (1.0, 1.0),
            "CPU times are kept apart from wall times"
        );
        let it = f.solve_iterations();
        assert_eq!(
            (it.p50, it.max, it.mean),
            (12, 12, 7.5),
            "the iterations of the two solves, not of the step without one"
        );
        assert_eq!(
            f.message_counts().sent,
            10,
            "counters come from the last report only"
        );
        assert!(f.all_reported(0) && !f.all_reported(1));
    }
}
