//! The neighbours a solve plans around: the nearest heard, each predicted over the horizon
//! and displaced by the pass-right tie-breaker.

use nalgebra::Vector3;

use super::model::TranslationalState;
use super::problem::{HorizonProblem, MAX_PROBLEM_NEIGHBOURS, NeighbourPrediction};
use crate::neighbours::{Neighbour, NeighbourTable};

/// The pass-right tie-breaker of the replanner (`[replanner]` `pass_right_bias_m`,
/// `pass_right_sight_mps`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassRight {
    /// How far each neighbour's track is displaced to the left of [`Self::direction`] (m).
    pub bias_m: f64,
    /// Weight of the line of sight to the neighbour in that direction (m/s).
    pub sight_mps: f64,
}

impl PassRight {
    /// The horizontal direction the bias is taken to the left of, for a vehicle at `own` and
    /// a neighbour at `q` moving at `vq`: the relative velocity plus `sight_mps` along the
    /// line of sight. Both terms change sign from one vehicle of a pair to the other, so each
    /// passes the other on its own right, even stopped face to face.
    pub fn direction(&self, own: &TranslationalState, q: &Vector3<f64>, vq: &Vector3<f64>) -> Vector3<f64> {
        let level = |v: Vector3<f64>| Vector3::new(v.x, v.y, 0.0);
        let rel = level(own.velocity_mps - vq);
        let sight = level(q - own.position_m);
        let sight_h = sight.norm();
        if self.sight_mps == 0.0 || sight_h < 1e-6 {
            return rel;
        }
        rel + sight * (self.sight_mps / sight_h)
    }
}

/// The nearest live neighbours within range, each predicted over the horizon from `time_s`
/// (along its shared intent where the table uses one, else Eq. 8) and displaced by the
/// pass-right bias.
pub(super) fn select_neighbours(
    pr: &mut HorizonProblem,
    time_s: f64,
    own: &TranslationalState,
    table: &NeighbourTable,
    range_m: f64,
    pass_right: PassRight,
) {
    let own_m = own.position_m;
    let mut dists = [f64::INFINITY; MAX_PROBLEM_NEIGHBOURS];
    let mut chosen: [Option<&Neighbour>; MAX_PROBLEM_NEIGHBOURS] = [None; MAX_PROBLEM_NEIGHBOURS];
    let mut count = 0;
    for nb in table.iter() {
        if nb.age_s(time_s) > table.expiry_s {
            continue;
        }
        let d = (nb.predicted_position_m(time_s) - own_m).norm();
        if d > range_m {
            continue;
        }
        let mut i = count;
        if i == MAX_PROBLEM_NEIGHBOURS {
            if d >= dists[MAX_PROBLEM_NEIGHBOURS - 1] {
                continue;
            }
            i = MAX_PROBLEM_NEIGHBOURS - 1;
        } else {
            count += 1;
        }
        while i > 0 && dists[i - 1] > d {
            dists[i] = dists[i - 1];
            chosen[i] = chosen[i - 1];
            i -= 1;
        }
        dists[i] = d;
        chosen[i] = Some(nb);
    }
    let dt = pr.dt_s;
    for (j, nb) in chosen[..count].iter().flatten().enumerate() {
        let p = nb.predicted_position_m(time_s);
        let rel = pass_right.direction(own, &p, &nb.velocity_mps);
        let rel_h = rel.xy().norm();
        let left = if rel_h > 1e-6 {
            Vector3::new(-rel.y, rel.x, 0.0) / rel_h
        } else {
            Vector3::zeros()
        };
        let bias = left * pass_right.bias_m;
        pr.neighbours.bias_m[j] = bias;
        pr.neighbours.age_s[j] = nb.age_s(time_s).max(0.0);
        if nb.has_intent() {
            // Where its plan says it will be at each step, not where its velocity would take it.
            pr.set_neighbour_track(j, |k| nb.predicted_position_m(time_s + k as f64 * dt) + bias);
        } else {
            pr.set_neighbour(
                j,
                &NeighbourPrediction {
                    position_m: p + bias,
                    velocity_mps: nb.velocity_mps,
                },
            );
        }
    }
    pr.neighbours.count = count;
}
