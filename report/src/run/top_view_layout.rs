//! The top view's layout: panel (a), the whole map, above panel (b), where the designated cells
//! are, each at a scale that fits a screen, and the dashed frame that marks (b) on (a).

use config::Scenario;
use config::map::Map;

use crate::map_plot::{MAX_PLOT_PX, MIN_PLOT_PX};
use crate::svg::{Svg, View, fit_scale};

use super::top_view::{
    FULL_SCALE_PX_PER_M, LEFT_PX, LEGEND_PX, PANEL_GAP_PX, TOP_PX, TOWN_MARGIN_M, TOWN_SCALE_PX_PER_M,
};

pub(super) struct Panel<'a> {
    pub view: View,
    pub lo: [f64; 2],
    pub hi: [f64; 2],
    pub id: &'a str,
    pub whole_map: bool,
}

/// The picture's two panels, (a) the whole map above (b) the designated cells, and the canvas size.
pub(super) struct Layout {
    pub full: Panel<'static>,
    pub town: Panel<'static>,
    pub full_w_px: f64,
    pub town_w_px: f64,
    pub width_px: f64,
    pub height_px: f64,
}

impl Layout {
    pub(super) fn of(scenario: &Scenario, map: &Map) -> Layout {
        let full_lo = [map.min_m[0], map.min_m[1]];
        let full_hi = [map.max_m[0], map.max_m[1]];
        let (cells_lo, cells_hi) = designated_extent(scenario);
        let town_lo = [cells_lo[0] - TOWN_MARGIN_M, cells_lo[1] - TOWN_MARGIN_M];
        let town_hi = [cells_hi[0] + TOWN_MARGIN_M, cells_hi[1] + TOWN_MARGIN_M];
        let full_scale = fit_scale(
            FULL_SCALE_PX_PER_M,
            [full_hi[0] - full_lo[0], full_hi[1] - full_lo[1]],
            MIN_PLOT_PX,
            MAX_PLOT_PX,
        );
        let town_scale = fit_scale(
            TOWN_SCALE_PX_PER_M,
            [town_hi[0] - town_lo[0], town_hi[1] - town_lo[1]],
            MIN_PLOT_PX,
            MAX_PLOT_PX,
        );
        let full_w = (full_hi[0] - full_lo[0]) * full_scale;
        let full_h = (full_hi[1] - full_lo[1]) * full_scale;
        let town_w = (town_hi[0] - town_lo[0]) * town_scale;
        let town_h = (town_hi[1] - town_lo[1]) * town_scale;
        let town_top = TOP_PX + full_h + PANEL_GAP_PX;
        let full = Panel {
            view: View {
                x0_m: full_lo[0],
                y1_m: full_hi[1],
                scale_px_per_m: full_scale,
                left_px: LEFT_PX,
                top_px: TOP_PX,
            },
            lo: full_lo,
            hi: full_hi,
            id: "full",
            whole_map: true,
        };
        let town = Panel {
            view: View {
                x0_m: town_lo[0],
                y1_m: town_hi[1],
                scale_px_per_m: town_scale,
                left_px: LEFT_PX,
                top_px: town_top,
            },
            lo: town_lo,
            hi: town_hi,
            id: "cells",
            whole_map: false,
        };
        Layout {
            full,
            town,
            full_w_px: full_w,
            town_w_px: town_w,
            width_px: (LEFT_PX + full_w + LEGEND_PX).max(LEFT_PX + town_w + 380.0),
            height_px: town_top + town_h + 60.0,
        }
    }
}

/// South-west and north-east corners of the designated cells' squares (m); the whole grid
/// when no cell is designated.
fn designated_extent(scenario: &Scenario) -> ([f64; 2], [f64; 2]) {
    let half = scenario.cells.size_m / 2.0;
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for c in scenario
        .teams
        .iter()
        .flat_map(|t| &t.cells)
        .filter_map(|&c| scenario.cells.center_m(c))
    {
        lo = [lo[0].min(c[0] - half), lo[1].min(c[1] - half)];
        hi = [hi[0].max(c[0] + half), hi[1].max(c[1] + half)];
    }
    if lo[0].is_finite() {
        (lo, hi)
    } else {
        scenario.cells.extent_m()
    }
}

/// Where panel (b) lies on panel (a): a dashed frame marked "(b)".
pub(super) fn draw_zoom_frame(svg: &mut Svg, full: &Panel, town: &Panel) {
    let (zx, zy) = full.view.px(town.lo[0], town.hi[1]);
    svg.rect(
        zx,
        zy,
        full.view.len(town.hi[0] - town.lo[0]),
        full.view.len(town.hi[1] - town.lo[1]),
        "fill=\"none\" stroke=\"#333\" stroke-width=\"1.2\" stroke-dasharray=\"8 4\"",
    );
    svg.text(
        (zx + 4.0, zy - 5.0),
        "(b)",
        "font-size=\"13\" font-weight=\"bold\" fill=\"#333\"",
    );
}
