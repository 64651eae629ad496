//! Reference pacing: the time-parametrised reference waits for a vehicle that has fallen
//! behind it, so the vehicle follows the planned path instead of chasing a point that has run
//! around the next corner.
//!
//! The global plan gives position as a function of time. A vehicle held back (by neighbours at
//! a corridor entrance, the paper's "mob-like behaviour") would otherwise be pulled straight at
//! a reference point that is already beyond a building: the MPC then either cuts the corner or,
//! with strong walls, stalls in a cul-de-sac in front of the wall. The pacer finds where along
//! the path the vehicle is (the path point nearest to it, searched forward from the last one)
//! and delays the whole reference just enough that it leads that point by at most
//! `max_lead_s`. It never moves the reference backwards, and a vehicle on schedule sees the
//! plan unchanged.

use config::ReferencePath;
use nalgebra::Vector3;

/// Path samples searched per tick around the last progress point.
const SEARCH_STEPS: usize = 48;

/// Delays a reference path while the vehicle lags it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePacer {
    /// How far ahead of the vehicle's own progress the reference may run (s of plan time).
    pub max_lead_s: f64,
    /// Plan time of the path point nearest the vehicle at the last tick (s).
    pub progress_s: f64,
    /// Total delay applied so far (s).
    pub delay_s: f64,
}

impl Default for ReferencePacer {
    fn default() -> ReferencePacer {
        ReferencePacer {
            max_lead_s: 1.0,
            progress_s: f64::NEG_INFINITY,
            delay_s: 0.0,
        }
    }
}

impl ReferencePacer {
    /// Plan time (in `reference`'s current timing) of the path point nearest `position_m`,
    /// searched from the last progress point a little back and further forward.
    pub fn progress(&self, reference: &ReferencePath, position_m: Vector3<f64>) -> f64 {
        let step = reference.step_s;
        let from = self.progress_s.max(reference.start_time_s) - 4.0 * step;
        let mut best = (f64::INFINITY, from);
        for k in 0..SEARCH_STEPS {
            let t = from + k as f64 * step;
            let (p, _) = reference.at(t);
            let d = (Vector3::from(p) - position_m).norm_squared();
            if d < best.0 {
                best = (d, t);
            }
        }
        best.1.min(reference.end_time_s())
    }

    /// Holds `reference` back by `hold_s` (at most a tick): its whole timing moves later, so
    /// the vehicle slows on the path, or waits where it is when held a whole tick (corridor
    /// ordering).
    pub fn hold(&mut self, reference: &mut ReferencePath, hold_s: f64) {
        let hold_s = hold_s.max(0.0);
        reference.start_time_s += hold_s;
        self.delay_s += hold_s;
    }

    /// Delays `reference` so that at `time_s` it leads the vehicle at `position_m` by at most
    /// `max_lead_s`; the delay added in one call is at most `tick_s` (the reference stops, it
    /// never runs back). Returns the delay added (s).
    pub fn pace(
        &mut self,
        reference: &mut ReferencePath,
        time_s: f64,
        tick_s: f64,
        position_m: Vector3<f64>,
    ) -> f64 {
        let progress = self.progress(reference, position_m);
        self.progress_s = progress;
        if time_s >= reference.end_time_s() {
            // The reference holds at the designated point: there is nothing to wait for.
            return 0.0;
        }
        let lead = time_s - progress;
        let delay = (lead - self.max_lead_s).clamp(0.0, tick_s);
        reference.start_time_s += delay;
        self.delay_s += delay;
        delay
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// East along y = 0 for 50 m, then north for 50 m, at 10 m/s.
    fn corner() -> ReferencePath {
        let mut positions = Vec::new();
        for k in 0..=50 {
            positions.push([k as f64, 0.0, 5.0]);
        }
        for k in 1..=50 {
            positions.push([50.0, k as f64, 5.0]);
        }
        ReferencePath {
            start_time_s: 0.0,
            step_s: 0.1,
            velocities_mps: vec![[0.0; 3]; positions.len()],
            positions_m: positions,
        }
    }

    #[test]
    fn a_vehicle_on_schedule_sees_the_plan_unchanged() {
        let mut pacer = ReferencePacer::default();
        let mut r = corner();
        for k in 1..=100 {
            let t = k as f64 * 0.02;
            let (p, _) = r.at(t);
            assert_eq!(pacer.pace(&mut r, t, 0.02, Vector3::from(p)), 0.0);
        }
        assert_eq!(r.start_time_s, 0.0);
    }

    #[test]
    fn a_held_back_vehicle_keeps_its_reference_on_the_path_just_ahead_of_it() {
        let mut pacer = ReferencePacer::default();
        let mut r = corner();
        // The vehicle crawls at 2 m/s while the plan runs at 10 m/s.
        let mut t: f64 = 0.0;
        for _ in 0..600 {
            t += 0.02;
            let x = (2.0 * t).min(50.0);
            pacer.pace(&mut r, t, 0.02, Vector3::new(x, 0.0, 5.0));
        }
        let (p, _) = r.at(t);
        let vehicle = Vector3::new(24.0, 0.0, 5.0);
        let ahead = Vector3::from(p) - vehicle;
        assert!(
            ahead.x > 0.0 && ahead.x <= 10.0 + 0.5,
            "reference {p:?} leads the vehicle by about 1 s"
        );
        assert_eq!(
            p[1], 0.0,
            "the reference waits before the corner, it never cuts it"
        );
        assert!(
            pacer.delay_s > 8.0,
            "12 s of flight at a fifth of the planned speed"
        );
    }

    #[test]
    fn the_reference_only_ever_stops_it_never_runs_back() {
        let mut pacer = ReferencePacer::default();
        let mut r = corner();
        let mut last = r.at(0.0).0;
        let mut t: f64 = 0.0;
        for _ in 0..300 {
            t += 0.02;
            pacer.pace(&mut r, t, 0.02, Vector3::new(0.0, -20.0, 5.0));
            let now = r.at(t).0;
            assert!(now[0] >= last[0] - 1e-9);
            last = now;
        }
    }
}
