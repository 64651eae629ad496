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
    /// The position lies farther outside the simulated volume than the sensing range.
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

/// The longest spacing of an intent's points a sender may claim (ms).
pub const MAX_INTENT_STEP_MS: u32 = 10_000;

/// Slack on each leg of an intent beyond what the speed limits allow (m): the plan's points
/// are rounded to single precision and the plan may start a little off the state.
pub const INTENT_SLACK_M: f64 = 1.0;

/// The points of `state`'s intent (none when its step is 0).
fn intent_points(state: &VehicleState) -> impl Iterator<Item = [f64; 3]> + '_ {
    let n = if state.intent_step_ms > 0 {
        state.intent_m.len()
    } else {
        0
    };
    state.intent_m[..n]
        .iter()
        .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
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

    /// Whether each leg of `state`'s intent, from its position on, can be flown in the
    /// intent's step within the vehicles' limits (with the speed tolerance and
    /// [`INTENT_SLACK_M`]): an intent inconsistent with the state is refused with it.
    fn intent_flyable(&self, state: &VehicleState) -> bool {
        let step_s = f64::from(state.intent_step_ms) / 1000.0;
        let horizontal_m = self.max_speed_mps * SPEED_TOLERANCE * step_s + INTENT_SLACK_M;
        let vertical_m = self.max_climb_mps * SPEED_TOLERANCE * step_s + INTENT_SLACK_M;
        let mut from = Vector3::from(state.position_m);
        intent_points(state).all(|p| {
            let leg = Vector3::from(p) - from;
            from = Vector3::from(p);
            leg.xy().norm() <= horizontal_m && leg.z.abs() <= vertical_m
        })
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
            && state.velocity_mps.iter().all(|v| v.is_finite())
            && state.intent_m.iter().flatten().all(|v| v.is_finite())
            && state.mouth_m.iter().all(|v| v.is_finite())
            && state.mouth_plan_s.is_finite()
            && state.goal_plan_s.is_finite();
        if !finite {
            return Err(Rejection::NotFinite);
        }
        if state.id == self.own_id || state.id >= self.vehicle_count {
            return Err(Rejection::BadId);
        }
        // A vehicle pushed a little past the map's edge is still a neighbour of those inside
        // it: dropping its state would hide it from their plans and safety filters (two
        // vehicles 2 m past the edge of the two-way street collided so, each deaf to the
        // other). Only a state farther out than the sensing range, where nobody inside the
        // map can hear it, is refused.
        let reach = self.cell_side_m;
        let outside =
            |p: [f64; 3]| (0..3).any(|k| p[k] < self.min_m[k] - reach || p[k] > self.max_m[k] + reach);
        let mouth = (state.mouth_plan_s >= 0.0).then(|| state.mouth_m.map(f64::from));
        // The intent is not held to the map: a vehicle near its edge may predict past it, and
        // dropping its whole state would hide a real neighbour (43 states of the 1 024-agent
        // town). An intent must still be flyable from the position, which is in the map.
        if outside(state.position_m) || mouth.is_some_and(outside) {
            return Err(Rejection::OutsideMap);
        }
        let v = Vector3::from(state.velocity_mps);
        if v.xy().norm() > self.max_speed_mps * SPEED_TOLERANCE
            || v.z.abs() > self.max_climb_mps * SPEED_TOLERANCE
        {
            return Err(Rejection::TooFast);
        }
        if state.intent_step_ms > MAX_INTENT_STEP_MS || !self.intent_flyable(state) {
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
            ..VehicleState::plain(id, tick, tick as f64 * 0.02, p, v)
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

    /// Vehicle 3 at tick 10 at `x_m` east, 10 m north, flying east at 10 m/s with its intent:
    /// points 7.5 m apart every 750 ms.
    fn flying_east(x_m: f64) -> VehicleState {
        let mut s = state(3, 10, 5, [x_m, 10.0, 5.0], [10.0, 0.0, 0.0]);
        let x = x_m as f32;
        s.intent_m = [1.0, 2.0, 3.0, 4.0].map(|k| [x + 7.5 * k, 10.0, 5.0]);
        s.intent_step_ms = 750;
        s
    }

    /// The next broadcast of the sender of `s`, changed by `f`.
    fn next(s: &VehicleState, f: impl Fn(&mut VehicleState)) -> VehicleState {
        let mut n = *s;
        n.tick += 1;
        n.time_s = n.tick as f64 * 0.02;
        n.sequence += 1;
        f(&mut n);
        n
    }

    #[test]
    fn a_vehicle_at_the_edge_of_the_map_may_predict_past_it() {
        let mut c = check();
        // 5 m inside the east edge (100 m): its last three points are outside.
        let s = flying_east(95.0);
        let cell = radio_cell(Vector3::from(s.position_m), 30.0);
        assert_eq!(c.check(&s, cell, 11), Ok(()));
        // A vehicle pushed 1 m past the edge is still heard: it is a neighbour of those inside.
        let past = next(&s, |n| {
            n.position_m[0] = 101.0;
            n.intent_m = [[101.0, 10.0, 5.0]; 4];
        });
        let cell = radio_cell(Vector3::from(past.position_m), 30.0);
        assert_eq!(c.check(&past, cell, 12), Ok(()));
        // Farther out than the sensing range (30 m), nobody in the map can hear it: refused.
        let out = next(&past, |n| {
            n.position_m[0] = 131.0;
            n.intent_m = [[131.0, 10.0, 5.0]; 4];
        });
        let cell = radio_cell(Vector3::from(out.position_m), 30.0);
        assert_eq!(c.check(&out, cell, 13), Err(Rejection::OutsideMap));
    }

    #[test]
    fn an_intent_is_checked_like_the_state_it_comes_with() {
        let mut c = check();
        let s = flying_east(10.0);
        assert_eq!(c.check(&s, (0, 0), 11), Ok(()));
        let with = |f: &dyn Fn(&mut VehicleState)| next(&s, f);
        let cases = [
            (with(&|s| s.intent_m[2][1] = f32::NAN), Rejection::NotFinite),
            // Far past the map, and so far from the point before it that no vehicle flies it.
            (with(&|s| s.intent_m[3][0] = 400.0), Rejection::TooFast),
            // 30 m in the first 750 ms: faster than 1.5 × 12 m/s.
            (with(&|s| s.intent_m[0][0] = 40.0), Rejection::TooFast),
            // Inconsistent with the state: the plan starts 20 m from where the state is.
            (with(&|s| s.position_m[1] = -10.0), Rejection::TooFast),
            (
                with(&|s| s.intent_step_ms = MAX_INTENT_STEP_MS + 1),
                Rejection::TooFast,
            ),
        ];
        for (bad, why) in cases {
            assert_eq!(c.check(&bad, (0, 0), 12), Err(why), "{bad:?}");
        }
        // A corridor mouth ahead must be a number inside the map.
        let mouthed = |m: [f32; 3], t: f32| {
            with(&|s| {
                s.mouth_m = m;
                s.mouth_plan_s = t;
            })
        };
        assert_eq!(
            c.check(&mouthed([30.0, 10.0, 4.0], f32::NAN), (0, 0), 12),
            Err(Rejection::NotFinite)
        );
        assert_eq!(
            c.check(&mouthed([300.0, 10.0, 4.0], 15.0), (0, 0), 12),
            Err(Rejection::OutsideMap)
        );
        assert_eq!(
            c.check(&with(&|s| s.goal_plan_s = f32::INFINITY), (0, 0), 12),
            Err(Rejection::NotFinite),
            "the plan's goal time must be a number"
        );
        let mut no_mouth = mouthed([300.0, 10.0, 4.0], -1.0);
        no_mouth.tick += 1;
        no_mouth.time_s = no_mouth.tick as f64 * 0.02;
        no_mouth.sequence += 1;
        assert_eq!(
            c.check(&no_mouth, (0, 0), 13),
            Ok(()),
            "no mouth: the point is not checked"
        );
        // Without a step the points say nothing and are not checked for flyability.
        let mut none = with(&|s| {
            s.intent_step_ms = 0;
            s.intent_m[0][0] = 90.0;
        });
        none.tick += 2;
        none.time_s = none.tick as f64 * 0.02;
        none.sequence += 2;
        assert_eq!(c.check(&none, (0, 0), 13), Ok(()));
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
