//! The static 3D scene of `flight.mcap` as `foxglove.SceneUpdate` JSON: buildings, cells,
//! bounds and planned references (`/scene/map`), and the vehicles' bodies (`/scene/vehicles`).

use config::{Map, ReferencePath, Scenario};
use serde_json::json;

use super::foxglove::Quaternion;
use super::recording::{WORLD_FRAME, vehicle_frame};

/// Team colours as RGB in 0..1 (the run pictures' palette).
const TEAM_RGB: [[f64; 3]; 6] = [
    [0.122, 0.467, 0.706],
    [1.0, 0.498, 0.055],
    [0.173, 0.627, 0.173],
    [0.580, 0.404, 0.741],
    [0.549, 0.337, 0.294],
    [0.890, 0.467, 0.761],
];

fn colour(rgb: [f64; 3], a: f64) -> serde_json::Value {
    json!({"r": rgb[0], "g": rgb[1], "b": rgb[2], "a": a})
}

fn point(x: f64, y: f64, z: f64) -> serde_json::Value {
    json!({"x": x, "y": y, "z": z})
}

fn identity_pose() -> serde_json::Value {
    json!({"position": point(0.0, 0.0, 0.0), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
}

/// A `foxglove.LinePrimitive` (0 strip, 1 loop) of one colour, every required field set.
fn line(
    kind: u8,
    thickness: f64,
    points: Vec<serde_json::Value>,
    color: serde_json::Value,
) -> serde_json::Value {
    json!({"type": kind, "pose": identity_pose(), "thickness": thickness, "scale_invariant": false,
        "points": points, "color": color, "colors": [], "indices": []})
}

fn entity(id: &str, frame: &str, locked: bool) -> serde_json::Value {
    json!({
        "timestamp": {"sec": 0, "nsec": 0}, "frame_id": frame, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": locked, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": []
    })
}

/// The buildings (walls as triangles, roof as a fan when the footprint is convex, its outline
/// always), the cells (outlines; a team's designated cells filled in its colour), the map's
/// bounds and each vehicle's planned reference.
pub(super) fn map_scene(s: &Scenario, map: &Map, references: &[Option<ReferencePath>]) -> serde_json::Value {
    let mut entities = building_entities(map);
    let g = &s.cells;
    let mut cells = entity("cells", WORLD_FRAME, false);
    let mut outlines = Vec::new();
    for cell in 1..=g.count() {
        let Some(c) = g.center_m(cell) else { continue };
        let h = g.size_m / 2.0;
        let square: Vec<_> = [[-h, -h], [h, -h], [h, h], [-h, h]]
            .iter()
            .map(|d| point(c[0] + d[0], c[1] + d[1], 0.05))
            .collect();
        outlines.push(line(1, 0.1, square, colour([0.5, 0.5, 0.5], 0.6)));
    }
    let mut designated = Vec::new();
    for (t, team) in s.teams.iter().enumerate() {
        for &cell in &team.cells {
            let Some(c) = g.center_m(cell) else { continue };
            designated.push(json!({"pose": {"position": point(c[0], c[1], 0.05), "orientation": Quaternion::IDENTITY},
                "size": point(g.size_m * 0.9, g.size_m * 0.9, 0.1), "color": colour(TEAM_RGB[t % TEAM_RGB.len()], 0.35)}));
        }
    }
    cells["lines"] = json!(outlines);
    cells["cubes"] = json!(designated);
    entities.push(cells);
    let (lo, hi) = (s.map.min_m, s.map.max_m);
    let mut bounds = entity("bounds", WORLD_FRAME, false);
    let corners: Vec<_> = [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]
        .iter()
        .map(|c| point(c[0], c[1], 0.0))
        .collect();
    bounds["lines"] = json!([line(1, 0.3, corners, colour([0.0, 0.0, 0.0], 0.8))]);
    entities.push(bounds);
    for (id, r) in references.iter().enumerate() {
        let Some(r) = r else { continue };
        let team = s.team_of(id as u32).map_or(0, |(t, _)| t);
        let mut e = entity(&format!("plan/{id}"), WORLD_FRAME, false);
        // A point every second keeps the strip light; the reference is smooth between them.
        let every = ((1.0 / r.step_s).round() as usize).max(1);
        let mut pts: Vec<_> = r
            .positions_m
            .iter()
            .step_by(every)
            .map(|p| point(p[0], p[1], p[2]))
            .collect();
        if let Some(last) = r.positions_m.last() {
            pts.push(point(last[0], last[1], last[2]));
        }
        e["lines"] = json!([line(0, 0.2, pts, colour(TEAM_RGB[team % TEAM_RGB.len()], 0.5))]);
        entities.push(e);
    }
    json!({"deletions": [], "entities": entities})
}

/// One entity per building: walls as triangles, the roof as a fan when the footprint is convex,
/// its outline always.
fn building_entities(map: &Map) -> Vec<serde_json::Value> {
    let grey = [0.62, 0.62, 0.66];
    let mut entities = Vec::with_capacity(map.buildings.len());
    for (k, b) in map.buildings.iter().enumerate() {
        let mut e = entity(&format!("building/{k}/{}", b.name), WORLD_FRAME, false);
        let fp = &b.footprint_m;
        let mut tris = Vec::new();
        for i in 0..fp.len() {
            let (a, c) = (fp[i], fp[(i + 1) % fp.len()]);
            for (p, up) in [(a, 0.0), (c, 0.0), (c, 1.0), (a, 0.0), (c, 1.0), (a, 1.0)] {
                tris.push(point(p[0], p[1], up * b.height_m));
            }
        }
        if convex(fp) {
            for i in 1..fp.len().saturating_sub(1) {
                for p in [fp[0], fp[i], fp[i + 1]] {
                    tris.push(point(p[0], p[1], b.height_m));
                }
            }
        }
        e["triangles"] = json!([{"pose": identity_pose(), "points": tris, "color": colour(grey, 0.9),
            "colors": [], "indices": []}]);
        let outline: Vec<_> = fp.iter().map(|p| point(p[0], p[1], b.height_m)).collect();
        e["lines"] = json!([line(1, 0.15, outline, colour([0.25, 0.25, 0.3], 1.0))]);
        entities.push(e);
    }
    entities
}

/// Each vehicle as a sphere of its radius in its team's colour with its id above it, locked to
/// its frame so that `/tf` alone moves it.
pub(super) fn vehicle_scene(s: &Scenario) -> serde_json::Value {
    let d = 2.0 * s.vehicles.radius_m;
    let entities: Vec<_> = (0..s.vehicles.count)
        .map(|id| {
            let team = s.team_of(id).map_or(0, |(t, _)| t);
            let mut e = entity(&format!("uav/{id}"), &vehicle_frame(id), true);
            e["spheres"] = json!([{"pose": identity_pose(), "size": point(d, d, d),
                "color": colour(TEAM_RGB[team % TEAM_RGB.len()], 0.9)}]);
            e["texts"] = json!([{"pose": {"position": point(0.0, 0.0, d), "orientation": Quaternion::IDENTITY},
                "billboard": true, "font_size": 14.0, "scale_invariant": true,
                "color": colour([0.0, 0.0, 0.0], 1.0), "text": id.to_string()}]);
            e
        })
        .collect();
    json!({"deletions": [], "entities": entities})
}

/// Vehicle `p.id`'s predicted trajectory at a solve as a line strip in its team's colour; the
/// entity id is the vehicle's, so each solve replaces the last.
pub(super) fn prediction_scene(p: &config::wire::PredictionSample, team: usize) -> serde_json::Value {
    let points: Vec<_> = p.points_m[..(p.count as usize).min(p.points_m.len())]
        .iter()
        .map(|q| json!({"x": q[0], "y": q[1], "z": q[2]}))
        .collect();
    // Every field Foxglove's schema requires, though most are empty: a viewer validating
    // against the published schema drops a message that leaves one out.
    let mut e = entity(&format!("prediction/{}", p.id), WORLD_FRAME, false);
    e["timestamp"] = json!(super::foxglove::Time::from_s(p.time_s));
    e["lines"] = json!([line(
        0,
        0.25,
        points,
        colour(TEAM_RGB[team % TEAM_RGB.len()], 1.0)
    )]);
    json!({"deletions": [], "entities": [e]})
}

/// Unmapped obstacle `k` where it is at `time_s`: a red box or cylinder living 0.25 s.
pub(super) fn obstacle_entity(
    k: u32,
    s: &config::obstacles::Solid,
    name: &str,
    time_s: f64,
) -> serde_json::Value {
    let height = s.top_m - s.base_m;
    let pose = json!({"position": point(s.center_m.x, s.center_m.y, s.base_m + height / 2.0),
        "orientation": Quaternion::IDENTITY});
    let size = point(2.0 * s.half_m.x, 2.0 * s.half_m.y, height);
    let red = colour([0.84, 0.15, 0.16], 0.8);
    let mut e = entity(&format!("obstacle/{k}/{name}"), WORLD_FRAME, false);
    e["timestamp"] = json!(super::foxglove::Time::from_s(time_s));
    e["lifetime"] = json!({"sec": 0, "nsec": 250_000_000});
    let solid = json!([{"pose": pose, "size": size, "color": red}]);
    match s.shape {
        config::scenario::ObstacleShape::Box => e["cubes"] = solid,
        config::scenario::ObstacleShape::Cylinder => {
            e["cylinders"] =
                json!([{"pose": pose, "size": size, "bottom_scale": 1.0, "top_scale": 1.0, "color": red}])
        }
    }
    e
}

/// Whether a polygon's turns all go the same way.
fn convex(fp: &[[f64; 2]]) -> bool {
    let n = fp.len();
    let mut sign = 0.0_f64;
    for i in 0..n {
        let (a, b, c) = (fp[i], fp[(i + 1) % n], fp[(i + 2) % n]);
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cross.abs() < 1e-12 {
            continue;
        }
        if sign == 0.0 {
            sign = cross.signum();
        } else if cross.signum() != sign {
            return false;
        }
    }
    true
}
