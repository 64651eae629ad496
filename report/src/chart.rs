//! A small line chart: axes with nice ticks, polyline series with optional error bars,
//! horizontal reference lines and a legend, on a linear or log-2 x axis.
//!
//! Used for the separation plot of a run and for sweep plots (a figure against the
//! broadcast period, with error bars over seeds).

use crate::svg::{Svg, escape};

const MARGIN_LEFT_PX: f64 = 70.0;
const MARGIN_RIGHT_PX: f64 = 20.0;
const MARGIN_TOP_PX: f64 = 44.0;
const MARGIN_BOTTOM_PX: f64 = 52.0;
const LEGEND_PX: f64 = 230.0;
const ERROR_CAP_PX: f64 = 4.0;

/// How the x axis maps values to pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum XScale {
    /// Evenly spaced values.
    Linear,
    /// Evenly spaced powers of two (values must be positive).
    Log2,
}

/// One polyline of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Stroke colour (any SVG colour).
    pub colour: String,
    /// Points (x, y) in data units, drawn in order.
    pub points: Vec<(f64, f64)>,
    /// Half-height of the error bar at each point (same length as `points`), or empty.
    pub error_bars: Vec<f64>,
    /// Stroke width (px); 0 draws only the markers.
    pub stroke_width: f64,
    /// Stroke opacity, 0..1.
    pub opacity: f64,
    /// Whether each point gets a dot.
    pub markers: bool,
}

impl Series {
    /// A solid 1.5 px line without markers or error bars.
    pub fn line(label: &str, colour: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.to_string(),
            colour: colour.to_string(),
            points,
            error_bars: Vec::new(),
            stroke_width: 1.5,
            opacity: 1.0,
            markers: false,
        }
    }
}

/// A horizontal line at a fixed y, e.g. a threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceLine {
    /// Legend text.
    pub label: String,
    /// Value (data units).
    pub y: f64,
    /// Stroke colour.
    pub colour: String,
}

/// A line chart under construction; [`LineChart::render`] gives the SVG document.
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    /// Title above the plot.
    pub title: String,
    /// Label under the x axis.
    pub x_label: String,
    /// Label beside the y axis.
    pub y_label: String,
    /// Mapping of the x axis.
    pub x_scale: XScale,
    /// Tick positions on the x axis; computed when `None`.
    pub x_ticks: Option<Vec<f64>>,
    /// Whether the y axis starts at zero whatever the data.
    pub y_from_zero: bool,
    /// Upper end of the y axis; from the data when `None`. Series above it are clipped.
    pub y_max: Option<f64>,
    /// Width of the whole picture (px).
    pub width_px: f64,
    /// Height of the whole picture (px).
    pub height_px: f64,
    /// The polylines, drawn in order.
    pub series: Vec<Series>,
    /// The horizontal reference lines, drawn under the series.
    pub references: Vec<ReferenceLine>,
}

/// Round tick values covering `lo..=hi`, about `target` of them, spaced 1, 2 or 5 × 10^k.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || target == 0 {
        return vec![lo];
    }
    let raw = (hi - lo) / target as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    // `+ 0.0` turns -0 into 0 so labels never read "-0".
    (first..=last).map(|k| k as f64 * step + 0.0).collect()
}

/// Powers of two covering `lo..=hi` (both positive).
pub fn log2_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
        return Vec::new();
    }
    let (a, b) = (lo.log2().floor() as i32, hi.log2().ceil() as i32);
    (a..=b).map(|k| 2f64.powi(k)).collect()
}

/// A tick label: no decimals for whole numbers, otherwise up to three significant decimals.
pub fn tick_label(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{:.0}", v + 0.0)
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

struct Frame {
    left: f64,
    top: f64,
    w: f64,
    h: f64,
    x_lo: f64,
    x_hi: f64,
    y_lo: f64,
    y_hi: f64,
    log2: bool,
}

impl Frame {
    fn x_px(&self, x: f64) -> f64 {
        let (a, b, v) = if self.log2 {
            (self.x_lo.log2(), self.x_hi.log2(), x.log2())
        } else {
            (self.x_lo, self.x_hi, x)
        };
        self.left + (v - a) / (b - a) * self.w
    }

    fn y_px(&self, y: f64) -> f64 {
        self.top + (self.y_hi - y) / (self.y_hi - self.y_lo) * self.h
    }
}

impl LineChart {
    /// An empty 1000 × 460 px chart with a linear x axis.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> LineChart {
        LineChart {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            x_scale: XScale::Linear,
            x_ticks: None,
            y_from_zero: false,
            y_max: None,
            width_px: 1000.0,
            height_px: 460.0,
            series: Vec::new(),
            references: Vec::new(),
        }
    }

    /// Data range of the chart: x over the series, y over series, error bars and references.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let log2 = self.x_scale == XScale::Log2;
        let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for (k, &(x, y)) in s.points.iter().enumerate() {
                if !(x.is_finite() && y.is_finite()) || (log2 && x <= 0.0) {
                    continue;
                }
                let e = s.error_bars.get(k).copied().unwrap_or(0.0).abs();
                x_lo = x_lo.min(x);
                x_hi = x_hi.max(x);
                y_lo = y_lo.min(y - e);
                y_hi = y_hi.max(y + e);
            }
        }
        for r in self.references.iter().filter(|r| r.y.is_finite()) {
            y_lo = y_lo.min(r.y);
            y_hi = y_hi.max(r.y);
        }
        if !x_lo.is_finite() {
            (x_lo, x_hi) = if log2 { (1.0, 2.0) } else { (0.0, 1.0) };
        }
        if !y_lo.is_finite() {
            (y_lo, y_hi) = (0.0, 1.0);
        }
        if self.y_from_zero {
            y_lo = y_lo.min(0.0);
        }
        if x_hi <= x_lo {
            (x_lo, x_hi) = if log2 {
                (x_lo / 2.0, x_hi * 2.0)
            } else {
                (x_lo - 0.5, x_hi + 0.5)
            };
        }
        if y_hi <= y_lo {
            (y_lo, y_hi) = (y_lo - 0.5, y_hi + 0.5);
        }
        let pad = 0.05 * (y_hi - y_lo);
        let y_lo = if self.y_from_zero && y_lo >= 0.0 {
            y_lo
        } else {
            y_lo - pad
        };
        let y_hi = match self.y_max {
            Some(m) if m.is_finite() && m > y_lo => m,
            _ => y_hi + pad,
        };
        ((x_lo, x_hi), (y_lo, y_hi))
    }

    /// The chart as an SVG document.
    pub fn render(&self) -> String {
        let ((x_lo, x_hi), (y_lo, y_hi)) = self.ranges();
        let log2 = self.x_scale == XScale::Log2;
        let x_ticks = match (&self.x_ticks, log2) {
            (Some(t), _) => t.clone(),
            (None, true) => log2_ticks(x_lo, x_hi),
            (None, false) => nice_ticks(x_lo, x_hi, 10),
        };
        // Log-2 ticks may reach past the data: widen the axis to show them.
        let (x_lo, x_hi) = if log2 {
            let lo = x_ticks.iter().copied().filter(|t| *t > 0.0).fold(x_lo, f64::min);
            (lo, x_ticks.iter().copied().fold(x_hi, f64::max))
        } else {
            (x_lo, x_hi)
        };
        let y_ticks = nice_ticks(y_lo, y_hi, 8);
        let f = Frame {
            left: MARGIN_LEFT_PX,
            top: MARGIN_TOP_PX,
            w: self.width_px - MARGIN_LEFT_PX - MARGIN_RIGHT_PX - LEGEND_PX,
            h: self.height_px - MARGIN_TOP_PX - MARGIN_BOTTOM_PX,
            x_lo,
            x_hi,
            y_lo,
            y_hi,
            log2,
        };
        let mut svg = Svg::new(self.width_px, self.height_px);
        svg.text(
            (f.left, 26.0),
            &self.title,
            "font-size=\"16\" font-weight=\"bold\"",
        );
        svg.rect(f.left, f.top, f.w, f.h, "fill=\"#fcfcfa\" stroke=\"#888\"");
        self.draw_axes(&mut svg, &f, &x_ticks, &y_ticks);
        svg.raw(&format!(
            "<clipPath id=\"plot-area\"><rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\"/></clipPath>\n<g clip-path=\"url(#plot-area)\">",
            f.left, f.top, f.w, f.h
        ));
        for r in self.references.iter().filter(|r| r.y.is_finite()) {
            let y = f.y_px(r.y);
            svg.line(
                (f.left, y),
                (f.left + f.w, y),
                &format!(
                    "stroke=\"{}\" stroke-width=\"1.5\" stroke-dasharray=\"7 4\"",
                    r.colour
                ),
            );
        }
        for s in &self.series {
            draw_series(&mut svg, &f, s);
        }
        svg.raw("</g>");
        self.draw_legend(&mut svg, &f);
        svg.finish()
    }

    fn draw_axes(&self, svg: &mut Svg, f: &Frame, x_ticks: &[f64], y_ticks: &[f64]) {
        let bottom = f.top + f.h;
        for &t in x_ticks
            .iter()
            .filter(|t| **t >= f.x_lo - 1e-9 && **t <= f.x_hi + 1e-9)
        {
            let x = f.x_px(t);
            svg.line((x, f.top), (x, bottom), "stroke=\"#e4e4e0\"");
            svg.line((x, bottom), (x, bottom + 5.0), "stroke=\"#555\"");
            svg.text(
                (x, bottom + 18.0),
                &tick_label(t),
                "font-size=\"11\" text-anchor=\"middle\" fill=\"#444\"",
            );
        }
        for &t in y_ticks {
            let y = f.y_px(t);
            svg.line((f.left, y), (f.left + f.w, y), "stroke=\"#e4e4e0\"");
            svg.line((f.left - 5.0, y), (f.left, y), "stroke=\"#555\"");
            svg.text(
                (f.left - 8.0, y + 4.0),
                &tick_label(t),
                "font-size=\"11\" text-anchor=\"end\" fill=\"#444\"",
            );
        }
        svg.text(
            (f.left + f.w / 2.0, bottom + 40.0),
            &self.x_label,
            "font-size=\"12\" text-anchor=\"middle\" fill=\"#333\"",
        );
        let (lx, ly) = (f.left - 50.0, f.top + f.h / 2.0);
        svg.raw(&format!(
            "<text x=\"{lx:.1}\" y=\"{ly:.1}\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\" text-anchor=\"middle\" fill=\"#333\" transform=\"rotate(-90 {lx:.1} {ly:.1})\">{}</text>",
            escape(&self.y_label)
        ));
    }

    fn draw_legend(&self, svg: &mut Svg, f: &Frame) {
        let x = f.left + f.w + 18.0;
        let mut y = f.top + 10.0;
        for s in &self.series {
            if s.stroke_width > 0.0 {
                svg.line(
                    (x, y),
                    (x + 24.0, y),
                    &format!(
                        "stroke=\"{}\" stroke-width=\"{:.1}\" stroke-opacity=\"{:.2}\"",
                        s.colour,
                        s.stroke_width.max(2.0),
                        s.opacity.max(0.5)
                    ),
                );
            }
            if s.markers {
                svg.circle((x + 12.0, y), 3.0, &format!("fill=\"{}\"", s.colour));
            }
            svg.text((x + 30.0, y + 4.0), &s.label, "font-size=\"11\"");
            y += 20.0;
        }
        for r in &self.references {
            svg.line(
                (x, y),
                (x + 24.0, y),
                &format!(
                    "stroke=\"{}\" stroke-width=\"1.5\" stroke-dasharray=\"7 4\"",
                    r.colour
                ),
            );
            svg.text((x + 30.0, y + 4.0), &r.label, "font-size=\"11\"");
            y += 20.0;
        }
    }
}

fn draw_series(svg: &mut Svg, f: &Frame, s: &Series) {
    let style = format!(
        "stroke=\"{}\" stroke-width=\"{:.1}\" stroke-opacity=\"{:.2}\" stroke-linejoin=\"round\"",
        s.colour, s.stroke_width, s.opacity
    );
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(s.points.len());
    for &(x, y) in &s.points {
        if !(x.is_finite() && y.is_finite()) || (f.log2 && x <= 0.0) {
            continue;
        }
        let p = (f.x_px(x), f.y_px(y));
        // Points that land on the same tenth of a pixel as the last add nothing.
        let same = |q: &(f64, f64)| (q.0 - p.0).abs() < 0.05 && (q.1 - p.1).abs() < 0.05;
        if !pts.last().is_some_and(same) {
            pts.push(p);
        }
    }
    if pts.len() > 1 && s.stroke_width > 0.0 {
        svg.polyline(&pts, &style);
    }
    for (k, &(x, y)) in s.points.iter().enumerate() {
        if !(x.is_finite() && y.is_finite()) || (f.log2 && x <= 0.0) {
            continue;
        }
        let (px, py) = (f.x_px(x), f.y_px(y));
        if let Some(e) = s.error_bars.get(k).filter(|e| e.is_finite() && **e > 0.0) {
            let (top, bottom) = (f.y_px(y + e), f.y_px(y - e));
            svg.line((px, top), (px, bottom), &style);
            svg.line((px - ERROR_CAP_PX, top), (px + ERROR_CAP_PX, top), &style);
            svg.line((px - ERROR_CAP_PX, bottom), (px + ERROR_CAP_PX, bottom), &style);
        }
        if s.markers {
            svg.circle((px, py), 3.0, &format!("fill=\"{}\"", s.colour));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ticks_are_round_and_cover_the_range() {
        assert_eq!(nice_ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(
            nice_ticks(0.3, 149.7, 8),
            vec![20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0]
        );
        assert_eq!(nice_ticks(-1.0, 1.0, 4), vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
    }

    #[test]
    fn log2_ticks_are_powers_of_two_around_the_data() {
        assert_eq!(log2_ticks(20.0, 160.0), vec![16.0, 32.0, 64.0, 128.0, 256.0]);
        assert!(log2_ticks(0.0, 4.0).is_empty());
    }

    #[test]
    fn tick_labels_drop_needless_decimals() {
        assert_eq!(tick_label(40.0), "40");
        assert_eq!(tick_label(-0.0), "0");
        assert_eq!(tick_label(0.25), "0.25");
    }

    #[test]
    fn log2_chart_spaces_doublings_evenly_and_draws_error_bars() {
        let mut chart = LineChart::new("sweep", "broadcast period (ms)", "min separation (m)");
        chart.x_scale = XScale::Log2;
        chart.x_ticks = Some(vec![20.0, 40.0, 80.0, 160.0]);
        let mut s = Series::line(
            "mean",
            "#1f77b4",
            vec![(20.0, 5.0), (40.0, 4.0), (80.0, 3.0), (160.0, 2.0)],
        );
        s.error_bars = vec![0.5, 0.5, 0.5, 0.5];
        s.markers = true;
        chart.series.push(s);
        let svg = chart.render();
        // Four markers and the legend's; three lines (bar and two caps) per error bar, plus the
        // legend's sample.
        assert_eq!(svg.matches("<circle").count(), 4 + 1);
        let series_lines = svg
            .lines()
            .filter(|l| l.starts_with("<line") && l.contains("#1f77b4"))
            .count();
        assert_eq!(series_lines, 4 * 3 + 1);
        let (_, (y_lo, y_hi)) = chart.ranges();
        assert!(y_lo < 1.5 && y_hi > 5.5, "{y_lo}..{y_hi}");
        let label_x = |label: &str| -> f64 {
            let line = svg
                .lines()
                .find(|l| l.ends_with(&format!(">{label}</text>")) && l.contains("middle"))
                .expect("tick label");
            let x = line
                .split("x=\"")
                .nth(1)
                .and_then(|r| r.split('"').next())
                .expect("x");
            x.parse().expect("number")
        };
        let xs: Vec<f64> = ["20", "40", "80", "160"].iter().map(|l| label_x(l)).collect();
        assert!(((xs[1] - xs[0]) - (xs[3] - xs[2])).abs() < 0.2, "{xs:?}");
        assert!(((xs[1] - xs[0]) - (xs[2] - xs[1])).abs() < 0.2, "{xs:?}");
    }
}
