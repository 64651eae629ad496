//! A small SVG writer: just the shapes our pictures use, with world → pixel mapping.
//!
//! Pictures are written by hand rather than with a plotting crate so that text needs no
//! system fonts and the output is plain, diffable SVG that any browser renders.

use std::fmt::Write as _;

/// An SVG document under construction.
pub struct Svg {
    body: String,
    width_px: f64,
    height_px: f64,
    /// Union of every text's estimated extent: left, top, right, bottom (px).
    text_extent_px: [f64; 4],
}

/// Average advance of a character of DejaVu Sans, as a share of the font size: wide enough for
/// capitals and digits, so an estimate never falls short of the rendered text.
pub const CHAR_WIDTH_EM: f64 = 0.62;
/// Bold text is this much wider.
pub const BOLD_WIDEN: f64 = 1.08;
/// Room kept between the outermost text and the canvas's edge (px).
const EDGE_PAD_PX: f64 = 6.0;

/// The estimated box of a text drawn at `at` with `style`: left, top, right, bottom (px).
pub fn text_extent(at: (f64, f64), text: &str, style: &str) -> [f64; 4] {
    let attr = |name: &str| {
        let key = format!("{name}=\"");
        style.find(&key).and_then(|i| {
            let rest = &style[i + key.len()..];
            rest.find('"').map(|j| &rest[..j])
        })
    };
    let size: f64 = attr("font-size").and_then(|v| v.parse().ok()).unwrap_or(16.0);
    let bold = attr("font-weight") == Some("bold");
    let width = text.chars().count() as f64 * size * CHAR_WIDTH_EM * if bold { BOLD_WIDEN } else { 1.0 };
    let left = match attr("text-anchor") {
        Some("middle") => at.0 - width / 2.0,
        Some("end") => at.0 - width,
        _ => at.0,
    };
    if style.contains("rotate(-90") {
        // Turned a quarter left about `at`: the run is upward, the height leftward.
        let (bottom, top) = (at.1 + (at.0 - left), at.1 - (left + width - at.0));
        return [at.0 - size, top, at.0 + 0.3 * size, bottom];
    }
    [left, at.1 - size, left + width, at.1 + 0.3 * size]
}

/// A scale (px per m) near `preferred` at which the longer side of `extent_m` spans between
/// `min_px` and `max_px`: small maps are enlarged, large ones shrunk to fit a screen.
pub fn fit_scale(preferred: f64, extent_m: [f64; 2], min_px: f64, max_px: f64) -> f64 {
    let side = extent_m[0].max(extent_m[1]).max(1e-9);
    (preferred * side).clamp(min_px, max_px) / side
}

/// A round length (m) whose bar at `scale_px_per_m` is about 60 to 150 px long.
pub fn scale_bar_m(scale_px_per_m: f64) -> f64 {
    let target_m = 100.0 / scale_px_per_m;
    let decade = 10f64.powf(target_m.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|k| k * decade)
        .find(|m| m * scale_px_per_m >= 60.0)
        .unwrap_or(10.0 * decade)
}

/// Maps world coordinates (m, y north) to pixels (y down) for a rectangular view.
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// World x at the left edge of the plot area (m).
    pub x0_m: f64,
    /// World y at the top edge of the plot area (m).
    pub y1_m: f64,
    /// Pixels per metre.
    pub scale_px_per_m: f64,
    /// Pixel offset of the plot area from the left edge.
    pub left_px: f64,
    /// Pixel offset of the plot area from the top edge.
    pub top_px: f64,
}

impl View {
    /// Pixel position of world point (x, y).
    pub fn px(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        (
            self.left_px + (x_m - self.x0_m) * self.scale_px_per_m,
            self.top_px + (self.y1_m - y_m) * self.scale_px_per_m,
        )
    }

    /// Length in pixels of `d_m` metres.
    pub fn len(&self, d_m: f64) -> f64 {
        d_m * self.scale_px_per_m
    }
}

/// "1 team", "3 teams": a count with its noun.
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// Escapes text for an SVG text node or attribute.
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

impl Svg {
    /// An empty white canvas.
    pub fn new(width_px: f64, height_px: f64) -> Svg {
        Svg {
            body: String::new(),
            width_px,
            height_px,
            text_extent_px: [0.0, 0.0, width_px, height_px],
        }
    }

    /// Appends raw markup.
    pub fn raw(&mut self, markup: &str) {
        self.body.push_str(markup);
        self.body.push('\n');
    }

    /// A rectangle with its top-left corner at (x, y).
    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, style: &str) {
        let _ = writeln!(
            self.body,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" {style}/>"
        );
    }

    /// A closed polygon through pixel points.
    pub fn polygon(&mut self, points: &[(f64, f64)], style: &str) {
        let _ = writeln!(self.body, "<polygon points=\"{}\" {style}/>", points_attr(points));
    }

    /// An open polyline through pixel points; fewer than two draw nothing (a line needs two,
    /// and renderers warn about shorter ones).
    pub fn polyline(&mut self, points: &[(f64, f64)], style: &str) {
        if points.len() < 2 {
            return;
        }
        let _ = writeln!(
            self.body,
            "<polyline points=\"{}\" fill=\"none\" {style}/>",
            points_attr(points)
        );
    }

    /// A straight line.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), style: &str) {
        let _ = writeln!(
            self.body,
            "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" {style}/>",
            a.0, a.1, b.0, b.1
        );
    }

    /// A circle.
    pub fn circle(&mut self, c: (f64, f64), r: f64, style: &str) {
        let _ = writeln!(
            self.body,
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{r:.1}\" {style}/>",
            c.0, c.1
        );
    }

    /// Text anchored at (x, y); `style` holds size, anchor and colour attributes.
    pub fn text(&mut self, at: (f64, f64), text: &str, style: &str) {
        let [l, t, r, b] = text_extent(at, text, style);
        let e = &mut self.text_extent_px;
        *e = [e[0].min(l), e[1].min(t), e[2].max(r), e[3].max(b)];
        let _ = writeln!(
            self.body,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-family=\"DejaVu Sans, Arial, sans-serif\" {style}>{}</text>",
            at.0,
            at.1,
            escape(text)
        );
    }

    /// The finished document: the canvas grows to hold every text, whatever the map's size
    /// and the names' lengths, so nothing is cut off at an edge.
    pub fn finish(self) -> String {
        let [l, t, r, b] = self.text_extent_px;
        let x0 = if l < 0.0 { (l - EDGE_PAD_PX).floor() } else { 0.0 };
        let y0 = if t < 0.0 { (t - EDGE_PAD_PX).floor() } else { 0.0 };
        let x1 = if r > self.width_px {
            (r + EDGE_PAD_PX).ceil()
        } else {
            self.width_px
        };
        let y1 = if b > self.height_px {
            (b + EDGE_PAD_PX).ceil()
        } else {
            self.height_px
        };
        let (w, h) = (x1 - x0, y1 - y0);
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"{x0:.0} {y0:.0} {w:.0} {h:.0}\">\n<rect x=\"{x0:.1}\" y=\"{y0:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"white\"/>\n{}</svg>\n",
            self.body
        )
    }
}

fn points_attr(points: &[(f64, f64)]) -> String {
    let mut s = String::with_capacity(points.len() * 14);
    for (x, y) in points {
        let _ = write!(s, "{x:.1},{y:.1} ");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_flips_north_up_and_scales() {
        let v = View {
            x0_m: -10.0,
            y1_m: 50.0,
            scale_px_per_m: 2.0,
            left_px: 5.0,
            top_px: 7.0,
        };
        assert_eq!(v.px(-10.0, 50.0), (5.0, 7.0));
        assert_eq!(v.px(0.0, 40.0), (25.0, 27.0));
    }

    #[test]
    fn text_is_escaped_and_document_is_closed() {
        let mut svg = Svg::new(10.0, 10.0);
        svg.text((1.0, 1.0), "a<b & \"c\"", "");
        let out = svg.finish();
        assert!(out.contains("a&lt;b &amp; &quot;c&quot;"));
        assert!(out.trim_end().ends_with("</svg>"));
    }

    #[test]
    fn the_canvas_grows_to_hold_every_text() {
        let mut svg = Svg::new(100.0, 50.0);
        svg.text((10.0, 20.0), &"x".repeat(40), "font-size=\"10\"");
        svg.text((0.0, 40.0), "centred", "font-size=\"10\" text-anchor=\"middle\"");
        let out = svg.finish();
        // 40 characters of 6.2 px from x = 10, plus the pad; the centred text reaches left of 0.
        assert!(out.contains("viewBox=\"-28 0 292 50\""), "{out}");
    }

    #[test]
    fn scales_fit_and_bars_are_round() {
        assert_eq!(fit_scale(2.6, [200.0, 150.0], 480.0, 1600.0), 2.6);
        assert_eq!(fit_scale(2.6, [5000.0, 100.0], 480.0, 1600.0), 1600.0 / 5000.0);
        assert_eq!(fit_scale(2.6, [50.0, 50.0], 480.0, 1600.0), 480.0 / 50.0);
        assert_eq!(scale_bar_m(2.6), 50.0);
        assert_eq!(scale_bar_m(0.32), 200.0);
    }

    #[test]
    fn a_text_turned_upright_spans_the_height_and_a_lone_point_draws_no_line() {
        let style = "font-size=\"10\" text-anchor=\"middle\" transform=\"rotate(-90 50 60)\"";
        // Ten characters of 6.2 px, centred on y = 60; the glyphs' height lies left of x = 50.
        assert_eq!(
            text_extent((50.0, 60.0), &"y".repeat(10), style),
            [40.0, 29.0, 53.0, 91.0]
        );
        let mut svg = Svg::new(10.0, 10.0);
        svg.polyline(&[(1.0, 1.0)], "");
        svg.polyline(&[], "");
        assert!(!svg.finish().contains("<polyline"));
    }
}
