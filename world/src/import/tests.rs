use super::*;

/// Degrees of latitude per metre, about.
const DEG_PER_M: f64 = 1.0 / 111_000.0;

/// A FeatureCollection of `n × n` square buildings 20 m wide on a 40 m pitch near Columbus, GA,
/// the first with a courtyard, heights given three ways.
fn town_geojson(n: usize) -> String {
    let (lat0, lon0): (f64, f64) = (32.36, -84.95);
    let lon_per_m = DEG_PER_M / lat0.to_radians().cos();
    let ring = |x: f64, y: f64, side: f64| {
        let p = |dx: f64, dy: f64| {
            format!(
                "[{}, {}]",
                lon0 + (x + dx) * lon_per_m,
                lat0 + (y + dy) * DEG_PER_M
            )
        };
        format!(
            "[{}, {}, {}, {}, {}]",
            p(0.0, 0.0),
            p(side, 0.0),
            p(side, side),
            p(0.0, side),
            p(0.0, 0.0)
        )
    };
    let mut features = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (i as f64 * 40.0, j as f64 * 40.0);
            let rings = if i == 0 && j == 0 {
                format!("{}, {}", ring(x, y, 24.0), ring(x + 8.0, y + 8.0, 8.0))
            } else {
                ring(x, y, 20.0)
            };
            let props = match (i + j) % 3 {
                0 => r#"{"height": "12 m"}"#.to_string(),
                1 => r#"{"building:levels": 3}"#.to_string(),
                _ => r#"{"building": "yes"}"#.to_string(),
            };
            features.push(format!(
                r#"{{"type": "Feature", "id": "way/{i}{j}", "properties": {props}, "geometry": {{"type": "Polygon", "coordinates": [{rings}]}}}}"#
            ));
        }
    }
    features.push(r#"{"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [-84.95, 32.36]}}"#.into());
    format!(
        r#"{{"type": "FeatureCollection", "name": "test", "features": [{}]}}"#,
        features.join(",\n")
    )
}

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("import-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write");
    path
}

#[test]
fn a_small_town_imports_valid_and_planned() {
    let path = write("town.geojson", &town_geojson(4));
    let imported = import_geojson(&path, &ImportOptions::default()).expect("imports");
    let r = &imported.report;
    assert_eq!((r.features, r.not_polygons, r.buildings), (17, 1, 16));
    assert_eq!(r.heights, [6, 5, 5]);
    assert_eq!(r.repairs.holes, 1);
    assert!(
        r.footprints >= 17,
        "the courtyard building is cut in pieces: {}",
        r.footprints
    );
    assert!(r.projection_error_m < 0.01, "{}", r.projection_error_m);
    let s = &imported.scenario;
    assert_eq!(s.vehicles.count, 16);
    let text = imported_toml(&imported, &path, &ImportOptions::default()).expect("toml");
    assert!(text.starts_with("# imported_town"));
    let parsed = config::parse_scenario(&text, &path).expect("the written file loads");
    assert_eq!(parsed.map, s.map);
    assert_eq!(parsed.teams, s.teams);
}

#[test]
fn a_square_cut_around_an_origin_keeps_only_what_is_inside() {
    let path = write("cut.geojson", &town_geojson(6));
    let options = ImportOptions {
        origin_deg: Some([
            32.36 + 60.0 * DEG_PER_M,
            -84.95 + 60.0 * DEG_PER_M / 32.36_f64.to_radians().cos(),
        ]),
        radius_m: Some(50.0),
        agents: 4,
        ..ImportOptions::default()
    };
    let imported = import_geojson(&path, &options).expect("imports");
    let r = &imported.report;
    assert!(r.outside > 0 && r.buildings < 36, "{r:?}");
    assert!(r.repairs.clipped > 0);
    for b in &imported.scenario.map.buildings {
        for v in b.footprint_m.iter().flatten() {
            assert!(v[0].abs() <= 50.0 + 1e-6 && v[1].abs() <= 50.0 + 1e-6, "{v:?}");
        }
    }
}

/// A district of 6 × 6 blocks of 12 to 20 m, 20 m wide on a 40 m pitch, one of them an 80 m
/// tower in the middle.
fn district_with_a_tower_geojson() -> String {
    let (lat0, lon0): (f64, f64) = (49.46, 11.15);
    let lon_per_m = DEG_PER_M / lat0.to_radians().cos();
    let mut features = Vec::new();
    for i in 0..6 {
        for j in 0..6 {
            let (x, y) = (i as f64 * 40.0, j as f64 * 40.0);
            let p = |dx: f64, dy: f64| {
                format!(
                    "[{}, {}]",
                    lon0 + (x + dx) * lon_per_m,
                    lat0 + (y + dy) * DEG_PER_M
                )
            };
            let ring = [(0.0, 0.0), (20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0)]
                .map(|(dx, dy)| p(dx, dy))
                .join(", ");
            let height_m = if (i, j) == (3, 2) {
                80.0
            } else {
                12.0 + ((i + 2 * j) % 5) as f64 * 2.0
            };
            features.push(format!(
                r#"{{"type": "Feature", "properties": {{"height": {height_m}}}, "geometry": {{"type": "Polygon", "coordinates": [[{ring}]]}}}}"#
            ));
        }
    }
    format!(
        r#"{{"type": "FeatureCollection", "features": [{}]}}"#,
        features.join(",\n")
    )
}

#[test]
fn above_roof_teams_fly_over_the_roof_line_and_around_a_lone_tower() {
    let path = write("tower.geojson", &district_with_a_tower_geojson());
    let imported = import_geojson(&path, &ImportOptions::default()).expect("imports");
    let s = &imported.scenario;
    let map = config::Map::from_spec(&s.map);
    assert_eq!((map.tallest_roof_m(), map.roof_line_m()), (80.0, 20.0));
    let above: Vec<_> = s
        .teams
        .iter()
        .filter(|t| t.band == config::scenario::AltitudeBand::AboveRoofs)
        .collect();
    assert!(!above.is_empty());
    for t in &above {
        assert!(
            t.altitude_min_m > 20.0 && t.altitude_max_m < 30.0,
            "team {}: {t:?}",
            t.name
        );
    }
    // The planned references of those teams stay below 30 m, and one passes the tower by its
    // side, closer than a street's width: it goes around, not over.
    let plan = crate::planner::plan_scenario(s, &map).expect("plans");
    let tower = map
        .buildings
        .iter()
        .find(|b| b.height_m == 80.0)
        .expect("the tower");
    let (lo, hi) = (tower.bbox_min_m, tower.bbox_max_m);
    let mut closest_m = f64::INFINITY;
    for v in &plan.vehicles {
        let team = &s.teams[v.team];
        if team.band == config::scenario::AltitudeBand::AboveRoofs {
            let top_m = v.reference.positions_m.iter().map(|p| p[2]).fold(0.0, f64::max);
            assert!(top_m < 30.0, "vehicle of team {} climbs to {top_m} m", team.name);
            for p in &v.reference.positions_m {
                let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
                let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
                closest_m = closest_m.min(dx.hypot(dy));
            }
        }
    }
    assert!(
        closest_m < 10.0,
        "no above-roofs path passes the tower: {closest_m} m at the closest"
    );
}
