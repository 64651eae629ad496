//! One replanning problem over the horizon (paper Eq. 3–5) with fixed-capacity obstacle sets,
//! its cost V(u) and the costate gradient ∂V/∂u.
//!
//! ```text
//! V = Σ_{k=0}^{N−1} L(x_k, u_k) + F(x_N)
//! L = tracking + effort + S + Σ_j P_vehicle(x_k, η_j(k)) + Σ_w [P_wall(x_k, w_k) + C(x_k, w_k)]
//! F = terminal_weight · tracking(x_N) + S(x_N) + Σ P(x_N, ·) + Σ C(x_N, ·)
//! ```
//!
//! C is the contact penalty ([`cost::contact_penalty`]): the last defence of the hull against
//! walls, which the paper's bounded P alone cannot give.
//! F also carries S, P and C at the end state so the last predicted state is not left unguarded.
//! Terms at x_0 are constant (x_0 is the measured state) and only enter the reported cost.
//!
//! Costates: λ_N = F_x(x_N), λ_k = L_x(x_k) + f_xᵀ λ_{k+1}, ∂V/∂u_k = L_u(u_k) + f_uᵀ λ_{k+1}.

use nalgebra::Vector3;

use super::barriers::{Barriers, Carry, ConstraintValues, NodeGradient};
use super::cost::{self, CostWeights};
use super::model::{self, MAX_HORIZON, TranslationalState};

/// Largest number of neighbours one problem tracks (the nearest ones are kept).
pub const MAX_PROBLEM_NEIGHBOURS: usize = 16;

/// Largest number of building surface points per horizon step (the nearest ones are kept).
pub const MAX_WALLS_PER_STEP: usize = 8;

/// A neighbour's constant-velocity motion over the horizon: η(k) = position + k Δt velocity
/// (Eq. 8, written in time since the solve's start so a stale report is extrapolated to now);
/// [`HorizonProblem::set_neighbour`] turns it into the neighbour's track.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NeighbourPrediction {
    /// Predicted position at the solve's start time (m).
    pub position_m: Vector3<f64>,
    /// Velocity (m/s).
    pub velocity_mps: Vector3<f64>,
}

/// The predicted trajectory of one decision vector: states x_0..x_N.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// States x_0..x_N.
    pub states: [TranslationalState; MAX_HORIZON + 1],
    /// Scratch of the gradient: ∂/∂p, ∂/∂v and ∂/∂a of the barrier terms at each node.
    barrier_gradient: [NodeGradient; MAX_HORIZON + 1],
}

impl Default for Rollout {
    fn default() -> Rollout {
        Rollout {
            states: [TranslationalState::default(); MAX_HORIZON + 1],
            barrier_gradient: [(Vector3::zeros(), Vector3::zeros(), Vector3::zeros()); MAX_HORIZON + 1],
        }
    }
}

/// The neighbours of one solve, each a predicted track over the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourTracks {
    /// Predicted position of each neighbour at steps 0..N (m): Eq. 8's line, or the path of
    /// the neighbour's shared intent.
    pub tracks: [[Vector3<f64>; MAX_HORIZON + 1]; MAX_PROBLEM_NEIGHBOURS],
    /// How many entries of `tracks` are used.
    pub count: usize,
    /// The pass-right displacement added to each neighbour's track (m): the barriers keep
    /// their distance from the neighbour itself.
    pub bias_m: [Vector3<f64>; MAX_PROBLEM_NEIGHBOURS],
    /// Age of each neighbour's last report at the solve's start (s).
    pub age_s: [f64; MAX_PROBLEM_NEIGHBOURS],
}

/// Building surface points per step of one solve, fixed during the solve (m).
#[derive(Debug, Clone, PartialEq)]
pub struct WallPoints {
    /// The points of each step 0..N (m).
    pub points: [[Vector3<f64>; MAX_WALLS_PER_STEP]; MAX_HORIZON + 1],
    /// Outward unit normal of the surface at each point (zero: no contact term).
    pub normals: [[Vector3<f64>; MAX_WALLS_PER_STEP]; MAX_HORIZON + 1],
    /// How many entries of `points[k]` are used.
    pub counts: [usize; MAX_HORIZON + 1],
}

/// Everything one solve needs, in fixed-capacity arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct HorizonProblem {
    /// Horizon N.
    pub horizon: usize,
    /// Prediction step Δt (s).
    pub dt_s: f64,
    /// Measured state x_0.
    pub initial: TranslationalState,
    /// Reference position at each step 0..N (m).
    pub reference_position_m: [Vector3<f64>; MAX_HORIZON + 1],
    /// Reference velocity at each step 0..N (m/s).
    pub reference_velocity_mps: [Vector3<f64>; MAX_HORIZON + 1],
    /// Horizontal speed S(x) holds the plan under at each step 0..N (m/s).
    pub speed_limit_mps: [f64; MAX_HORIZON + 1],
    /// The neighbours tracked in this solve.
    pub neighbours: NeighbourTracks,
    /// Building surface points per step, fixed during the solve.
    pub walls: WallPoints,
    /// Altitude band [lo, hi] when active (m).
    pub band: Option<(f64, f64)>,
    /// Weights and limits.
    pub weights: CostWeights,
    /// The braking barriers the plan keeps, with their multipliers (docs/REPLANNER.md §7);
    /// boxed, as they are most of the problem's size (on the heap once, at construction).
    pub barriers: Box<Barriers>,
}

impl HorizonProblem {
    /// An empty problem (no obstacles, zero reference) with these weights.
    pub fn new(horizon: usize, dt_s: f64, weights: CostWeights) -> HorizonProblem {
        HorizonProblem {
            horizon: horizon.min(MAX_HORIZON),
            dt_s,
            initial: TranslationalState::default(),
            reference_position_m: [Vector3::zeros(); MAX_HORIZON + 1],
            reference_velocity_mps: [Vector3::zeros(); MAX_HORIZON + 1],
            speed_limit_mps: [weights.max_speed_mps; MAX_HORIZON + 1],
            neighbours: NeighbourTracks {
                tracks: [[Vector3::zeros(); MAX_HORIZON + 1]; MAX_PROBLEM_NEIGHBOURS],
                count: 0,
                bias_m: [Vector3::zeros(); MAX_PROBLEM_NEIGHBOURS],
                age_s: [0.0; MAX_PROBLEM_NEIGHBOURS],
            },
            walls: WallPoints {
                points: [[Vector3::zeros(); MAX_WALLS_PER_STEP]; MAX_HORIZON + 1],
                normals: [[Vector3::zeros(); MAX_WALLS_PER_STEP]; MAX_HORIZON + 1],
                counts: [0; MAX_HORIZON + 1],
            },
            band: None,
            weights,
            barriers: Box::default(),
        }
    }

    /// Length of the decision vector, 3N.
    pub fn decision_len(&self) -> usize {
        3 * self.horizon
    }

    /// Predicted position of neighbour `j` at step `k`.
    #[inline]
    pub fn neighbour_at(&self, j: usize, k: usize) -> Vector3<f64> {
        self.neighbours.tracks[j][k]
    }

    /// Sets neighbour `j`'s track to Eq. 8's constant-velocity line.
    pub fn set_neighbour(&mut self, j: usize, n: &NeighbourPrediction) {
        let dt = self.dt_s;
        for (k, at) in self.neighbours.tracks[j][..=self.horizon].iter_mut().enumerate() {
            *at = n.position_m + n.velocity_mps * (k as f64 * dt);
        }
    }

    /// Sets neighbour `j`'s track to `position_at(k)` at each step k.
    pub fn set_neighbour_track(&mut self, j: usize, position_at: impl Fn(usize) -> Vector3<f64>) {
        for (k, at) in self.neighbours.tracks[j][..=self.horizon].iter_mut().enumerate() {
            *at = position_at(k);
        }
    }

    /// S(x) + Σ P(x, η) at step k: the state-dependent terms shared by L and F.
    fn obstacle_and_state_cost(&self, k: usize, x: &TranslationalState) -> f64 {
        let w = &self.weights;
        let p = &x.position_m;
        let mut c = cost::state_penalty(p, &x.velocity_mps, self.band, self.speed_limit_mps[k], w);
        for j in 0..self.neighbours.count {
            c += cost::collision_penalty(
                p,
                &self.neighbour_at(j, k),
                &w.vehicle_g,
                w.vehicle_epsilon,
                w.vehicle_gate,
            );
        }
        let m = self.walls.counts[k];
        for (wall, normal) in self.walls.points[k][..m].iter().zip(&self.walls.normals[k][..m]) {
            c += cost::collision_penalty(p, wall, &w.wall_g, w.wall_epsilon, w.wall_gate);
            c += cost::contact_penalty(p, wall, normal, w);
        }
        c
    }

    /// Gradient of [`Self::obstacle_and_state_cost`] w.r.t. position and velocity.
    fn obstacle_and_state_gradient(&self, k: usize, x: &TranslationalState) -> (Vector3<f64>, Vector3<f64>) {
        let w = &self.weights;
        let p = &x.position_m;
        let (mut gp, gv) =
            cost::state_penalty_gradient(p, &x.velocity_mps, self.band, self.speed_limit_mps[k], w);
        for j in 0..self.neighbours.count {
            gp += cost::collision_penalty_gradient(
                p,
                &self.neighbour_at(j, k),
                &w.vehicle_g,
                w.vehicle_epsilon,
                w.vehicle_gate,
            );
        }
        let m = self.walls.counts[k];
        for (wall, normal) in self.walls.points[k][..m].iter().zip(&self.walls.normals[k][..m]) {
            gp += cost::collision_penalty_gradient(p, wall, &w.wall_g, w.wall_epsilon, w.wall_gate);
            gp += cost::contact_penalty_gradient(p, wall, normal, w);
        }
        (gp, gv)
    }

    /// Weight of the tracking term at step k: 1 inside the horizon, terminal_weight at N.
    fn tracking_weight(&self, k: usize) -> f64 {
        if k == self.horizon {
            self.weights.terminal_weight
        } else {
            1.0
        }
    }

    /// Forward rollout of `u` from x_0 into `rollout`.
    pub fn rollout(&self, u: &[f64], rollout: &mut Rollout) {
        rollout.states[0] = self.initial;
        for k in 0..self.horizon {
            rollout.states[k + 1] = model::step(&rollout.states[k], &model::input_at(u, k), self.dt_s);
        }
    }

    /// V(u), Eq. 4, plus the augmented Lagrangian of the barriers when they are on: what the
    /// solvers minimise. Allocation-free, rolls out on the fly.
    pub fn cost(&self, u: &[f64]) -> f64 {
        self.total(u, self.barriers.enabled, None)
    }

    /// [`Self::cost`], keeping the barriers' constraint values in `values` for
    /// [`Self::gradient_with`] at the same inputs. Bit for bit the same cost.
    pub fn cost_recording(&self, u: &[f64], values: &mut ConstraintValues) -> f64 {
        self.total(u, self.barriers.enabled, Some(values))
    }

    /// [`Self::cost_recording`] for a line search that rejects any cost above `limit`: the
    /// evaluation stops, returning infinity, once the steps so far with the least the later
    /// steps can add (`floors`, from [`Self::cost_floors`]) already exceed it. Every cost it
    /// returns that is not infinite is the cost, bit for bit.
    pub fn cost_recording_within(
        &self,
        u: &[f64],
        values: &mut ConstraintValues,
        (limit, floors): (f64, &[f64]),
    ) -> f64 {
        self.total_within(u, self.barriers.enabled, Some(values), Some((limit, floors)))
    }

    /// The least the steps after k can add to the cost, into `floors[k]` (k = 0..=N): every
    /// term of V is nonnegative, and the barriers' augmented terms are bounded below
    /// ([`super::barriers::Barriers::augmented_floor`]).
    pub fn cost_floors(&self, floors: &mut [f64]) {
        let b = &self.barriers;
        let mut after = 0.0;
        for k in (0..=self.horizon).rev() {
            floors[k] = after;
            if b.enabled && k > 0 {
                after += b.augmented_floor(k);
            }
        }
    }

    /// V(u) alone, Eq. 4: the plan's cost as reported.
    pub fn objective(&self, u: &[f64]) -> f64 {
        self.total(u, false, None)
    }

    fn total(&self, u: &[f64], with_barriers: bool, record: Option<&mut ConstraintValues>) -> f64 {
        self.total_within(u, with_barriers, record, None)
    }

    fn total_within(
        &self,
        u: &[f64],
        with_barriers: bool,
        mut record: Option<&mut ConstraintValues>,
        stop: Option<(f64, &[f64])>,
    ) -> f64 {
        let w = &self.weights;
        let mut x = self.initial;
        let mut before = x;
        // The accelerations flown on arriving at x_{k−1} and x_k (the barriers' nodes).
        let mut accel_before = self.barriers.flown_accel_mps2;
        let mut accel_at = accel_before;
        let mut total = 0.0;
        let mut carry = Carry::default();
        for k in 0..=self.horizon {
            if with_barriers && k > 0 {
                let node = |x, accel_mps2| super::barriers::Node { x, accel_mps2 };
                total += self.barriers.augmented(
                    k,
                    node(&before, accel_before),
                    node(&x, accel_at),
                    record.as_deref_mut(),
                    &mut carry,
                );
            }
            total += self.tracking_weight(k)
                * cost::tracking(
                    &x.position_m,
                    &x.velocity_mps,
                    &self.reference_position_m[k],
                    &self.reference_velocity_mps[k],
                    w,
                );
            total += self.obstacle_and_state_cost(k, &x);
            if k < self.horizon {
                let uk = model::input_at(u, k);
                total += cost::effort(&uk, w);
                before = x;
                (accel_before, accel_at) = (accel_at, uk);
                x = model::step(&x, &uk, self.dt_s);
            }
            if let Some((limit, floors)) = stop {
                // Far beyond what the rounding of the remaining sums could take back.
                let least = total + floors[k];
                let margin = 1e-8 * (total.abs() + floors[k].abs() + limit.abs()) + 1e-9;
                if least > limit + margin {
                    return f64::INFINITY;
                }
            }
        }
        total
    }

    /// ∂V/∂u by costates into `gradient` (length 3N); returns V. `rollout` is scratch.
    pub fn gradient(&self, u: &[f64], gradient: &mut [f64], rollout: &mut Rollout) -> f64 {
        self.gradient_only(u, gradient, rollout);
        self.cost(u)
    }

    /// ∂V/∂u by costates into `gradient`, without V: for solvers that already have V at `u`
    /// (the line search's accepted point) or ask for it separately (PANOC), where computing it
    /// again was a third of the solve.
    pub fn gradient_only(&self, u: &[f64], gradient: &mut [f64], rollout: &mut Rollout) {
        self.gradient_with(u, gradient, rollout, None);
    }

    /// [`Self::gradient_only`], with the constraint values `known` that
    /// [`Self::cost_recording`] kept at the same `u` (bit for bit the same gradient).
    pub fn gradient_with(
        &self,
        u: &[f64],
        gradient: &mut [f64],
        rollout: &mut Rollout,
        known: Option<&ConstraintValues>,
    ) {
        self.rollout(u, rollout);
        let w = &self.weights;
        let n = self.horizon;
        rollout.barrier_gradient[..=n].fill((Vector3::zeros(), Vector3::zeros(), Vector3::zeros()));
        if self.barriers.enabled {
            let Rollout {
                states,
                barrier_gradient,
            } = rollout;
            let b = &self.barriers;
            for k in 1..=n {
                let (lo, hi) = barrier_gradient.split_at_mut(k);
                let (before, at) = (b.node(states, u, k - 1), b.node(states, u, k));
                b.add_gradient(k, before, at, known, &mut lo[k - 1], &mut hi[0]);
            }
        }
        let rollout = &*rollout;
        let state_gradient = |k: usize| -> (Vector3<f64>, Vector3<f64>) {
            let x = &rollout.states[k];
            let (bp, bv, _) = rollout.barrier_gradient[k];
            let (tp, tv) = cost::tracking_gradient(
                &x.position_m,
                &x.velocity_mps,
                &self.reference_position_m[k],
                &self.reference_velocity_mps[k],
                w,
            );
            let (sp, sv) = self.obstacle_and_state_gradient(k, x);
            let tw = self.tracking_weight(k);
            (tp * tw + sp + bp, tv * tw + sv + bv)
        };
        // λ_N = F_x(x_N).
        let (mut lp, mut lv) = state_gradient(n);
        for k in (0..n).rev() {
            let uk = model::input_at(u, k);
            // u_k is also the acceleration the barriers count on arriving at x_{k+1}.
            let du = cost::effort_gradient(&uk, w)
                + model::input_sensitivity(&lp, &lv, self.dt_s)
                + rollout.barrier_gradient[k + 1].2;
            gradient[3 * k] = du.x;
            gradient[3 * k + 1] = du.y;
            gradient[3 * k + 2] = du.z;
            if k > 0 {
                // λ_k = L_x(x_k) + f_xᵀ λ_{k+1}.
                let (ap, av) = model::costate_transition(&lp, &lv, self.dt_s);
                let (sp, sv) = state_gradient(k);
                lp = ap + sp;
                lv = av + sv;
            }
        }
    }
}
