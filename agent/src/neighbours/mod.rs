//! The neighbour table: the latest state heard from each neighbour, its age, its prediction over
//! the horizon, and expiry after a configurable silence.
//!
//! A silent neighbour (no message since its last report) is kept and predicted from its last
//! state by Eq. 8 (constant velocity, extrapolated from the report's time) until its age passes
//! `expiry_s`; then it is dropped. With [`Prediction::Kalman`] each report updates a
//! constant-velocity Kalman filter and the prediction uses the filtered position and velocity.

use config::corridors::Rank;
use config::wire::{INTENT_POINTS, VehicleState};
use nalgebra::{Matrix2, Vector2, Vector3};

/// Capacity of the table.
pub const MAX_NEIGHBOURS: usize = 64;

/// Default silence after which a neighbour is forgotten (s).
pub const DEFAULT_EXPIRY_S: f64 = 0.5;

/// Broadcast periods a neighbour may stay silent, beyond the radio's latency and jitter, before
/// it is forgotten on a slow radio: two lost broadcasts in a row are survived.
pub const EXPIRY_BROADCAST_PERIODS: f64 = 3.0;

/// The silence after which a neighbour is forgotten on `radio` (s): [`DEFAULT_EXPIRY_S`], or
/// longer when the radio is slower than that.
///
/// A fixed 0.5 s dropped every neighbour for the last 140 ms of each period of a 640 ms radio
/// (and for part of a 320 ms one with 200 ms of latency), so a slow radio measured partly the
/// blindness of the table rather than the staleness of the reports.
pub fn expiry_for(radio: &config::scenario::RadioSpec) -> f64 {
    let delay_ms = f64::from(radio.latency_ms) + f64::from(radio.jitter_ms);
    let silence_ms = EXPIRY_BROADCAST_PERIODS * f64::from(radio.broadcast_period_ms) + delay_ms;
    DEFAULT_EXPIRY_S.max(silence_ms / 1000.0)
}

/// How neighbours are predicted over the horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Prediction {
    /// Eq. 8: the last reported position and velocity, extrapolated.
    ConstantVelocity,
    /// The last reported position, held still: the baseline that ignores velocity.
    HoldLast,
    /// The neighbour's shared intent, shifted by the report's age; Eq. 8 beyond it or without.
    Intent,
    /// A constant-velocity Kalman filter per axis on the reports.
    Kalman {
        /// White-acceleration process noise spectral density (m²/s³).
        process_noise_m2ps3: f64,
        /// Standard deviation of a reported position (m).
        position_sigma_m: f64,
        /// Standard deviation of a reported velocity (m/s).
        velocity_sigma_mps: f64,
    },
}

impl Prediction {
    /// The Kalman option with the noise levels of our radio: exact reports, white acceleration
    /// of a manoeuvring small helicopter.
    pub const KALMAN: Prediction = Prediction::Kalman {
        process_noise_m2ps3: 4.0,
        position_sigma_m: 0.05,
        velocity_sigma_mps: 0.1,
    };
}

/// One neighbour's latest estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Vehicle id.
    pub id: u32,
    /// Position estimate at `time_s` (m).
    pub position_m: Vector3<f64>,
    /// Velocity estimate at `time_s` (m/s).
    pub velocity_mps: Vector3<f64>,
    /// Simulated time of the last report (s).
    pub time_s: f64,
    covariance: [Matrix2<f64>; 3],
    /// Its intent: planned positions at `time_s` + (k + 1) × `intent_step_s` (m).
    intent_m: [Vector3<f64>; INTENT_POINTS],
    /// Spacing of the intent's points (s); 0 when there is none to use.
    intent_step_s: f64,
    /// The next corridor mouth on its plan (m) and when its plan enters it (s); negative: none.
    mouth_m: Vector3<f64>,
    mouth_plan_s: f64,
    /// When its plan reaches its goal (s); negative: unknown or arrived.
    goal_plan_s: f64,
}

impl Neighbour {
    /// Seconds since the last report at simulated time `now_s`.
    pub fn age_s(&self, now_s: f64) -> f64 {
        now_s - self.time_s
    }

    /// Predicted position at simulated time `t_s`: along its intent where it has one (the
    /// reported position, then the intent's points, linearly between them), else and beyond
    /// it Eq. 8 (constant velocity: from the report, or along the intent's last leg).
    pub fn predicted_position_m(&self, t_s: f64) -> Vector3<f64> {
        let dt = t_s - self.time_s;
        let step = self.intent_step_s;
        if step <= 0.0 || dt <= 0.0 {
            return self.position_m + self.velocity_mps * dt;
        }
        let s = dt / step;
        let k = s.floor() as usize;
        let point = |i: usize| {
            if i == 0 {
                self.position_m
            } else {
                self.intent_m[i - 1]
            }
        };
        if k >= INTENT_POINTS {
            let last = point(INTENT_POINTS);
            let leg_mps = (last - point(INTENT_POINTS - 1)) / step;
            return last + leg_mps * (dt - INTENT_POINTS as f64 * step);
        }
        point(k) + (point(k + 1) - point(k)) * (s - k as f64)
    }

    /// Whether it carries an intent the table uses.
    pub fn has_intent(&self) -> bool {
        self.intent_step_s > 0.0
    }

    /// The next corridor mouth on its plan (m) and when its plan from the world enters it (s).
    pub fn next_mouth(&self) -> Option<(Vector3<f64>, f64)> {
        (self.mouth_plan_s >= 0.0).then_some((self.mouth_m, self.mouth_plan_s))
    }

    /// When its plan from the world reaches its goal (s), if it said.
    pub fn goal_plan_s(&self) -> Option<f64> {
        (self.goal_plan_s >= 0.0).then_some(self.goal_plan_s)
    }
}

/// Fixed-capacity table of neighbours, at most [`MAX_NEIGHBOURS`].
#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourTable {
    entries: [Option<Neighbour>; MAX_NEIGHBOURS],
    /// Silence after which a neighbour is dropped (s).
    pub expiry_s: f64,
    /// Prediction model.
    pub prediction: Prediction,
    /// Prioritised intent (coordination on): the owner's rank. Under [`Prediction::Intent`]
    /// only the intents of neighbours that rank before it are kept; the others are predicted
    /// by Eq. 8. Prioritised planning: each vehicle plans around the plans of those before it,
    /// so no two vehicles plan around each other's plans in a loop.
    pub own_rank: Option<Rank>,
}

impl Default for NeighbourTable {
    fn default() -> NeighbourTable {
        NeighbourTable::new(DEFAULT_EXPIRY_S, Prediction::ConstantVelocity)
    }
}

impl NeighbourTable {
    /// An empty table with the scenario's prediction and the expiry its radio needs.
    pub fn for_scenario(s: &config::Scenario) -> NeighbourTable {
        let prediction = match s.replanner.prediction {
            config::scenario::NeighbourPrediction::ConstantVelocity => Prediction::ConstantVelocity,
            config::scenario::NeighbourPrediction::Kalman => Prediction::KALMAN,
            config::scenario::NeighbourPrediction::HoldLast => Prediction::HoldLast,
            config::scenario::NeighbourPrediction::Intent => Prediction::Intent,
        };
        NeighbourTable::new(expiry_for(&s.radio), prediction)
    }

    /// An empty table.
    pub fn new(expiry_s: f64, prediction: Prediction) -> NeighbourTable {
        NeighbourTable {
            entries: [None; MAX_NEIGHBOURS],
            expiry_s,
            prediction,
            own_rank: None,
        }
    }

    /// Records a report. Older-than-known reports are ignored; when the table is full the
    /// stalest entry is replaced.
    pub fn update(&mut self, id: u32, time_s: f64, position_m: Vector3<f64>, velocity_mps: Vector3<f64>) {
        let prediction = self.prediction;
        let velocity_mps = if prediction == Prediction::HoldLast {
            Vector3::zeros()
        } else {
            velocity_mps
        };
        if let Some(e) = self.entries.iter_mut().flatten().find(|e| e.id == id) {
            if time_s < e.time_s {
                return;
            }
            match prediction {
                Prediction::ConstantVelocity | Prediction::HoldLast | Prediction::Intent => {
                    e.position_m = position_m;
                    e.velocity_mps = velocity_mps;
                }
                Prediction::Kalman {
                    process_noise_m2ps3,
                    position_sigma_m,
                    velocity_sigma_mps,
                } => {
                    let noise = (process_noise_m2ps3, position_sigma_m, velocity_sigma_mps);
                    kalman_step(e, noise, time_s, position_m, velocity_mps);
                }
            }
            e.time_s = time_s;
            e.intent_step_s = 0.0;
            e.mouth_plan_s = -1.0;
            e.goal_plan_s = -1.0;
            return;
        }
        let initial_covariance = match prediction {
            Prediction::ConstantVelocity | Prediction::HoldLast | Prediction::Intent => Matrix2::zeros(),
            Prediction::Kalman {
                position_sigma_m,
                velocity_sigma_mps,
                ..
            } => Matrix2::new(position_sigma_m.powi(2), 0.0, 0.0, velocity_sigma_mps.powi(2)),
        };
        let fresh = Neighbour {
            id,
            position_m,
            velocity_mps,
            time_s,
            covariance: [initial_covariance; 3],
            intent_m: [Vector3::zeros(); INTENT_POINTS],
            intent_step_s: 0.0,
            mouth_m: Vector3::zeros(),
            mouth_plan_s: -1.0,
            goal_plan_s: -1.0,
        };
        let slot = match self.entries.iter().position(Option::is_none) {
            Some(free) => free,
            None => self
                .entries
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    let ta = a.1.map_or(f64::NEG_INFINITY, |e| e.time_s);
                    let tb = b.1.map_or(f64::NEG_INFINITY, |e| e.time_s);
                    ta.total_cmp(&tb)
                })
                .map_or(0, |(i, _)| i),
        };
        self.entries[slot] = Some(fresh);
    }

    /// Records a broadcast: its state, its intent (kept only under [`Prediction::Intent`];
    /// `intent_step_ms` = 0: none) and its next corridor mouth (`mouth_plan_s` < 0: none). A
    /// report without an intent or a mouth clears the last one.
    pub fn hear(&mut self, state: &VehicleState) {
        let f = |p: &[f32; 3]| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        self.update(
            state.id,
            state.time_s,
            state.position_m.into(),
            state.velocity_mps.into(),
        );
        let before_us = self.own_rank.is_none_or(|own| {
            let theirs = Rank {
                goal_plan_s: f64::from(state.goal_plan_s),
                id: state.id,
            };
            theirs.before(&own)
        });
        let use_intent = self.prediction == Prediction::Intent && state.intent_step_ms > 0 && before_us;
        if !use_intent && state.mouth_plan_s < 0.0 && state.goal_plan_s < 0.0 {
            return;
        }
        let Some(e) = self
            .entries
            .iter_mut()
            .flatten()
            .find(|e| e.id == state.id && e.time_s == state.time_s)
        else {
            return;
        };
        if use_intent {
            for (slot, p) in e.intent_m.iter_mut().zip(&state.intent_m) {
                *slot = f(p);
            }
            e.intent_step_s = f64::from(state.intent_step_ms) / 1000.0;
        }
        if state.mouth_plan_s >= 0.0 {
            e.mouth_m = f(&state.mouth_m);
            e.mouth_plan_s = f64::from(state.mouth_plan_s);
        }
        if state.goal_plan_s >= 0.0 {
            e.goal_plan_s = f64::from(state.goal_plan_s);
        }
    }

    /// Records the launch manifest as vehicle `id` hears it at t = 0: the start state of every
    /// other vehicle of `s` within the sensing range of its own start.
    ///
    /// Before the clock starts the swarm sits at its start and can exchange states for as long
    /// as it takes (retries beat loss, latency does not count), so a vehicle knows its
    /// neighbours from the first tick rather than from the first broadcast that gets through.
    /// On a slow, lossy radio that first broadcast can come most of a second after the start,
    /// and two vehicles converging on their team's reference collided before either had heard
    /// of the other (docs/COMMUNICATION.md has the case).
    pub fn hear_launch_manifest(&mut self, s: &config::Scenario, id: u32) {
        let own = Vector3::from(s.start_state(id).position_m);
        for other in (0..s.vehicles.count).filter(|&j| j != id) {
            let start = s.start_state(other);
            let position_m = Vector3::from(start.position_m);
            if (position_m - own).norm() <= s.radio.sensing_range_m {
                self.update(other, 0.0, position_m, start.velocity_mps.into());
            }
        }
    }

    /// Drops every neighbour silent for longer than `expiry_s` at simulated time `now_s`.
    pub fn expire(&mut self, now_s: f64) {
        let expiry = self.expiry_s;
        for slot in &mut self.entries {
            if slot.is_some_and(|e| e.age_s(now_s) > expiry) {
                *slot = None;
            }
        }
    }

    /// Removes neighbour `id` (e.g. when it is known to be lost).
    pub fn remove(&mut self, id: u32) {
        for slot in &mut self.entries {
            if slot.is_some_and(|e| e.id == id) {
                *slot = None;
            }
        }
    }

    /// The neighbour with this id, if known.
    pub fn get(&self, id: u32) -> Option<&Neighbour> {
        self.entries.iter().flatten().find(|e| e.id == id)
    }

    /// Iterates the known neighbours (in slot order).
    pub fn iter(&self) -> impl Iterator<Item = &Neighbour> {
        self.entries.iter().flatten()
    }

    /// Number of known neighbours.
    pub fn len(&self) -> usize {
        self.iter().count()
    }

    /// Whether no neighbour is known.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One Kalman update of neighbour `e` (per axis, constant-velocity model) with a report of
/// `position_m`, `velocity_mps` at `time_s`; `noise` is (process noise, position σ, velocity σ).
fn kalman_step(
    e: &mut Neighbour,
    noise: (f64, f64, f64),
    time_s: f64,
    position_m: Vector3<f64>,
    velocity_mps: Vector3<f64>,
) {
    let dt = time_s - e.time_s;
    let (q, position_sigma_m, velocity_sigma_mps) = noise;
    let process = Matrix2::new(q * dt.powi(3) / 3.0, q * dt * dt / 2.0, q * dt * dt / 2.0, q * dt);
    let noise = Matrix2::new(position_sigma_m.powi(2), 0.0, 0.0, velocity_sigma_mps.powi(2));
    let f = Matrix2::new(1.0, dt, 0.0, 1.0);
    for axis in 0..3 {
        let x = f * Vector2::new(e.position_m[axis], e.velocity_mps[axis]);
        let p = f * e.covariance[axis] * f.transpose() + process;
        // H = I: both position and velocity are reported.
        let s = p + noise;
        let gain = match s.try_inverse() {
            Some(inv) => p * inv,
            None => Matrix2::identity(),
        };
        let z = Vector2::new(position_m[axis], velocity_mps[axis]);
        let x = x + gain * (z - x);
        e.covariance[axis] = (Matrix2::identity() - gain) * p;
        e.position_m[axis] = x.x;
        e.velocity_mps[axis] = x.y;
    }
}

#[cfg(test)]
mod tests;
