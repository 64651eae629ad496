//! The smallest distance between vehicles over time, and its picture.

use config::Scenario;
use config::events::EventKind;

use super::log::{EventRow, FlightLog};
use crate::chart::{LineChart, ReferenceLine, Series};
use crate::map_plot::team_colour;

/// Minimum pairwise separation at each tick, over the swarm and within each team.
#[derive(Debug, Clone, PartialEq)]
pub struct SeparationCurve {
    /// Tick times (s).
    pub times_s: Vec<f64>,
    /// Smallest centre distance between any two vehicles (m); NaN with fewer than two.
    pub min_m: Vec<f64>,
    /// Per scenario team, the smallest distance between two of its members (m); NaN when
    /// fewer than two reported.
    pub team_min_m: Vec<Vec<f64>>,
}

impl SeparationCurve {
    /// The smallest separation of the run and the time it happened, if any pair was seen.
    pub fn overall_min(&self) -> Option<(f64, f64)> {
        self.times_s
            .iter()
            .zip(&self.min_m)
            .filter(|(_, d)| d.is_finite())
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(t, d)| (*t, *d))
    }
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Computes the separation curve of a flight log (O(n²) pairs per tick).
pub fn separation_curve(log: &FlightLog, scenario: &Scenario) -> SeparationCurve {
    let teams = scenario.teams.len();
    let mut curve = SeparationCurve {
        times_s: Vec::with_capacity(log.ticks.len()),
        min_m: Vec::with_capacity(log.ticks.len()),
        team_min_m: vec![Vec::with_capacity(log.ticks.len()); teams],
    };
    let mut team_of: Vec<Option<usize>> = Vec::new();
    for tick in &log.ticks {
        team_of.clear();
        team_of.extend(
            tick.positions
                .iter()
                .map(|(id, _)| scenario.team_of(*id).map(|(t, _)| t)),
        );
        let mut all = f64::NAN;
        let mut per_team = vec![f64::NAN; teams];
        for (i, (_, a)) in tick.positions.iter().enumerate() {
            for (j, (_, b)) in tick.positions.iter().enumerate().skip(i + 1) {
                let d = distance(*a, *b);
                // f64::min ignores NaN, so the first pair replaces the NaN start.
                all = all.min(d);
                if let (Some(ti), Some(tj)) = (team_of[i], team_of[j])
                    && ti == tj
                {
                    per_team[ti] = per_team[ti].min(d);
                }
            }
        }
        curve.times_s.push(tick.time_s);
        curve.min_m.push(all);
        for (t, d) in per_team.into_iter().enumerate() {
            curve.team_min_m[t].push(d);
        }
    }
    curve
}

/// The tick of closest approach of vehicles `a` and `b` from `from_s` until their distance
/// rises past `release_m` (the end of the encounter): (time (s), midpoint (m), distance (m)).
pub fn closest_approach(
    log: &FlightLog,
    a: u32,
    b: u32,
    from_s: f64,
    release_m: f64,
) -> Option<(f64, [f64; 3], f64)> {
    let mut best: Option<(f64, [f64; 3], f64)> = None;
    for tick in &log.ticks[log.tick_at_or_after(from_s)..] {
        let (Some(pa), Some(pb)) = (tick.position(a), tick.position(b)) else {
            continue;
        };
        let d = distance(pa, pb);
        if best.is_some() && d > release_m {
            break;
        }
        if best.is_none_or(|(_, _, bd)| d < bd) {
            let mid = [
                (pa[0] + pb[0]) / 2.0,
                (pa[1] + pb[1]) / 2.0,
                (pa[2] + pb[2]) / 2.0,
            ];
            best = Some((tick.time_s, mid, d));
        }
    }
    best
}

/// Colour of the swarm's minimum-separation line.
const SWARM_COLOUR: &str = "#222222";
/// Colour of the σ_min line.
pub const SIGMA_COLOUR: &str = "#ff7f0e";
/// Colour of the collision-distance line.
pub const COLLISION_COLOUR: &str = "#d62728";

/// Minimum separation against time: the swarm's (bold), each team's (faint), σ_min, the
/// collision distance, and the conflict and collision events at their trigger distance.
pub fn separation_svg(curve: &SeparationCurve, scenario: &Scenario, events: &[EventRow]) -> String {
    let headline = match curve.overall_min() {
        Some((t, d)) => format!("minimum {d:.2} m at {t:.2} s"),
        None => "no two vehicles seen".to_string(),
    };
    let mut chart = LineChart::new(
        &format!(
            "{} — minimum separation between vehicles ({headline})",
            scenario.name
        ),
        "time (s)",
        "separation (m)",
    );
    chart.y_from_zero = true;
    // The swarm's line sets the scale; a team spread over the town would flatten it.
    let swarm_max = curve
        .min_m
        .iter()
        .copied()
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max);
    chart.y_max = Some((swarm_max.max(scenario.replanner.sigma_min_m) * 1.15).max(1.0));
    for (t, team) in scenario.teams.iter().enumerate() {
        let points = curve
            .times_s
            .iter()
            .copied()
            .zip(curve.team_min_m[t].iter().copied())
            .collect();
        let mut s = Series::line(&format!("within team {}", team.name), team_colour(t), points);
        s.stroke_width = 1.2;
        s.opacity = 0.45;
        chart.series.push(s);
    }
    let swarm = curve
        .times_s
        .iter()
        .copied()
        .zip(curve.min_m.iter().copied())
        .collect();
    let mut s = Series::line("whole swarm", SWARM_COLOUR, swarm);
    s.stroke_width = 2.0;
    chart.series.push(s);
    for (kind, label, colour) in [
        (EventKind::Conflict, "conflict event (< σ_min)", SIGMA_COLOUR),
        (EventKind::VehicleCollision, "collision event", COLLISION_COLOUR),
    ] {
        let points: Vec<(f64, f64)> = events
            .iter()
            .filter(|e| e.kind == kind.as_str())
            .filter_map(|e| e.value_m.map(|d| (e.time_s, d)))
            .collect();
        if !points.is_empty() {
            let mut s = Series::line(label, colour, points);
            s.stroke_width = 0.0;
            s.markers = true;
            chart.series.push(s);
        }
    }
    let sigma = scenario.replanner.sigma_min_m;
    let collision = 2.0 * scenario.vehicles.radius_m;
    chart.references.push(ReferenceLine {
        label: format!("σ_min = {sigma:.1} m (conflict)"),
        y: sigma,
        colour: SIGMA_COLOUR.into(),
    });
    chart.references.push(ReferenceLine {
        label: format!("2 × radius = {collision:.1} m (collision)"),
        y: collision,
        colour: COLLISION_COLOUR.into(),
    });
    chart.render()
}
