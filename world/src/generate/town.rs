//! The town: blocks of 40 m, each a street and a building (or an empty square), with the
//! options' towers, alleys and irregular walls.

use config::scenario::BuildingSpec;

use super::*;

/// The buildings of a town, and the cells at the centres of its alleys.
pub(super) struct Town {
    pub buildings: Vec<BuildingSpec>,
    /// Sorted.
    pub alley_cells: Vec<u32>,
}

/// What the seed draws for a block besides its height and emptiness. Drawn for every block
/// whatever the options, from a stream of its own, so the default town keeps its draws and
/// each option changes only its own feature.
struct BlockFeatures {
    tower_roll: f64,
    tower_height_m: f64,
    alley_roll: f64,
    alley_north_south: bool,
    /// Draws for the inward moves of the west, south, east and north walls.
    insets: [f64; 4],
}

impl BlockFeatures {
    fn draw(rng: &mut SplitMix64) -> BlockFeatures {
        let (lowest, highest) = TOWER_HEIGHT_M;
        BlockFeatures {
            tower_roll: rng.unit(),
            tower_height_m: lowest + (rng.unit() * (highest - lowest)).round(),
            alley_roll: rng.unit(),
            alley_north_south: rng.unit() < 0.5,
            insets: [rng.unit(), rng.unit(), rng.unit(), rng.unit()],
        }
    }
}

/// A block that holds a building.
struct Lot {
    bx: u32,
    by: u32,
    height_m: f64,
    features: BlockFeatures,
}

/// Which lots have a feature: those whose roll is under `share`, or the lowest roll's lot
/// when none is, so that an option asked for always shows.
fn lots_with(lots: &[Lot], roll: impl Fn(&BlockFeatures) -> f64, share: f64) -> Vec<bool> {
    let mut with: Vec<bool> = lots.iter().map(|lot| roll(&lot.features) < share).collect();
    if !with.contains(&true) {
        let lowest =
            (0..lots.len()).min_by(|&a, &b| roll(&lots[a].features).total_cmp(&roll(&lots[b].features)));
        if let Some(k) = lowest {
            with[k] = true;
        }
    }
    with
}

/// The town's buildings: heights and empty squares from `rng` (as without options), the
/// options' features from a stream of their own.
pub(super) fn generate_town(blocks: u32, seed: u64, options: &TownOptions, rng: &mut SplitMix64) -> Town {
    let mut feature_rng = SplitMix64(seed ^ 0x0A11_E770_3E55);
    let mut lots = Vec::new();
    for by in 0..blocks {
        for bx in 0..blocks {
            let (height_m, empty) = (6.0 + (rng.unit() * 6.0).round(), rng.unit() < 0.1);
            let features = BlockFeatures::draw(&mut feature_rng);
            if !empty {
                lots.push(Lot {
                    bx,
                    by,
                    height_m,
                    features,
                });
            }
        }
    }
    let none = vec![false; lots.len()];
    let towers = if options.towers {
        lots_with(&lots, |f| f.tower_roll, TOWER_SHARE)
    } else {
        none.clone()
    };
    let alleys = if options.alleys {
        lots_with(&lots, |f| f.alley_roll, ALLEY_SHARE)
    } else {
        none
    };

    let columns = 2 * blocks;
    let mut town = Town {
        buildings: Vec::with_capacity(lots.len()),
        alley_cells: Vec::new(),
    };
    for (k, lot) in lots.iter().enumerate() {
        let height_m = if towers[k] {
            lot.features.tower_height_m
        } else {
            lot.height_m
        };
        let [west, south, east, north] = footprint(lot, options);
        let name = format!("block_{}_{}", lot.bx, lot.by);
        let building = |suffix: &str, [w, s, e, n]: [f64; 4]| BuildingSpec {
            name: format!("{name}{suffix}"),
            height_m,
            footprint_m: None,
            center_m: Some([(w + e) / 2.0, (s + n) / 2.0]),
            size_m: Some([e - w, n - s]),
        };
        if !alleys[k] {
            town.buildings.push(building("", [west, south, east, north]));
            continue;
        }
        // The alley runs along the block's odd cells' centre line, irregular walls or not.
        let (x, y) = (lot.bx as f64 * BLOCK_M, lot.by as f64 * BLOCK_M);
        let (mid_x, mid_y) = (x + STREET_CENTRE_M + CELL_M, y + STREET_CENTRE_M + CELL_M);
        let half = ALLEY_M / 2.0;
        if lot.features.alley_north_south {
            town.buildings
                .push(building("_west", [west, south, mid_x - half, north]));
            town.buildings
                .push(building("_east", [mid_x + half, south, east, north]));
        } else {
            town.buildings
                .push(building("_south", [west, south, east, mid_y - half]));
            town.buildings
                .push(building("_north", [west, mid_y + half, east, north]));
        }
        town.alley_cells
            .push((2 * lot.by + 1) * columns + 2 * lot.bx + 1 + 1);
    }
    town.alley_cells.sort_unstable();
    town
}

/// West, south, east and north walls of a lot's building (m): the block less its streets,
/// moved inwards when irregular (to half metres; streets only widen).
fn footprint(lot: &Lot, options: &TownOptions) -> [f64; 4] {
    let (x, y) = (lot.bx as f64 * BLOCK_M, lot.by as f64 * BLOCK_M);
    let half_street = options.street_m / 2.0;
    let regular = [
        x + STREET_CENTRE_M + half_street,
        y + STREET_CENTRE_M + half_street,
        x + BLOCK_M + STREET_CENTRE_M - half_street,
        y + BLOCK_M + STREET_CENTRE_M - half_street,
    ];
    if !options.irregular {
        return regular;
    }
    // Half the walls stay on the street's edge, so narrow streets stay narrow in places.
    let largest = IRREGULAR_INSET_SHARE * (BLOCK_M - options.street_m);
    let inset = |k: usize| {
        let share = (2.0 * lot.features.insets[k] - 1.0).max(0.0);
        (share * largest * 2.0).round() / 2.0
    };
    [
        regular[0] + inset(0),
        regular[1] + inset(1),
        regular[2] - inset(2),
        regular[3] - inset(3),
    ]
}
