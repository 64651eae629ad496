//! The static 3D scene of `flight.mcap` as `foxglove.SceneUpdate` JSON: buildings, cells,
//! bounds and planned references (`/scene/map`), and the vehicles' bodies (`/scene/vehicles`).

use config::{Map, ReferencePath, Scenario};
use serde_json::json;

use serde::Serialize;

use super::foxglove::{Pose, Quaternion, Vector3};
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
/// entity id is the vehicle's, so each solve replaces the last. The recording's most frequent
/// scene message (every solve of every vehicle), so it is serialised as it is written, with no
/// JSON tree built, and carries every field Foxglove's schema requires, most of them empty: a
/// viewer validating against the published schema drops a message that leaves one out.
pub(super) fn prediction_scene(p: &config::wire::PredictionSample, team: usize) -> PredictionUpdate<'_> {
    let [r, g, b] = TEAM_RGB[team % TEAM_RGB.len()].map(|c| c as f32);
    let timestamp = super::foxglove::Time::from_s(p.time_s);
    PredictionUpdate {
        deletions: NONE,
        entities: [PredictionEntity {
            timestamp,
            frame_id: WORLD_FRAME,
            id: PredictionId(p.id),
            lifetime: super::foxglove::Time { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: NONE,
            arrows: NONE,
            cubes: NONE,
            spheres: NONE,
            cylinders: NONE,
            lines: [LineStrip {
                kind: 0,
                pose: Pose {
                    position: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                    },
                    orientation: Quaternion::IDENTITY,
                },
                thickness: 0.25,
                scale_invariant: false,
                points: Points(&p.points_m[..(p.count as usize).min(p.points_m.len())]),
                color: Rgba { r, g, b, a: 1.0 },
                colors: NONE,
                indices: NONE,
            }],
            triangles: NONE,
            texts: NONE,
            models: NONE,
        }],
    }
}

/// An empty list of a message (serialises as `[]`).
const NONE: [u8; 0] = [];

/// `foxglove.SceneUpdate` of one prediction.
#[derive(Debug, Serialize)]
pub(super) struct PredictionUpdate<'a> {
    deletions: [u8; 0],
    entities: [PredictionEntity<'a>; 1],
}

/// The `foxglove.SceneEntity` of one prediction.
#[derive(Debug, Serialize)]
struct PredictionEntity<'a> {
    timestamp: super::foxglove::Time,
    frame_id: &'a str,
    id: PredictionId,
    lifetime: super::foxglove::Time,
    frame_locked: bool,
    metadata: [u8; 0],
    arrows: [u8; 0],
    cubes: [u8; 0],
    spheres: [u8; 0],
    cylinders: [u8; 0],
    lines: [LineStrip<'a>; 1],
    triangles: [u8; 0],
    texts: [u8; 0],
    models: [u8; 0],
}

/// `prediction/<vehicle id>`, written as it is serialised.
#[derive(Debug)]
struct PredictionId(u32);

impl Serialize for PredictionId {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(&format_args!("prediction/{}", self.0))
    }
}

/// A `foxglove.LinePrimitive` of one colour.
#[derive(Debug, Serialize)]
struct LineStrip<'a> {
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    thickness: f32,
    scale_invariant: bool,
    points: Points<'a>,
    color: Rgba,
    colors: [u8; 0],
    indices: [u8; 0],
}

/// A `foxglove.Color`.
#[derive(Debug, Serialize)]
struct Rgba {
    r: f32,
    g: f32,
    b: f32,
    a: f32,
}

/// Points as `foxglove.Point3` objects, serialised from the sample's own array.
#[derive(Debug)]
struct Points<'a>(&'a [[f32; 3]]);

impl Serialize for Points<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.0.iter().map(|&[x, y, z]| Vector3 { x, y, z }))
    }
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
