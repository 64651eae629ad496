//! Stuck detection: a vehicle that stays behind its reference without moving on is caught in a
//! local minimum of the MPC (a corner, a cul-de-sac of §II-C) that only the global planner gets
//! it out of, so it asks the world for a plan from where it is, once per plan.

use nalgebra::Vector3;

/// A vehicle farther than this from its reference counts as behind it (m).
pub const STUCK_BEHIND_M: f64 = 3.0;

/// A vehicle behind its reference that moved less than this ... (m)
pub const STUCK_MOVED_M: f64 = 1.0;

/// ... for this long is stuck and asks the world for a new plan from where it is (s).
pub const STUCK_AFTER_S: f64 = 4.0;

/// Watches one vehicle against its reference.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StuckWatch {
    /// Since when and where the vehicle has been behind its reference without moving on.
    since: Option<(f64, Vector3<f64>)>,
    /// Whether it already asked on the current plan.
    asked: bool,
}

impl StuckWatch {
    /// A new plan: it deserves its own request.
    pub fn new_plan(&mut self) {
        *self = StuckWatch::default();
    }

    /// Takes the vehicle at `position_m` with its reference at `reference_m` at `time_s`;
    /// true when it is stuck and should ask now (once per plan).
    pub fn observe(&mut self, time_s: f64, position_m: Vector3<f64>, reference_m: Vector3<f64>) -> bool {
        if (position_m - reference_m).norm() < STUCK_BEHIND_M {
            self.since = None;
            return false;
        }
        match self.since {
            Some((_, at)) if (position_m - at).norm() > STUCK_MOVED_M => {
                self.since = Some((time_s, position_m));
                false
            }
            None => {
                self.since = Some((time_s, position_m));
                false
            }
            Some((since, _)) if time_s - since > STUCK_AFTER_S && !self.asked => {
                self.asked = true;
                true
            }
            Some(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ticks of 20 ms from `from_s` to `to_s` with the vehicle at `p` and the reference at
    /// `r(t)`; the times at which the watch asked.
    fn watch(
        w: &mut StuckWatch,
        from_s: f64,
        to_s: f64,
        p: impl Fn(f64) -> Vector3<f64>,
        r: impl Fn(f64) -> Vector3<f64>,
    ) -> Vec<f64> {
        let mut asked = Vec::new();
        let mut t = from_s;
        while t <= to_s {
            if w.observe(t, p(t), r(t)) {
                asked.push(t);
            }
            t += 0.02;
        }
        asked
    }

    #[test]
    fn a_vehicle_held_behind_its_reference_asks_once_after_four_seconds() {
        let mut w = StuckWatch::default();
        let held = |_| Vector3::new(0.0, 0.0, 5.0);
        let ahead = |t: f64| Vector3::new(5.0 + t, 0.0, 5.0);
        let asked = watch(&mut w, 0.0, 20.0, held, ahead);
        assert_eq!(asked.len(), 1, "{asked:?}");
        assert!(
            asked[0] > STUCK_AFTER_S && asked[0] < STUCK_AFTER_S + 0.05,
            "{asked:?}"
        );
        w.new_plan();
        assert_eq!(
            watch(&mut w, 20.0, 30.0, held, ahead).len(),
            1,
            "a new plan may ask again"
        );
    }

    #[test]
    fn a_vehicle_that_keeps_moving_or_keeps_up_never_asks() {
        let mut w = StuckWatch::default();
        // 5 m behind but flying on at 1 m/s: slow, not stuck.
        let moving = |t: f64| Vector3::new(t, 0.0, 5.0);
        assert!(watch(&mut w, 0.0, 30.0, moving, |t| Vector3::new(t + 5.0, 0.0, 5.0)).is_empty());
        // Held still but within 3 m of a reference that waits for it.
        let held = |_| Vector3::zeros();
        assert!(watch(&mut w, 30.0, 60.0, held, |_| Vector3::new(2.0, 0.0, 0.0)).is_empty());
    }
}
