//! The scenario generator's options: the default town is today's, byte for byte, and every
//! hard town (narrow streets, alleys, towers, irregular buildings, corner entries) validates,
//! keeps its streets at the requested width, and lets the planner reach every cell.

use std::path::Path;

use config::scenario::{AltitudeBand, BuildingSpec};
use config::{Map, Scenario};
use nalgebra::Vector3;
use world::generate::{
    ALLEY_M, TownOptions, TownOptionsError, generate_scenario, generate_scenario_with, scenario_toml,
};

/// FNV-1a (64 bit) of a text: a fingerprint that needs no extra crate.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn toml_of(s: &Scenario) -> String {
    scenario_toml(s).expect("a generated scenario serialises")
}

/// West, south, east and north walls of a box building (m).
fn walls(b: &BuildingSpec) -> [f64; 4] {
    let (c, size) = (b.center_m.expect("a box"), b.size_m.expect("a box"));
    [
        c[0] - size[0] / 2.0,
        c[1] - size[1] / 2.0,
        c[0] + size[0] / 2.0,
        c[1] + size[1] / 2.0,
    ]
}

/// The block a building stands in: its name without the alley half's suffix.
fn block_of(b: &BuildingSpec) -> &str {
    let end = b.name.match_indices('_').nth(2).map_or(b.name.len(), |(k, _)| k);
    &b.name[..end]
}

/// Gap between two intervals (negative when they overlap).
fn gap(a: (f64, f64), b: (f64, f64)) -> f64 {
    (b.0 - a.1).max(a.0 - b.1)
}

fn hard_towns() -> impl Iterator<Item = (u32, u64, Scenario)> {
    [16, 64].into_iter().flat_map(|agents| {
        (1..=5).map(move |seed| {
            let s = generate_scenario_with(agents, seed, &TownOptions::hard(8.0)).expect("8 m is allowed");
            (agents, seed, s)
        })
    })
}

#[test]
fn generated_default_options_reproduce_the_town_before_options_byte_for_byte() {
    // Length and FNV-1a of `swarm scenario generate --agents N --seed S` before the options
    // existed (md5 16/1 98994011…, 64/3 6d6742db…).
    let before: [(u32, u64, usize, u64); 7] = [
        (1, 1, 1_974, 0xb928_547f_8a82_96ac),
        (4, 7, 2_398, 0xbdbd_de6b_895a_beed),
        (16, 1, 4_283, 0x534b_e2a2_04c3_5214),
        (37, 11, 8_564, 0xe0a7_9212_7155_15fc),
        (64, 3, 12_799, 0x3c82_c46b_c06d_0c42),
        (256, 2, 46_395, 0x3f50_ded5_98a7_bc68),
        (1024, 5, 186_176, 0x37b3_44cb_8089_c33d),
    ];
    for (agents, seed, length, fingerprint) in before {
        // Since then only the replanner's defaults changed (the barrier constraints and the
        // Gauss-Newton solver, docs/REPLANNER.md §7): put the old two lines back, the town is
        // the same.
        let today = toml_of(&generate_scenario(agents, seed))
            .replacen("solver = \"gauss_newton\"", "solver = \"projected_gradient\"", 1)
            .replacen("constraints = \"barriers\"\n", "", 1);
        let with_defaults = generate_scenario_with(agents, seed, &TownOptions::default()).expect("defaults");
        let with_defaults = toml_of(&with_defaults)
            .replacen("solver = \"gauss_newton\"", "solver = \"projected_gradient\"", 1)
            .replacen("constraints = \"barriers\"\n", "", 1);
        assert_eq!(with_defaults, today, "{agents}/{seed}: defaults differ");
        assert_eq!(today.len(), length, "{agents}/{seed}: length");
        assert_eq!(fnv1a(&today), fingerprint, "{agents}/{seed}: fingerprint");
    }
}

#[test]
fn generated_street_width_outside_8_to_20_m_is_refused() {
    for street_m in [7.9, 20.5, 0.0, f64::NAN] {
        let options = TownOptions {
            street_m,
            ..TownOptions::default()
        };
        let refused = generate_scenario_with(16, 1, &options);
        assert!(
            matches!(refused, Err(TownOptionsError::StreetWidth(_))),
            "{street_m} m: {refused:?}"
        );
    }
    let message = TownOptionsError::StreetWidth(7.0).to_string();
    assert!(message.contains("7 m") && message.contains("8..=20"), "{message}");
}

#[test]
fn generated_hard_towns_validate_with_tower_clearing_bands_under_the_ceiling() {
    for (agents, seed, s) in hard_towns() {
        config::check_scenario(&s, Path::new("hard.toml")).unwrap_or_else(|e| panic!("{agents}/{seed}: {e}"));
        let tallest = s.map.buildings.iter().map(|b| b.height_m).fold(0.0, f64::max);
        assert!(tallest >= 30.0, "{agents}/{seed}: no tower, tallest {tallest} m");
        for team in &s.teams {
            assert!(
                team.altitude_max_m < s.map.max_m[2],
                "{agents}/{seed}: band above the ceiling"
            );
            if team.band == AltitudeBand::AboveRoofs {
                assert!(
                    team.altitude_min_m >= tallest + 5.0,
                    "{agents}/{seed}: band under a tower"
                );
            }
        }
    }
}

#[test]
fn generated_hard_towns_keep_8_m_streets_and_cut_5_m_alleys() {
    let street_m = 8.0;
    for (agents, seed, s) in hard_towns() {
        let b = &s.map.buildings;
        let mut alleys = 0;
        let mut narrowest_street = f64::INFINITY;
        for i in 0..b.len() {
            for j in i + 1..b.len() {
                let (p, q) = (walls(&b[i]), walls(&b[j]));
                let (gx, gy) = (gap((p[0], p[2]), (q[0], q[2])), gap((p[1], p[3]), (q[1], q[3])));
                assert!(
                    gx > 0.0 || gy > 0.0,
                    "{agents}/{seed}: {} overlaps {}",
                    b[i].name,
                    b[j].name
                );
                // Only walls that face each other across a street or an alley.
                let facing = if gy < 0.0 {
                    gx
                } else if gx < 0.0 {
                    gy
                } else {
                    continue;
                };
                if block_of(&b[i]) == block_of(&b[j]) {
                    assert!(
                        (facing - ALLEY_M).abs() < 1e-9,
                        "{agents}/{seed}: {} alley {facing} m",
                        b[i].name
                    );
                    alleys += 1;
                } else {
                    narrowest_street = narrowest_street.min(facing);
                }
            }
        }
        assert!(alleys >= 1, "{agents}/{seed}: no alley");
        assert!(
            narrowest_street >= street_m - 1e-9,
            "{agents}/{seed}: a {narrowest_street} m street"
        );
        assert!(
            narrowest_street < street_m + 1e-9,
            "{agents}/{seed}: no street is {street_m} m"
        );
        // Every street's centre line crosses the whole town clear of every building.
        let (_, town) = s.cells.extent_m();
        let map = Map::from_spec(&s.map);
        for k in 0..(town[0] / 40.0) as u32 {
            let line = f64::from(k) * 40.0 + 10.0;
            for along in 0..=town[0] as u32 {
                let along = f64::from(along);
                for p in [Vector3::new(line, along, 4.0), Vector3::new(along, line, 4.0)] {
                    let c = map.clearance(p, street_m / 2.0);
                    assert!(
                        c.is_none_or(|c| c.distance_m >= street_m / 2.0 - 1e-9),
                        "{agents}/{seed}: {p:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn generated_hard_towns_send_below_roof_teams_down_alleys_from_corner_splits() {
    for (agents, seed, s) in hard_towns() {
        let map = Map::from_spec(&s.map);
        let mut in_alleys = 0;
        for team in s.teams.iter().filter(|t| t.band == AltitudeBand::BelowRoofLine) {
            let street_offset = (team.split_m[1] - 10.0).rem_euclid(40.0);
            assert!(
                street_offset > 5.0 && street_offset < 35.0,
                "{agents}/{seed}: split on a street"
            );
            for &cell in &team.cells {
                let p = s.designated_point(team, cell).expect("a cell of the grid");
                let c = map
                    .clearance(Vector3::from(p), 10.0)
                    .map_or(10.0, |c| c.distance_m);
                assert!(c >= 2.0, "{agents}/{seed}: cell {cell} only {c} m clear");
                in_alleys += usize::from(c <= ALLEY_M / 2.0 + 1e-9);
            }
        }
        assert!(in_alleys >= 1, "{agents}/{seed}: no designated point in an alley");
    }
}

#[test]
fn generated_options_each_alone_and_street_widths_8_to_20_validate() {
    let defaults = generate_scenario(16, 2);
    let footprints = |s: &Scenario| s.map.buildings.iter().map(walls).collect::<Vec<_>>();
    for street_m in [8.0, 12.5, 20.0] {
        let single = [
            TownOptions::default(),
            TownOptions {
                alleys: true,
                ..TownOptions::default()
            },
            TownOptions {
                towers: true,
                ..TownOptions::default()
            },
            TownOptions {
                irregular: true,
                ..TownOptions::default()
            },
            TownOptions {
                corner_entry: true,
                ..TownOptions::default()
            },
            TownOptions::hard(street_m),
        ];
        for options in single {
            let options = TownOptions { street_m, ..options };
            let s = generate_scenario_with(16, 2, &options).expect("allowed options");
            config::check_scenario(&s, Path::new("one.toml")).unwrap_or_else(|e| panic!("{options:?}: {e}"));
        }
    }
    // Towers change heights only, corner entries split points only: the streams are apart.
    let towers = TownOptions {
        towers: true,
        ..TownOptions::default()
    };
    assert_eq!(
        footprints(&generate_scenario_with(16, 2, &towers).expect("ok")),
        footprints(&defaults)
    );
    let corner = TownOptions {
        corner_entry: true,
        ..TownOptions::default()
    };
    assert_eq!(
        generate_scenario_with(16, 2, &corner).expect("ok").map,
        defaults.map
    );
}

#[test]
fn generated_hard_towns_plan_every_cell() {
    for (agents, seed) in [(16, 1), (16, 4), (64, 2), (64, 5)] {
        let s = generate_scenario_with(agents, seed, &TownOptions::hard(8.0)).expect("8 m is allowed");
        let map = Map::from_spec(&s.map);
        let plan = world::planner::plan_scenario(&s, &map).unwrap_or_else(|e| panic!("{agents}/{seed}: {e}"));
        assert_eq!(plan.vehicles.len(), agents as usize);
        for v in &plan.vehicles {
            let end = v.reference.positions_m.last().expect("a reference");
            let miss = (Vector3::from(*end) - Vector3::from(v.target_m)).norm();
            assert!(
                miss < 1e-6,
                "{agents}/{seed}: vehicle {} ends {miss} m from its cell",
                v.id
            );
        }
    }
}
