//! Checks every received state before it reaches the neighbour table: a malformed or hostile
//! message is counted and dropped, never used, so it cannot crash an agent or poison its MPC.

use config::wire::VehicleState;
use nalgebra::Vector3;

use crate::radio::{MAX_SENDERS, radio_cell};

/// How far beyond its limits a real vehicle's reported speed may be (control overshoot).
const SPEED_TOLERANCE: f64 = 1.5;

/// How many ticks ahead of the receiver a sender may be in wall mode, where agents pace
/// themselves; in lockstep no sender is ever ahead of the tick being stepped.
pub const WALL_FUTURE_TICKS: u64 = 50;

/// Why a received state was refused; the discriminant indexes
/// [`config::wire::REJECTION_REASONS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Rejection {
    /// A value is NaN or infinite.
    NotFinite,
    /// The sender id is this vehicle's own or does not exist.
    BadId,
    /// The position lies outside the simulated volume.
    OutsideMap,
    /// The speed is beyond what the vehicle can fly.
    TooFast,
    /// The position is not in the radio cell of the service it came on.
    WrongService,
    /// The same or an older broadcast of this sender was already heard.
    Replayed,
    /// The tick lies too far ahead of the receiver's, or its time does not match its tick.
    BadTime,
}

impl Rejection {
    /// The reason's name in step reports and `summary.json`.
    pub fn name(self) -> &'static str {
        config::wire::REJECTION_REASONS[self as usize]
    }
}

/// The checks of one receiver.
#[derive(Debug, Clone)]
pub struct MessageCheck {
    own_id: u32,
    vehicle_count: u32,
    min_m: [f64; 3],
    max_m: [f64; 3],
    max_speed_mps: f64,
    max_climb_mps: f64,
    tick_s: f64,
    cell_side_m: f64,
    future_ticks: u64,
    /// (tick, sequence) of the newest accepted broadcast per sender id.
    newest: Box<[Option<(u64, u64)>; MAX_SENDERS]>,
}

impl MessageCheck {
    /// Checks for receiver `own_id` in a map `min_m`..`max_m` with the vehicles' limits;
    /// senders may be at most `future_ticks` ahead.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        own_id: u32,
        vehicle_count: u32,
        min_m: [f64; 3],
        max_m: [f64; 3],
        max_speed_mps: f64,
        max_climb_mps: f64,
        tick_s: f64,
        cell_side_m: f64,
        future_ticks: u64,
    ) -> MessageCheck {
        MessageCheck {
            own_id,
            vehicle_count,
            min_m,
            max_m,
            max_speed_mps,
            max_climb_mps,
            tick_s,
            cell_side_m,
            future_ticks,
            newest: Box::new([None; MAX_SENDERS]),
        }
    }

    /// Whether `state` claims a tick further ahead of `now_tick` than any real sender can be.
    pub fn from_the_future(&self, state: &VehicleState, now_tick: u64) -> bool {
        state.tick > now_tick.saturating_add(self.future_ticks)
    }

    /// Accepts `state`, heard on the service of radio cell `service_cell` at tick `now_tick`, or
    /// says why not. An accepted state becomes its sender's newest.
    pub fn check(
        &mut self,
        state: &VehicleState,
        service_cell: (i32, i32),
        now_tick: u64,
    ) -> Result<(), Rejection> {
        let finite = state.time_s.is_finite()
            && state.position_m.iter().all(|v| v.is_finite())
            && state.velocity_mps.iter().all(|v| v.is_finite());
        if !finite {
            return Err(Rejection::NotFinite);
        }
        if state.id == self.own_id || state.id >= self.vehicle_count {
            return Err(Rejection::BadId);
        }
        if (0..3).any(|k| state.position_m[k] < self.min_m[k] || state.position_m[k] > self.max_m[k]) {
            return Err(Rejection::OutsideMap);
        }
        let v = Vector3::from(state.velocity_mps);
        if v.xy().norm() > self.max_speed_mps * SPEED_TOLERANCE
            || v.z.abs() > self.max_climb_mps * SPEED_TOLERANCE
        {
            return Err(Rejection::TooFast);
        }
        if radio_cell(Vector3::from(state.position_m), self.cell_side_m) != service_cell {
            return Err(Rejection::WrongService);
        }
        let expected_s = state.tick as f64 * self.tick_s;
        if self.from_the_future(state, now_tick) || (state.time_s - expected_s).abs() > 1e-6 {
            return Err(Rejection::BadTime);
        }
        if let Some(slot) = self.newest.get_mut(state.id as usize) {
            // A restarted sender counts its sequence from 0 again, but its ticks move on.
            if slot.is_some_and(|(tick, seq)| state.tick <= tick && state.sequence <= seq) {
                return Err(Rejection::Replayed);
            }
            *slot = Some((state.tick, state.sequence));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check() -> MessageCheck {
        MessageCheck::new(
            0,
            16,
            [-100.0, -100.0, 0.0],
            [100.0, 100.0, 40.0],
            12.0,
            3.0,
            0.02,
            30.0,
            WALL_FUTURE_TICKS,
        )
    }

    fn state(id: u32, tick: u64, sequence: u64, p: [f64; 3], v: [f64; 3]) -> VehicleState {
        VehicleState {
            sequence,
            tick,
            time_s: tick as f64 * 0.02,
            position_m: p,
            velocity_mps: v,
            id,
            mode: 0,
        }
    }

    #[test]
    fn a_well_formed_state_passes_once_and_its_replay_is_refused() {
        let mut c = check();
        let s = state(3, 10, 5, [10.0, 10.0, 5.0], [10.0, 0.0, 0.0]);
        assert_eq!(c.check(&s, (0, 0), 11), Ok(()));
        assert_eq!(c.check(&s, (0, 0), 11), Err(Rejection::Replayed));
        assert_eq!(
            c.check(&state(3, 12, 6, [10.0, 10.0, 5.0], [0.0; 3]), (0, 0), 13),
            Ok(())
        );
        // A restarted sender: sequence from 0, later tick.
        assert_eq!(
            c.check(&state(3, 500, 0, [10.0, 10.0, 5.0], [0.0; 3]), (0, 0), 501),
            Ok(())
        );
    }

    #[test]
    fn every_kind_of_garbage_is_refused_with_its_reason() {
        let mut c = check();
        let ok = state(3, 10, 5, [10.0, 10.0, 5.0], [1.0, 0.0, 0.0]);
        let with = |f: &dyn Fn(&mut VehicleState)| {
            let mut s = ok;
            f(&mut s);
            s
        };
        let cases: [(VehicleState, (i32, i32), Rejection); 8] = [
            (
                with(&|s| s.position_m[0] = f64::NAN),
                (0, 0),
                Rejection::NotFinite,
            ),
            (
                with(&|s| s.velocity_mps[2] = f64::INFINITY),
                (0, 0),
                Rejection::NotFinite,
            ),
            (with(&|s| s.id = 0), (0, 0), Rejection::BadId),
            (with(&|s| s.id = 99), (0, 0), Rejection::BadId),
            (
                with(&|s| s.position_m = [10.0, 10.0, 500.0]),
                (0, 0),
                Rejection::OutsideMap,
            ),
            (
                with(&|s| s.velocity_mps = [60.0, 0.0, 0.0]),
                (0, 0),
                Rejection::TooFast,
            ),
            (ok, (1, 0), Rejection::WrongService),
            (with(&|s| s.time_s = 99.0), (0, 0), Rejection::BadTime),
        ];
        for (s, cell, why) in cases {
            assert_eq!(c.check(&s, cell, 11), Err(why), "{s:?}");
        }
        assert_eq!(
            c.check(&with(&|s| s.tick = 10_000), (0, 0), 11),
            Err(Rejection::BadTime)
        );
        assert_eq!(c.check(&ok, (0, 0), 11), Ok(()), "refusals leave no trace");
    }

    #[test]
    fn reasons_name_their_summary_keys() {
        assert_eq!(Rejection::NotFinite.name(), "not_finite");
        assert_eq!(Rejection::BadTime.name(), "bad_time");
        assert_eq!(Rejection::Replayed as usize, 5);
    }
}
