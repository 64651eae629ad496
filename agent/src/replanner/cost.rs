//! The terms of the stage cost L (paper Eq. 5) and the collision penalty (Eq. 7), each with its
//! gradient beside it.

use config::scenario::{PenaltyGate, ReplannerSpec, VehicleSpec};
use nalgebra::Vector3;

/// The gated vehicle penalty plans with σ_min times this margin, so that the flown trajectory,
/// which lags the plan by the tracking error, still keeps σ_min.
pub const SIGMA_MIN_PLANNING_FACTOR: f64 = 2.0;

/// The weights and limits of Eq. 5, taken from the scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostWeights {
    /// Q on position error, per axis.
    pub q_position: Vector3<f64>,
    /// Q on velocity error, per axis.
    pub q_velocity: Vector3<f64>,
    /// R on the acceleration command, per axis.
    pub r_accel: Vector3<f64>,
    /// Weight of S(x).
    pub s_weight: f64,
    /// F = terminal_weight × tracking at step N.
    pub terminal_weight: f64,
    /// G of Eq. 7 for vehicles (1/m²).
    pub vehicle_g: Vector3<f64>,
    /// ε of Eq. 7 for vehicles.
    pub vehicle_epsilon: f64,
    /// G of Eq. 7 for walls (1/m²).
    pub wall_g: Vector3<f64>,
    /// ε of Eq. 7 for walls.
    pub wall_epsilon: f64,
    /// When the wall penalty is active: within `wall_influence_m` of a wall.
    pub wall_gate: Gate,
    /// Weight of the contact penalty (1/m²).
    pub contact_weight: f64,
    /// Distance from a wall's surface inside which the contact penalty acts: radius + margin (m).
    pub contact_distance_m: f64,
    /// Gate of the vehicle penalty.
    pub vehicle_gate: Gate,
    /// Horizontal speed limit (m/s).
    pub max_speed_mps: f64,
    /// How much faster than the reference's planned speed the plan may fly (m/s; infinite:
    /// only `max_speed_mps` binds).
    pub catch_up_mps: f64,
    /// Vertical speed limit (m/s).
    pub max_climb_mps: f64,
    /// Vehicle radius: the lowest allowed altitude (m).
    pub radius_m: f64,
    /// Position error beyond which the tracking pull grows linearly (m); 1e6 or more: quadratic.
    ///
    /// Eq. 5's ½(pʳ−p)ᵀQ(pʳ−p) pulls a vehicle that has fallen behind (held back by its
    /// neighbours) in a straight line towards a reference point already around the next
    /// corner, harder the further behind it is; the building penalty of Eq. 7 is bounded, so
    /// that pull eventually wins and cuts the corner through a building. A pseudo-Huber
    /// position term equals the paper's quadratic for small errors and grows only linearly
    /// beyond this distance (3 m in every shipped scenario).
    pub tracking_linear_beyond_m: f64,
}

/// When the collision penalty is active, in the G-metric d² = (x−η)ᵀG(x−η).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gate {
    /// Eq. 7 everywhere.
    Always,
    /// Only while d² < `d2_threshold`; the value and the slope at the threshold are subtracted,
    /// so the gated penalty is continuous, continuously differentiable (no kink for the solvers)
    /// and zero outside.
    Inside {
        /// Threshold of d² (dimensionless).
        d2_threshold: f64,
    },
}

impl CostWeights {
    /// The weights of a scenario. With [`PenaltyGate::SigmaMin`] the vehicle penalty is active
    /// inside the G-ellipsoid whose semi-axis along the weakest G axis is
    /// σ_min × [`SIGMA_MIN_PLANNING_FACTOR`].
    pub fn from_spec(replanner: &ReplannerSpec, vehicles: &VehicleSpec) -> CostWeights {
        let vehicle_g = Vector3::from(replanner.vehicle_g);
        let vehicle_gate = match replanner.gate {
            PenaltyGate::Always => Gate::Always,
            PenaltyGate::SigmaMin => {
                let sigma = replanner.sigma_min_m * SIGMA_MIN_PLANNING_FACTOR;
                Gate::Inside {
                    d2_threshold: sigma * sigma * vehicle_g.min(),
                }
            }
        };
        let wall_g = Vector3::from(replanner.wall_g);
        let reach = replanner.wall_influence_m;
        let wall_gate = Gate::Inside {
            d2_threshold: reach * reach * wall_g.min(),
        };
        CostWeights {
            q_position: Vector3::from(replanner.q_position),
            q_velocity: Vector3::from(replanner.q_velocity),
            r_accel: Vector3::from(replanner.r_accel),
            s_weight: replanner.s_weight,
            terminal_weight: replanner.terminal_weight,
            vehicle_g,
            vehicle_epsilon: replanner.vehicle_epsilon,
            wall_g,
            wall_epsilon: replanner.wall_epsilon,
            wall_gate,
            contact_weight: replanner.contact_weight,
            contact_distance_m: vehicles.radius_m + replanner.contact_margin_m,
            vehicle_gate,
            max_speed_mps: vehicles.max_speed_mps,
            catch_up_mps: replanner.catch_up_mps.unwrap_or(f64::INFINITY),
            max_climb_mps: vehicles.max_climb_mps,
            radius_m: vehicles.radius_m,
            tracking_linear_beyond_m: replanner.tracking_linear_beyond_m,
        }
    }
}

/// ½(vʳ−v)ᵀQ_v(vʳ−v) plus the position term δ²(√(1 + a²/δ²) − 1) with a² = (pʳ−p)ᵀQ_p(pʳ−p),
/// which is ½a² for a ≪ δ (Eq. 5) and linear beyond; δ = `tracking_linear_beyond_m` √q_x
/// (`tracking_linear_beyond_m` ≥ 1e6 is the paper's ½a²).
pub fn tracking(
    p: &Vector3<f64>,
    v: &Vector3<f64>,
    pr: &Vector3<f64>,
    vr: &Vector3<f64>,
    w: &CostWeights,
) -> f64 {
    let ep = p - pr;
    let ev = v - vr;
    let a2 = ep.component_mul(&w.q_position).dot(&ep);
    let d2 = tracking_delta2(w);
    let position = if w.tracking_linear_beyond_m < config::scenario::QUADRATIC_TRACKING_BEYOND_M {
        d2 * ((1.0 + a2 / d2).sqrt() - 1.0)
    } else {
        0.5 * a2
    };
    position + 0.5 * ev.component_mul(&w.q_velocity).dot(&ev)
}

fn tracking_delta2(w: &CostWeights) -> f64 {
    w.tracking_linear_beyond_m * w.tracking_linear_beyond_m * w.q_position.x
}

/// ∂tracking/∂p and ∂tracking/∂v.
pub fn tracking_gradient(
    p: &Vector3<f64>,
    v: &Vector3<f64>,
    pr: &Vector3<f64>,
    vr: &Vector3<f64>,
    w: &CostWeights,
) -> (Vector3<f64>, Vector3<f64>) {
    let ep = p - pr;
    let a2 = ep.component_mul(&w.q_position).dot(&ep);
    let scale = if w.tracking_linear_beyond_m < config::scenario::QUADRATIC_TRACKING_BEYOND_M {
        1.0 / (1.0 + a2 / tracking_delta2(w)).sqrt()
    } else {
        1.0
    };
    (
        ep.component_mul(&w.q_position) * scale,
        (v - vr).component_mul(&w.q_velocity),
    )
}

/// ½uᵀRu.
pub fn effort(u: &Vector3<f64>, w: &CostWeights) -> f64 {
    0.5 * u.component_mul(&w.r_accel).dot(u)
}

/// ∂effort/∂u = R u.
pub fn effort_gradient(u: &Vector3<f64>, w: &CostWeights) -> Vector3<f64> {
    u.component_mul(&w.r_accel)
}

/// ½ max(0, a)²: the smooth one-sided quadratic every S(x) term uses.
fn hinge2(a: f64) -> f64 {
    if a > 0.0 { 0.5 * a * a } else { 0.0 }
}

/// d/da of [`hinge2`].
fn hinge2_slope(a: f64) -> f64 {
    a.max(0.0)
}

/// S(x): s_weight × [horizontal speed over `speed_limit_mps`, climb over max, altitude outside
/// the band (when active), altitude below the vehicle radius], each a one-sided quadratic.
pub fn state_penalty(
    p: &Vector3<f64>,
    v: &Vector3<f64>,
    band: Option<(f64, f64)>,
    speed_limit_mps: f64,
    w: &CostWeights,
) -> f64 {
    let speed = v.xy().norm();
    let mut s = hinge2(speed - speed_limit_mps) + hinge2(v.z.abs() - w.max_climb_mps);
    if let Some((lo, hi)) = band {
        s += hinge2(lo - p.z) + hinge2(p.z - hi);
    }
    s += hinge2(w.radius_m - p.z);
    w.s_weight * s
}

/// ∂S/∂p and ∂S/∂v.
pub fn state_penalty_gradient(
    p: &Vector3<f64>,
    v: &Vector3<f64>,
    band: Option<(f64, f64)>,
    speed_limit_mps: f64,
    w: &CostWeights,
) -> (Vector3<f64>, Vector3<f64>) {
    let mut gp = Vector3::zeros();
    let mut gv = Vector3::zeros();
    let speed = v.xy().norm();
    let over = hinge2_slope(speed - speed_limit_mps);
    if over > 0.0 && speed > 0.0 {
        gv.x += over * v.x / speed;
        gv.y += over * v.y / speed;
    }
    gv.z += hinge2_slope(v.z.abs() - w.max_climb_mps) * v.z.signum();
    if let Some((lo, hi)) = band {
        gp.z += -hinge2_slope(lo - p.z) + hinge2_slope(p.z - hi);
    }
    gp.z -= hinge2_slope(w.radius_m - p.z);
    (gp * w.s_weight, gv * w.s_weight)
}

/// P(x, η) = 1/((x−η)ᵀG(x−η) + ε) of Eq. 7, gated by `gate`.
pub fn collision_penalty(
    p: &Vector3<f64>,
    eta: &Vector3<f64>,
    g: &Vector3<f64>,
    epsilon: f64,
    gate: Gate,
) -> f64 {
    let d = p - eta;
    let d2 = d.component_mul(g).dot(&d);
    match gate {
        Gate::Always => 1.0 / (d2 + epsilon),
        Gate::Inside { d2_threshold: s } => {
            if d2 >= s {
                0.0
            } else {
                let ps = 1.0 / (s + epsilon);
                1.0 / (d2 + epsilon) - ps + (d2 - s) * ps * ps
            }
        }
    }
}

/// ∂P/∂x (position part; P does not depend on velocity).
pub fn collision_penalty_gradient(
    p: &Vector3<f64>,
    eta: &Vector3<f64>,
    g: &Vector3<f64>,
    epsilon: f64,
    gate: Gate,
) -> Vector3<f64> {
    let d = p - eta;
    let gd = d.component_mul(g);
    let d2 = gd.dot(&d);
    let inv = 1.0 / (d2 + epsilon);
    // dP/d(d²), then d(d²)/dp = 2 G d.
    let slope = match gate {
        Gate::Always => -inv * inv,
        Gate::Inside { d2_threshold: s } => {
            if d2 >= s {
                return Vector3::zeros();
            }
            let ps = 1.0 / (s + epsilon);
            -inv * inv + ps * ps
        }
    };
    gd * (2.0 * slope)
}

/// The contact penalty: contact_weight × ½ max(0, contact_distance − n·(x − q))², with q a
/// surface point and n the outward unit normal there (zero: no term).
///
/// Eq. 7 is bounded and its push peaks a quarter metre from the surface point, so a crowd of
/// neighbours (each as strong as a wall) or a far-away reference can push a planned state into
/// a building, and once inside, the nearest surface point no longer says which way is out.
/// This one-sided quadratic grows without bound with the intrusion, acts only within the
/// vehicle radius plus a small margin (zero in open streets and on the 5 m alley's centre
/// line), and measures along the outward normal, so it pushes out even from deep inside.
pub fn contact_penalty(p: &Vector3<f64>, q: &Vector3<f64>, n: &Vector3<f64>, w: &CostWeights) -> f64 {
    if *n == Vector3::zeros() {
        // No normal, no term (rather than a constant that would only inflate the cost).
        return 0.0;
    }
    w.contact_weight * hinge2(w.contact_distance_m - n.dot(&(p - q)))
}

/// ∂/∂x of [`contact_penalty`].
pub fn contact_penalty_gradient(
    p: &Vector3<f64>,
    q: &Vector3<f64>,
    n: &Vector3<f64>,
    w: &CostWeights,
) -> Vector3<f64> {
    -n * (w.contact_weight * hinge2_slope(w.contact_distance_m - n.dot(&(p - q))))
}
