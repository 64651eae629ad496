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
        let mut svg = Svg {
            body: String::new(),
            width_px,
            height_px,
        };
        svg.rect(0.0, 0.0, width_px, height_px, "fill=\"white\"");
        svg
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

    /// An open polyline through pixel points.
    pub fn polyline(&mut self, points: &[(f64, f64)], style: &str) {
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
        let _ = writeln!(
            self.body,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-family=\"DejaVu Sans, Arial, sans-serif\" {style}>{}</text>",
            at.0,
            at.1,
            escape(text)
        );
    }

    /// The finished document.
    pub fn finish(self) -> String {
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\">\n{}</svg>\n",
            self.body,
            w = self.width_px,
            h = self.height_px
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
}
