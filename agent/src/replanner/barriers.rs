//! The safety filter's braking barriers as constraints of the horizon problem, and the
//! augmented Lagrangian terms that enforce them (docs/REPLANNER.md §7).
//!
//! Each guarded surface of step k (the ground, the band's floor and ceiling, the nearest wall
//! points) is a plane with outward normal n and the filter's barrier
//!
//! ```text
//! h(x, a) = n·p − c + τ v_n + ½ τ² a_t − max(0, −v_n')² / (2 a_b),
//! v_n = n·v,  a_t = min(0, n·a),  v_n' = v_n + τ a_t,
//! ```
//!
//! the clearance left when the acceleration a flown on arriving at x goes on towards the
//! surface for the reaction lag τ and the vehicle then stops at the braking acceleration a_b
//! (`agent/src/safety.rs`). On arriving at x_k the vehicle flies u_{k−1}, the input of the
//! step that led there (at x_0: the acceleration measured by the filter), so a plan that
//! accelerates towards a wall pays for the lag as the filter will. The ground and the walls
//! count a (the filter guards them); the band's planes, which only the plan keeps, do not.
//! min(0, ·) is smoothed from below, so the plan's h never exceeds the filter's. The plan
//! keeps the discrete-time control barrier condition of each plane of step k,
//!
//! ```text
//! g_k = h(x_k, u_{k−1}) − (1 − α Δt) h(x_{k−1}, u_{k−2}) ≥ 0,
//! ```
//!
//! the filter's ḣ ≥ −α h over one prediction step: a plan that keeps it asks the filter for
//! nothing. A plane the measured state already violates (h(x_0) < 0) gets α = 0: the plan may
//! not make it worse, and recovers as fast as the rest of the cost wants.
//!
//! The augmented Lagrangian of the constraints, with multipliers μ ≥ 0 and penalty ρ, adds
//! Σ (ρ/2)[max(0, μ/ρ − g)² − (μ/ρ)²] to V; between inner solves μ ← max(0, μ − ρ g).

use nalgebra::Vector3;

use super::model::{self, MAX_HORIZON, TranslationalState};
use super::problem::{MAX_PROBLEM_NEIGHBOURS, MAX_WALLS_PER_STEP};

mod neighbour;

pub use neighbour::NeighbourBarrier;

/// Vertical gap beyond the collision distance and margin inside which a neighbour's cylinder is
/// guarded (m), by the plan and the safety filter: room for a climb or descent at the climb
/// limit to be met by a horizontal push.
pub const VERTICAL_OVERLAP_M: f64 = 2.0;

/// Planes per horizon step: the ground, the band's floor and ceiling, and the walls.
pub const MAX_BARRIERS_PER_STEP: usize = MAX_WALLS_PER_STEP + 3;

/// One guarded plane of a horizon step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Barrier {
    /// Outward unit normal.
    pub normal: Vector3<f64>,
    /// n·p at which the clearance is zero (m).
    pub offset_m: f64,
    /// Braking acceleration assumed along n (m/s²).
    pub braking_mps2: f64,
    /// 1 − α Δt, or 1 for a plane the measured state violates.
    pub keep: f64,
    /// Whether the flown acceleration counts (the filter's surfaces) or not (the band).
    pub counts_acceleration: bool,
    /// τ Δt (s²): the filter's rate of h moves the lagged point at v + τ a_t, so over a step
    /// its condition asks τ Δt a_t more than the change of h (zero for the band).
    pub lead_s2: f64,
}

/// Width of the smoothing of min(0, n·a) (m/s²): below the filter's value by at most half of it.
const TOWARD_SMOOTHING_MPS2: f64 = 0.2;

/// A smooth lower bound of min(0, x) and its slope.
#[inline]
fn toward(x: f64) -> (f64, f64) {
    let root = (x * x + TOWARD_SMOOTHING_MPS2 * TOWARD_SMOOTHING_MPS2).sqrt();
    (0.5 * (x - root), 0.5 * (1.0 - x / root))
}

/// A state with the acceleration flown on arriving at it: one node of the barrier chain.
#[derive(Debug, Clone, Copy)]
pub struct Node<'a> {
    /// The state.
    pub x: &'a TranslationalState,
    /// The acceleration flown on arriving at it (m/s²).
    pub accel_mps2: Vector3<f64>,
}

/// ∂h/∂p, ∂h/∂v and ∂h/∂a of one barrier at one node.
pub type NodeGradient = (Vector3<f64>, Vector3<f64>, Vector3<f64>);

impl Barrier {
    /// n·a as the barrier counts it (smoothed min(0, ·)) with its slope, or nothing.
    #[inline]
    fn toward(&self, a: &Vector3<f64>) -> (f64, f64) {
        if self.counts_acceleration {
            toward(self.normal.dot(a))
        } else {
            (0.0, 0.0)
        }
    }

    /// h(x, a) of this plane with reaction lag `lag_s`.
    #[inline]
    pub fn value(&self, node: Node<'_>, lag_s: f64) -> f64 {
        self.value_toward(node, lag_s, self.toward(&node.accel_mps2).0)
    }

    /// [`Self::value`], given the node's a_t (n·a as the barrier counts it).
    #[inline]
    fn value_toward(&self, node: Node<'_>, lag_s: f64, a_t: f64) -> f64 {
        let vn = self.normal.dot(&node.x.velocity_mps);
        let closing = (-(vn + lag_s * a_t)).max(0.0);
        self.normal.dot(&node.x.position_m) - self.offset_m + lag_s * vn + 0.5 * lag_s * lag_s * a_t
            - closing * closing / (2.0 * self.braking_mps2)
    }

    /// ∂h/∂p, ∂h/∂v and ∂h/∂a.
    #[inline]
    pub fn gradient(&self, node: Node<'_>, lag_s: f64) -> NodeGradient {
        self.gradient_toward(node, lag_s, self.toward(&node.accel_mps2))
    }

    /// [`Self::gradient`], given the node's a_t and its slope.
    #[inline]
    fn gradient_toward(&self, node: Node<'_>, lag_s: f64, (a_t, slope): (f64, f64)) -> NodeGradient {
        let vn = self.normal.dot(&node.x.velocity_mps);
        let closing = (-(vn + lag_s * a_t)).max(0.0);
        let dh_da_t = 0.5 * lag_s * lag_s + lag_s * closing / self.braking_mps2;
        (
            self.normal,
            self.normal * (lag_s + closing / self.braking_mps2),
            self.normal * (dh_da_t * slope),
        )
    }

    /// g_k of this plane for the nodes of steps k − 1 and k.
    #[inline]
    pub fn constraint(&self, before: Node<'_>, at: Node<'_>, lag_s: f64) -> f64 {
        self.constraint_of(self.value(before, lag_s), self.value(at, lag_s), at)
    }

    /// g_k from h at the nodes of steps k − 1 and k, with the node of step k.
    #[inline]
    pub fn constraint_of(&self, h_before: f64, h_at: f64, at: Node<'_>) -> f64 {
        self.constraint_toward(h_before, h_at, self.toward(&at.accel_mps2).0)
    }

    /// [`Self::constraint_of`], given step k's a_t.
    #[inline]
    fn constraint_toward(&self, h_before: f64, h_at: f64, a_t: f64) -> f64 {
        h_at - self.keep * h_before + self.lead_s2 * a_t
    }

    /// Whether `other` has the same h at every node, bit for bit: the same plane, braking
    /// and lag term (the class-K rate and the lead may differ).
    pub fn same_value_as(&self, other: &Barrier) -> bool {
        // Field by field: an array comparison becomes a call to memcmp.
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        let (n, m) = (&self.normal, &other.normal);
        same(n.x, m.x)
            && same(n.y, m.y)
            && same(n.z, m.z)
            && same(self.offset_m, other.offset_m)
            && same(self.braking_mps2, other.braking_mps2)
            && self.counts_acceleration == other.counts_acceleration
    }

    /// ∂g_k/∂ of the node of step k (∂/∂ of step k − 1 is −keep × [`Self::gradient`]).
    #[inline]
    pub fn constraint_gradient_at(&self, at: Node<'_>, lag_s: f64) -> NodeGradient {
        let toward = self.toward(&at.accel_mps2);
        let (gp, gv, ga) = self.gradient_toward(at, lag_s, toward);
        (gp, gv, ga + self.normal * (self.lead_s2 * toward.1))
    }
}

/// First penalty ρ of a solve (1/m²: a metre of violation costs as much as S(x)'s weight).
pub const INITIAL_PENALTY: f64 = 100.0;

/// Largest penalty: beyond it the inner problem is too stiff to converge within the cap.
pub const MAX_PENALTY: f64 = 1.0e5;

/// Penalty growth when an outer step did not shrink the residual to a quarter.
pub const PENALTY_GROWTH: f64 = 10.0;

/// Largest multiplier (keeps an infeasible plane from running away).
const MAX_MULTIPLIER: f64 = 1.0e6;

/// [`Barriers::neighbour_ids`] or [`Barriers::plane_ids`] of a barrier that shares nothing
/// with its neighbours' steps.
pub const UNSHARED: u8 = u8::MAX;

/// h at x_k of each barrier of step k, carried by a cost evaluation from step k to step
/// k + 1 (where it is h at the step's first node).
#[derive(Debug, Clone, Copy)]
pub struct Carry {
    /// h of each of the problem's neighbours, and the step it was computed for.
    neighbour_h: [f64; MAX_PROBLEM_NEIGHBOURS],
    neighbour_step: [usize; MAX_PROBLEM_NEIGHBOURS],
    /// h of each plane of the last two steps, step k in `plane_h[k % 2]`.
    plane_h: [[f64; MAX_BARRIERS_PER_STEP]; 2],
    /// The last step whose planes' h are in `plane_h`.
    plane_step: usize,
}

impl Default for Carry {
    fn default() -> Carry {
        Carry {
            neighbour_h: [0.0; MAX_PROBLEM_NEIGHBOURS],
            neighbour_step: [usize::MAX; MAX_PROBLEM_NEIGHBOURS],
            plane_h: [[0.0; MAX_BARRIERS_PER_STEP]; 2],
            plane_step: usize::MAX,
        }
    }
}

/// The constraint values g of every step of a problem at one input sequence, kept by a cost
/// evaluation so that the gradient at the same inputs (PANOC asks for both at every
/// candidate) does not compute them again.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintValues {
    /// g of each plane of step k.
    pub planes: [[f64; MAX_BARRIERS_PER_STEP]; MAX_HORIZON + 1],
    /// g of each neighbour barrier of step k.
    pub neighbours: [[f64; MAX_PROBLEM_NEIGHBOURS]; MAX_HORIZON + 1],
}

impl Default for ConstraintValues {
    fn default() -> ConstraintValues {
        ConstraintValues {
            planes: [[0.0; MAX_BARRIERS_PER_STEP]; MAX_HORIZON + 1],
            neighbours: [[0.0; MAX_PROBLEM_NEIGHBOURS]; MAX_HORIZON + 1],
        }
    }
}

/// μ/ρ, without the division for the slack constraints' μ = 0 (μ itself is then μ/ρ, bit
/// for bit: ρ > 0).
#[inline]
fn multiplier_ratio(mu: f64, rho: f64) -> f64 {
    if mu == 0.0 { mu } else { mu / rho }
}

/// The barrier constraints of one problem with their multipliers.
#[derive(Debug, Clone, PartialEq)]
pub struct Barriers {
    /// Whether the problem has barrier constraints at all (`constraints = "penalties"`: no).
    pub enabled: bool,
    /// Reaction lag τ (s).
    pub lag_s: f64,
    /// Planes of step k, guarding the pair (k − 1, k); entry 0 unused.
    pub planes: [[Barrier; MAX_BARRIERS_PER_STEP]; MAX_HORIZON + 1],
    /// How many entries of `planes[k]` are used.
    pub counts: [usize; MAX_HORIZON + 1],
    /// Which plane of step k − 1 has the same h as each plane of step k (the ground and the
    /// band always, a wall of the same face), or [`UNSHARED`]: the cost then computes h at
    /// x_{k−1} once. A hint only, checked with [`Barrier::same_value_as`] where it is used.
    pub plane_ids: [[u8; MAX_BARRIERS_PER_STEP]; MAX_HORIZON + 1],
    /// Multiplier μ of each plane.
    pub multipliers: [[f64; MAX_BARRIERS_PER_STEP]; MAX_HORIZON + 1],
    /// Neighbour barriers of step k; entry 0 unused.
    pub neighbours: [[NeighbourBarrier; MAX_PROBLEM_NEIGHBOURS]; MAX_HORIZON + 1],
    /// How many entries of `neighbours[k]` are used.
    pub neighbour_counts: [usize; MAX_HORIZON + 1],
    /// Which of the problem's neighbours each barrier of step k guards, or [`UNSHARED`]. Two
    /// barriers of consecutive steps with one id must hold the same node between them (the
    /// same track, velocity, coast and bounds, as the replanner's guard builds them): the
    /// cost then computes h at x_{k−1} once.
    pub neighbour_ids: [[u8; MAX_PROBLEM_NEIGHBOURS]; MAX_HORIZON + 1],
    /// Multiplier μ of each neighbour barrier.
    pub neighbour_multipliers: [[f64; MAX_PROBLEM_NEIGHBOURS]; MAX_HORIZON + 1],
    /// Penalty ρ.
    pub penalty: f64,
    /// The acceleration flown at the solve's start, measured by the safety filter (m/s²).
    pub flown_accel_mps2: Vector3<f64>,
}

impl Default for Barriers {
    fn default() -> Barriers {
        Barriers {
            enabled: false,
            lag_s: 0.0,
            planes: [[Barrier::default(); MAX_BARRIERS_PER_STEP]; MAX_HORIZON + 1],
            counts: [0; MAX_HORIZON + 1],
            plane_ids: [[UNSHARED; MAX_BARRIERS_PER_STEP]; MAX_HORIZON + 1],
            multipliers: [[0.0; MAX_BARRIERS_PER_STEP]; MAX_HORIZON + 1],
            neighbours: [[NeighbourBarrier::default(); MAX_PROBLEM_NEIGHBOURS]; MAX_HORIZON + 1],
            neighbour_counts: [0; MAX_HORIZON + 1],
            neighbour_ids: [[UNSHARED; MAX_PROBLEM_NEIGHBOURS]; MAX_HORIZON + 1],
            neighbour_multipliers: [[0.0; MAX_PROBLEM_NEIGHBOURS]; MAX_HORIZON + 1],
            penalty: INITIAL_PENALTY,
            flown_accel_mps2: Vector3::zeros(),
        }
    }
}

impl Barriers {
    /// Whether any plane is guarded.
    pub fn any(&self) -> bool {
        self.enabled && (self.counts.iter().any(|&c| c > 0) || self.neighbour_counts.iter().any(|&c| c > 0))
    }

    /// Node k of the states `states` planned with the inputs `u`: x_k with u_{k−1}, or with the
    /// measured acceleration at k = 0.
    #[inline]
    pub fn node<'a>(&self, states: &'a [TranslationalState], u: &[f64], k: usize) -> Node<'a> {
        Node {
            x: &states[k],
            accel_mps2: if k == 0 {
                self.flown_accel_mps2
            } else {
                model::input_at(u, k - 1)
            },
        }
    }

    /// The augmented Lagrangian term of step k given the nodes of steps k − 1 and k; with
    /// `record`, each constraint value g is kept there for the gradient at the same inputs.
    /// Called for k = 1, 2, … in turn with one `carry`, it computes h at a node once for
    /// each neighbour and for each plane shared by consecutive steps.
    #[inline]
    pub fn augmented(
        &self,
        k: usize,
        before: Node<'_>,
        at: Node<'_>,
        mut record: Option<&mut ConstraintValues>,
        carry: &mut Carry,
    ) -> f64 {
        let rho = self.penalty;
        let term = |g: f64, mu: f64| {
            let ratio = multiplier_ratio(mu, rho);
            let shifted = (ratio - g).max(0.0);
            0.5 * rho * (shifted * shifted - ratio * ratio)
        };
        let mut total = 0.0;
        let carried = carry.plane_step.wrapping_add(1) == k;
        let [even, odd] = &mut carry.plane_h;
        let (h_last, h_now) = if k.is_multiple_of(2) {
            (&*odd, even)
        } else {
            (&*even, odd)
        };
        let planes = self.planes[k][..self.counts[k]].iter().zip(&self.multipliers[k]);
        for (j, (b, &mu)) in planes.enumerate() {
            // a_t at step k serves both h there and the condition's lead term.
            let a_t = b.toward(&at.accel_mps2).0;
            let h_at = b.value_toward(at, self.lag_s, a_t);
            let id = usize::from(self.plane_ids[k][j]);
            let shared = carried && id < self.counts[k - 1] && b.same_value_as(&self.planes[k - 1][id]);
            let h_before = if shared {
                h_last[id]
            } else {
                b.value(before, self.lag_s)
            };
            h_now[j] = h_at;
            let g = b.constraint_toward(h_before, h_at, a_t);
            if let Some(r) = record.as_deref_mut() {
                r.planes[k][j] = g;
            }
            total += term(g, mu);
        }
        carry.plane_step = k;
        let m = self.neighbour_counts[k];
        for (j, (b, &mu)) in self.neighbours[k][..m]
            .iter()
            .zip(&self.neighbour_multipliers[k])
            .enumerate()
        {
            let id = usize::from(self.neighbour_ids[k][j]);
            let h_at = b.value(at.x, 1, self.lag_s);
            let h_before = match carry.neighbour_step.get(id) {
                Some(&step) if step.wrapping_add(1) == k => carry.neighbour_h[id],
                _ => b.value(before.x, 0, self.lag_s),
            };
            if id < MAX_PROBLEM_NEIGHBOURS {
                (carry.neighbour_h[id], carry.neighbour_step[id]) = (h_at, k);
            }
            let g = b.constraint_of(h_before, h_at);
            if let Some(r) = record.as_deref_mut() {
                r.neighbours[k][j] = g;
            }
            total += term(g, mu);
        }
        total
    }

    /// The least [`Self::augmented`] can be at step k, whatever the nodes: each constraint's
    /// term ½ρ[max(0, μ/ρ − g)² − (μ/ρ)²] is at least −½ρ(μ/ρ)².
    pub fn augmented_floor(&self, k: usize) -> f64 {
        let rho = self.penalty;
        let floor = |mu: &f64| {
            let ratio = multiplier_ratio(*mu, rho);
            -0.5 * rho * ratio * ratio
        };
        let m = self.neighbour_counts[k];
        self.multipliers[k][..self.counts[k]]
            .iter()
            .map(floor)
            .sum::<f64>()
            + self.neighbour_multipliers[k][..m].iter().map(floor).sum::<f64>()
    }

    /// Adds the gradient of the augmented term of step k to the node gradients (∂/∂p, ∂/∂v,
    /// ∂/∂a) of steps k − 1 (`before`) and k (`at`); `known` holds the constraint values at
    /// these nodes where a cost evaluation at the same inputs recorded them.
    pub fn add_gradient(
        &self,
        k: usize,
        before: Node<'_>,
        at: Node<'_>,
        known: Option<&ConstraintValues>,
        grad_before: &mut NodeGradient,
        grad_at: &mut NodeGradient,
    ) {
        let rho = self.penalty;
        // d/dg of a term is −ρ max(0, μ/ρ − g); g = h(at) − keep h(before).
        let mut add = |g: f64, mu: f64, keep: f64, at_grad: NodeGradient, before_grad: NodeGradient| {
            let slope = -rho * (multiplier_ratio(mu, rho) - g).max(0.0);
            grad_at.0 += at_grad.0 * slope;
            grad_at.1 += at_grad.1 * slope;
            grad_at.2 += at_grad.2 * slope;
            grad_before.0 -= before_grad.0 * (slope * keep);
            grad_before.1 -= before_grad.1 * (slope * keep);
            grad_before.2 -= before_grad.2 * (slope * keep);
        };
        let no_accel = |(p, v): (Vector3<f64>, Vector3<f64>)| (p, v, Vector3::zeros());
        let planes = self.planes[k][..self.counts[k]].iter().zip(&self.multipliers[k]);
        for (j, (b, &mu)) in planes.enumerate() {
            let g = known.map_or_else(|| b.constraint(before, at, self.lag_s), |v| v.planes[k][j]);
            if g < multiplier_ratio(mu, rho) {
                add(
                    g,
                    mu,
                    b.keep,
                    b.constraint_gradient_at(at, self.lag_s),
                    b.gradient(before, self.lag_s),
                );
            }
        }
        let m = self.neighbour_counts[k];
        for (j, (b, &mu)) in self.neighbours[k][..m]
            .iter()
            .zip(&self.neighbour_multipliers[k])
            .enumerate()
        {
            let g = known.map_or_else(
                || b.constraint(before.x, at.x, self.lag_s),
                |v| v.neighbours[k][j],
            );
            if g < multiplier_ratio(mu, rho) {
                add(
                    g,
                    mu,
                    b.keep,
                    no_accel(b.gradient(at.x, 1, self.lag_s)),
                    no_accel(b.gradient(before.x, 0, self.lag_s)),
                );
            }
        }
    }

    /// The residual of the states `states[0..=n]` planned with the inputs `u` under the current
    /// multipliers, max |min(g, μ/ρ)| (zero: feasible and complementary), then the multiplier
    /// update μ ← max(0, μ − ρ g). Returns the residual and the largest violation max(0, −g) (m).
    pub fn update(&mut self, states: &[TranslationalState], u: &[f64]) -> (f64, f64) {
        let rho = self.penalty;
        let mut residual: f64 = 0.0;
        let mut violation: f64 = 0.0;
        let mut settle = |g: f64, mu: &mut f64| {
            residual = residual.max(g.min(multiplier_ratio(*mu, rho)).abs());
            violation = violation.max(-g);
            *mu = (*mu - rho * g).clamp(0.0, MAX_MULTIPLIER);
        };
        for k in 1..states.len() {
            let (before, at) = (self.node(states, u, k - 1), self.node(states, u, k));
            for j in 0..self.counts[k] {
                let g = self.planes[k][j].constraint(before, at, self.lag_s);
                settle(g, &mut self.multipliers[k][j]);
            }
            for j in 0..self.neighbour_counts[k] {
                let g = self.neighbours[k][j].constraint(before.x, at.x, self.lag_s);
                settle(g, &mut self.neighbour_multipliers[k][j]);
            }
        }
        (residual, violation)
    }

    /// Moves the multipliers `shift` steps earlier (the warm start of the next solve), zeroing
    /// the tail, and restarts the penalty.
    pub fn shift(&mut self, shift: usize, horizon: usize) {
        for k in 1..=horizon {
            let src = k + shift;
            (self.multipliers[k], self.neighbour_multipliers[k]) = if src <= horizon {
                (self.multipliers[src], self.neighbour_multipliers[src])
            } else {
                ([0.0; MAX_BARRIERS_PER_STEP], [0.0; MAX_PROBLEM_NEIGHBOURS])
            };
        }
        self.penalty = INITIAL_PENALTY;
    }
}
