//! One chart as an SVG string (plotters' SVG backend): lines, points, bands, error bars,
//! lower bounds, reference lines and a legend, on linear or logarithmic axes. The figures of
//! the report are built from these parts only, so the conventions are settled here once:
//!
//! - A log axis is drawn on log10 of the data (one coordinate type for every chart); its
//!   ticks fall at decades, with 2 and 5 added where a decade is wide, and 1…9 where the
//!   axis spans less than a decade, so a label is always a round number of data units. The
//!   minor grid marks 1…9 of each decade.
//! - The legend lies in the corner of the plot that holds no data vertex or marker; when
//!   every corner holds one it moves outside, right of the plot. Its glyphs draw each
//!   series as the plot does (line, dashes, marker, band, bar). It is the SVG's last group,
//!   `<g class="legend">`, so checks can tell it from the data.
//! - A fitted line is dashed in its series' colour.
//! - Text is at least 12 px (plotters writes a font of size s as s/1.24 px).
//!
//! `bubbles` draws a configuration picture: equal aspect, periodic images clipped to the
//! box, a colour bar and a scale bar.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Font sizes as plotters takes them (the SVG gets s / 1.24 px: 15 → 12.1 px).
const FONT_TICKS: u32 = 15;
const FONT_AXIS: u32 = 16;
const FONT_TITLE: u32 = 20;
const FONT_LEGEND: u32 = 15;
/// Legend geometry in pixels: row height, glyph width, a conservative character width of
/// the legend font (so the estimated box is never smaller than the drawn text).
const LEGEND_ROW: i32 = 19;
const LEGEND_GLYPH: i32 = 24;
const LEGEND_CHAR: f64 = 6.9;
/// The legend box's fill: white to the eye, and the mark by which `svg` finds the legend in
/// its output to group it.
const LEGEND_FILL: RGBColor = RGBColor(253, 253, 253);

/// One axis: its label (with units) and its scale: linear, logarithmic, or symmetric
/// logarithmic (`symlog = Some(c)`: v ↦ sign(v) log10(1 + |v|/c), linear within c of 0
/// and logarithmic beyond, for data that include 0, such as an age of 0).
#[derive(Clone, Debug)]
pub struct Axis {
    pub label: String,
    pub log: bool,
    pub symlog: Option<f64>,
}

impl Axis {
    pub fn lin(label: &str) -> Self {
        Axis {
            label: label.into(),
            log: false,
            symlog: None,
        }
    }
    pub fn log(label: &str) -> Self {
        Axis {
            label: label.into(),
            log: true,
            symlog: None,
        }
    }
    /// Symmetric log with linear width `c` (> 0).
    pub fn symlog(label: &str, c: f64) -> Self {
        Axis {
            label: label.into(),
            log: false,
            symlog: Some(c),
        }
    }
    fn map(&self, v: f64) -> Option<f64> {
        if !v.is_finite() || (self.log && v <= 0.0) {
            return None;
        }
        Some(match self.symlog {
            Some(c) => v.signum() * (v.abs() / c).ln_1p() / std::f64::consts::LN_10,
            None if self.log => v.log10(),
            None => v,
        })
    }
    /// The data value at a mapped coordinate.
    fn unmap(&self, m: f64) -> f64 {
        match self.symlog {
            Some(c) => m.signum() * c * (10f64.powf(m.abs()) - 1.0),
            None if self.log => 10f64.powf(m),
            None => m,
        }
    }
    /// Major and minor ticks over the mapped range [lo, hi].
    fn ticks(&self, lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
        let Some(c) = self.symlog else {
            return ticks(lo, hi, self.log);
        };
        // 0 and the round values 1, 2, 5 × 10^k beyond the linear width, decades alone
        // where they give enough
        let (a, b) = (self.unmap(lo), self.unmap(hi));
        let top = a.abs().max(b.abs());
        let values = |mantissas: &[f64]| -> Vec<f64> {
            let mut v = vec![0.0];
            for k in (c.log10().floor() as i32)..=(top.log10().ceil() as i32) {
                for m in mantissas {
                    let x = m * 10f64.powi(k);
                    if x >= c * (1.0 - 1e-9) {
                        v.extend([x, -x]);
                    }
                }
            }
            let mut v: Vec<f64> = v.into_iter().filter(|x| *x >= a && *x <= b).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v.into_iter().filter_map(|x| self.map(x)).collect()
        };
        let major = values(&[1.0]);
        let major = if major.len() >= 3 {
            major
        } else {
            values(&[1.0, 2.0, 5.0])
        };
        (major, vec![])
    }
}

/// How a series is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    Line,
    /// A fitted line: thicker and dashed, in its series' colour.
    Fit,
    Points,
    /// Values that are lower bounds: upward triangles.
    LowerBounds,
    /// Values that are upper bounds: downward triangles.
    UpperBounds,
    /// A shaded band between `lo` and `hi` of each point.
    Band,
    /// Points with vertical bars from `lo` to `hi`.
    ErrorBars,
    /// Marked places, such as where two curves cross: black crosses.
    Crosses,
    /// Hollow rings, larger than points: a series drawn where another may lie exactly.
    Rings,
}

#[derive(Clone, Debug)]
pub struct Series {
    pub label: Option<String>,
    pub color: RGBColor,
    pub kind: Kind,
    /// (x, y); for bands y is unused.
    pub points: Vec<(f64, f64)>,
    /// (lo, hi) per point, for bands and error bars.
    pub spread: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(kind: Kind, label: Option<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Series {
            label,
            color,
            kind,
            points,
            spread: vec![],
        }
    }
}

#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    /// Horizontal reference lines (data units), e.g. z − 4 = 0.
    pub hlines: Vec<f64>,
}

/// A colour per index, from a palette that stays apart in print (Tableau 10).
pub fn color(i: usize) -> RGBColor {
    const P: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = P[i % P.len()];
    RGBColor(r, g, b)
}

/// A number in few characters: 0.001, 0.0316, 3.16, 100, 1e5.
pub fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}").replace(".0e", "e");
    }
    let digits = (2 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Round steps for a linear axis: 1, 2, 2.5 or 5 times a power of ten, about `target`
/// steps across `span`.
fn nice_step(span: f64, target: f64) -> f64 {
    let raw = span / target;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let (k0, k1) = ((lo / step - 1e-9).ceil() as i64, (hi / step + 1e-9).floor() as i64);
    (k0..=k1).map(|k| k as f64 * step).collect()
}

/// Major and minor ticks of an axis over [lo, hi] in its mapped coordinates (log10 of the
/// data on a log axis). On a log axis the majors are decades where the axis spans more than
/// three (every other one beyond eight); 1, 2 and 5 of each decade where it spans one to
/// three (1…9 where that gives fewer than three); and round values of the data (1, 2 or 5
/// times a power of ten apart) on an axis narrower than a decade. Minor ticks are 1…9 of
/// each decade (none beyond six decades).
pub fn ticks(lo: f64, hi: f64, log: bool) -> (Vec<f64>, Vec<f64>) {
    if !log {
        let step = nice_step(hi - lo, 6.0);
        let major = multiples(lo, hi, step);
        let minor = multiples(lo, hi, step / 5.0)
            .into_iter()
            .filter(|m| !major.iter().any(|t| (t - m).abs() < step * 1e-6))
            .collect();
        return (major, minor);
    }
    let at = |mantissas: &[f64]| -> Vec<f64> {
        (lo.floor() as i32..=hi.ceil() as i32)
            .flat_map(|k| mantissas.iter().map(move |m| (m * 10f64.powi(k)).log10()))
            .filter(|&v| v >= lo - 1e-9 && v <= hi + 1e-9)
            .collect()
    };
    let all: Vec<f64> = (1..=9).map(f64::from).collect();
    let span = hi - lo;
    let mut major = if span > 3.0 {
        let d = at(&[1.0]);
        let every = d.len().div_ceil(8).max(1);
        d.into_iter()
            .filter(|v| (v.round() as i64).rem_euclid(every as i64) == 0)
            .collect()
    } else if span >= 1.0 {
        at(&[1.0, 2.0, 5.0])
    } else {
        vec![]
    };
    if span >= 1.0 && major.len() < 3 {
        major = at(&all);
    }
    if span < 1.0 {
        let (a, b) = (10f64.powf(lo), 10f64.powf(hi));
        // the round step (1, 2 or 5 times a power of ten) nearest, in ratio, to 1/7 of the span
        let raw = (b - a) / 7.0;
        let p = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| m * p)
            .min_by(|x, y| (x / raw).ln().abs().total_cmp(&(y / raw).ln().abs()))
            .unwrap_or(p);
        major = multiples(a, b, step)
            .into_iter()
            .filter(|&v| v > 0.0)
            .map(f64::log10)
            .collect();
    }
    let minor = if span <= 6.0 {
        at(&all)
            .into_iter()
            .filter(|m| !major.iter().any(|t| (t - m).abs() < 1e-9))
            .collect()
    } else {
        vec![]
    };
    (major, minor)
}

/// The mapped points of a series (dropping what a log axis cannot show).
fn mapped(c: &Chart, s: &Series) -> Vec<(f64, f64, f64, f64)> {
    s.points
        .iter()
        .enumerate()
        .filter_map(|(i, &(x, y))| {
            let (lo, hi) = s.spread.get(i).copied().unwrap_or((y, y));
            let x = c.x.map(x)?;
            if s.kind == Kind::Band {
                return Some((x, f64::NAN, c.y.map(lo)?, c.y.map(hi)?));
            }
            let y = c.y.map(y)?;
            let lo = c.y.map(lo).unwrap_or(y);
            let hi = c.y.map(hi).unwrap_or(y);
            Some((x, y, lo, hi))
        })
        .collect()
}

/// The data range of the chart in mapped coordinates, padded by 5%.
fn ranges(c: &Chart) -> Option<((f64, f64), (f64, f64))> {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in &c.series {
        for (x, y, lo, hi) in mapped(c, s) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            for v in [y, lo, hi].into_iter().filter(|v| v.is_finite()) {
                y0 = y0.min(v);
                y1 = y1.max(v);
            }
        }
    }
    for h in c.hlines.iter().filter_map(|&h| c.y.map(h)) {
        y0 = y0.min(h);
        y1 = y1.max(h);
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return None;
    }
    let pad = |a: f64, b: f64| {
        let w = if b > a { b - a } else { a.abs().max(1.0) * 0.1 };
        (a - 0.05 * w, b + 0.05 * w)
    };
    Some((pad(x0, x1), pad(y0, y1)))
}

/// Draw the chart; Err when it has nothing drawable.
pub fn svg(c: &Chart, size: (u32, u32)) -> Result<String, String> {
    let r = ranges(c).ok_or("no finite data to draw")?;
    let mut out = String::new();
    let inside = {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        let inside = draw(c, &root, r, false).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
        inside
    };
    if !inside {
        // every corner holds data: draw again with room for the legend on the right
        out.clear();
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw(c, &root, r, true).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(group_legend(out))
}

/// Wraps the legend (from its box to the end) in `<g class="legend">`.
fn group_legend(mut svg: String) -> String {
    let mark = format!(
        "fill=\"#{:02X}{:02X}{:02X}\"",
        LEGEND_FILL.0, LEGEND_FILL.1, LEGEND_FILL.2
    );
    if let (Some(at), Some(end)) = (svg.find(&mark), svg.rfind("</svg>"))
        && let Some(start) = svg[..at].rfind("<rect")
    {
        svg.insert_str(end, "</g>\n");
        svg.insert_str(start, "<g class=\"legend\">\n");
    }
    svg
}

/// A linear coordinate whose grid lines are given: `major` (labelled) and `minor` (light).
/// (plotters' own `with_key_points` wrapper lacks a label formatter for f64.)
struct Ticked {
    inner: plotters::coord::types::RangedCoordf64,
    major: Vec<f64>,
    minor: Vec<f64>,
}

impl Ticked {
    fn new(r: std::ops::Range<f64>, major: Vec<f64>, minor: Vec<f64>) -> Self {
        Ticked {
            inner: r.into(),
            major,
            minor,
        }
    }
}

impl Ranged for Ticked {
    type ValueType = f64;
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(v, limit)
    }
    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// A drawn line segment in pixels.
type Segment = ((i32, i32), (i32, i32));

/// A legend entry as the plot draws its series.
struct Entry {
    label: String,
    kind: Kind,
    color: RGBColor,
}

fn legend_size(entries: &[Entry]) -> (i32, i32) {
    let chars = entries.iter().map(|e| e.label.chars().count()).max().unwrap_or(0);
    (
        16 + LEGEND_GLYPH + 6 + (chars as f64 * LEGEND_CHAR).ceil() as i32,
        8 + LEGEND_ROW * entries.len() as i32,
    )
}

/// Draws the chart. With `outside` false the legend goes in a corner free of data and
/// the return is whether one was free (nothing is usable when it was not); with `outside`
/// true room is kept right of the plot and the legend is drawn there.
fn draw(
    c: &Chart,
    root: &Area<'_>,
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
    outside: bool,
) -> Result<bool, Box<dyn std::error::Error>> {
    root.fill(&WHITE)?;
    let entries: Vec<Entry> = c
        .series
        .iter()
        .filter_map(|s| {
            s.label.as_ref().map(|l| Entry {
                label: l.clone(),
                kind: s.kind.clone(),
                color: s.color,
            })
        })
        .collect();
    let (lw, lh) = legend_size(&entries);
    let (xt, xm) = c.x.ticks(x0, x1);
    let (yt, ym) = c.y.ticks(y0, y1);
    let mut chart = ChartBuilder::on(root)
        .caption(&c.title, ("sans-serif", FONT_TITLE))
        .margin(12)
        .margin_right(if outside { lw + 20 } else { 16 })
        .x_label_area_size(46)
        .y_label_area_size(70)
        .build_cartesian_2d(Ticked::new(x0..x1, xt, xm), Ticked::new(y0..y1, yt, ym))?;
    let (ax, ay) = (c.x.clone(), c.y.clone());
    let fx = move |v: &f64| short(ax.unmap(*v));
    let fy = move |v: &f64| short(ay.unmap(*v));
    chart
        .configure_mesh()
        .x_desc(c.x.label.as_str())
        .y_desc(c.y.label.as_str())
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style(("sans-serif", FONT_TICKS))
        .axis_desc_style(("sans-serif", FONT_AXIS))
        .bold_line_style(RGBColor(214, 214, 214))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()?;
    // every vertex and marker drawn, in pixels (x, y, radius), and the segments of lines
    let mut marks: Vec<(i32, i32, i32)> = vec![];
    let mut segments: Vec<Segment> = vec![];
    for &h in &c.hlines {
        if let Some(h) = c.y.map(h) {
            chart.draw_series(LineSeries::new([(x0, h), (x1, h)], BLACK.mix(0.6).stroke_width(1)))?;
            let (a, b) = (chart.backend_coord(&(x0, h)), chart.backend_coord(&(x1, h)));
            segments.push((a, b));
        }
    }
    for s in &c.series {
        let pts = mapped(c, s);
        footprint(
            &s.kind,
            &pts,
            |x, y| chart.backend_coord(&(x, y)),
            &mut marks,
            &mut segments,
        );
        plot_series(&mut chart, &s.kind, &pts, s.color)?;
    }
    if entries.is_empty() {
        return Ok(true);
    }
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let at = if outside {
        (xr.end + 10, yr.start)
    } else {
        match free_corner(&marks, &segments, (xr, yr), (lw, lh)) {
            Some(at) => at,
            None => return Ok(false),
        }
    };
    draw_legend(root, &entries, at, (lw, lh))?;
    Ok(true)
}

/// What a series covers on the plot, in pixels: its vertices and markers (x, y, radius) and
/// the segments of its lines, which the legend must not hide.
fn footprint(
    kind: &Kind,
    pts: &[(f64, f64, f64, f64)],
    px: impl Fn(f64, f64) -> (i32, i32),
    marks: &mut Vec<(i32, i32, i32)>,
    segments: &mut Vec<Segment>,
) {
    match kind {
        Kind::Line | Kind::Fit => {
            let v: Vec<_> = pts.iter().map(|p| px(p.0, p.1)).collect();
            marks.extend(v.iter().map(|&(x, y)| (x, y, 1)));
            segments.extend(v.windows(2).map(|w| (w[0], w[1])));
        }
        Kind::Points => marks.extend(pts.iter().map(|p| {
            let (x, y) = px(p.0, p.1);
            (x, y, 5)
        })),
        Kind::LowerBounds | Kind::UpperBounds | Kind::Crosses | Kind::Rings => marks.extend(pts.iter().map(|p| {
            let (x, y) = px(p.0, p.1);
            (x, y, 7)
        })),
        Kind::Band => {
            for p in pts {
                for y in [p.2, p.3] {
                    let (x, y) = px(p.0, y);
                    marks.push((x, y, 0));
                }
            }
        }
        Kind::ErrorBars => {
            for p in pts {
                let (x, y) = px(p.0, p.1);
                let (lo, hi) = (px(p.0, p.2), px(p.0, p.3));
                marks.extend([(x, y, 5), (lo.0, lo.1, 1), (hi.0, hi.1, 1)]);
                segments.push((lo, hi));
            }
        }
    }
}

/// The upper-bound marker, the lower bound's triangle turned over (pixel offsets).
fn down_triangle(col: RGBColor) -> PathElement<(i32, i32)> {
    PathElement::new(vec![(-6, -4), (6, -4), (0, 6), (-6, -4)], col.stroke_width(2))
}

/// One series drawn in its kind's style.
fn plot_series(
    chart: &mut ChartContext<'_, SVGBackend<'_>, Cartesian2d<Ticked, Ticked>>,
    kind: &Kind,
    pts: &[(f64, f64, f64, f64)],
    col: RGBColor,
) -> Result<(), Box<dyn std::error::Error>> {
    match kind {
        Kind::Line => {
            chart.draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), col.stroke_width(2)))?;
        }
        Kind::Fit => {
            chart.draw_series(DashedLineSeries::new(
                pts.iter().map(|p| (p.0, p.1)),
                9,
                5,
                col.stroke_width(3),
            ))?;
        }
        Kind::Points => {
            chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 4, col.filled())))?;
        }
        Kind::LowerBounds => {
            chart.draw_series(
                pts.iter()
                    .map(|p| TriangleMarker::new((p.0, p.1), 6, col.stroke_width(2))),
            )?;
        }
        Kind::UpperBounds => {
            chart.draw_series(pts.iter().map(|p| EmptyElement::at((p.0, p.1)) + down_triangle(col)))?;
        }
        Kind::Rings => {
            chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 7, col.stroke_width(2))))?;
        }
        Kind::Crosses => {
            chart.draw_series(pts.iter().map(|p| Cross::new((p.0, p.1), 6, BLACK.stroke_width(2))))?;
        }
        Kind::Band => {
            let mut poly: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.2)).collect();
            poly.extend(pts.iter().rev().map(|p| (p.0, p.3)));
            chart.draw_series(std::iter::once(Polygon::new(poly, col.mix(0.18).filled())))?;
        }
        Kind::ErrorBars => {
            chart.draw_series(
                pts.iter()
                    .map(|p| PathElement::new(vec![(p.0, p.2), (p.0, p.3)], col.stroke_width(1))),
            )?;
            chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 4, col.filled())))?;
        }
    }
    Ok(())
}

/// The first corner of the plot area (top right, top left, bottom right, bottom left) where
/// a legend of `(lw, lh)` covers no mark, preferring the one fewest lines cross.
fn free_corner(
    marks: &[(i32, i32, i32)],
    segments: &[Segment],
    (xr, yr): (std::ops::Range<i32>, std::ops::Range<i32>),
    (lw, lh): (i32, i32),
) -> Option<(i32, i32)> {
    let candidates = [
        (xr.end - 6 - lw, yr.start + 6),
        (xr.start + 6, yr.start + 6),
        (xr.end - 6 - lw, yr.end - 6 - lh),
        (xr.start + 6, yr.end - 6 - lh),
    ];
    candidates
        .into_iter()
        .filter(|&(bx, by)| {
            !marks
                .iter()
                .any(|&(x, y, r)| x + r >= bx && x - r <= bx + lw && y + r >= by && y - r <= by + lh)
        })
        .min_by_key(|&(bx, by)| crossings(segments, (bx, by, lw, lh)))
}

/// How many segments pass through a box (x, y, w, h), by sampling each along its length.
fn crossings(segments: &[Segment], (bx, by, w, h): (i32, i32, i32, i32)) -> usize {
    segments
        .iter()
        .filter(|((ax, ay), (cx, cy))| {
            (0..=16).any(|k| {
                let t = k as f64 / 16.0;
                let (x, y) = (*ax as f64 + t * (cx - ax) as f64, *ay as f64 + t * (cy - ay) as f64);
                x >= bx as f64 && x <= (bx + w) as f64 && y >= by as f64 && y <= (by + h) as f64
            })
        })
        .count()
}

fn draw_legend(
    root: &Area<'_>,
    entries: &[Entry],
    (bx, by): (i32, i32),
    (w, h): (i32, i32),
) -> Result<(), Box<dyn std::error::Error>> {
    root.draw(&Rectangle::new([(bx, by), (bx + w, by + h)], LEGEND_FILL.filled()))?;
    root.draw(&Rectangle::new(
        [(bx, by), (bx + w, by + h)],
        BLACK.mix(0.35).stroke_width(1),
    ))?;
    for (k, e) in entries.iter().enumerate() {
        let cy = by + 4 + LEGEND_ROW * k as i32 + LEGEND_ROW / 2;
        let (gx, col) = (bx + 8, e.color);
        let mid = gx + LEGEND_GLYPH / 2;
        match e.kind {
            Kind::Line => root.draw(&PathElement::new(
                vec![(gx, cy), (gx + LEGEND_GLYPH, cy)],
                col.stroke_width(2),
            ))?,
            Kind::Fit => {
                root.draw(&PathElement::new(vec![(gx, cy), (gx + 9, cy)], col.stroke_width(3)))?;
                root.draw(&PathElement::new(
                    vec![(gx + 14, cy), (gx + LEGEND_GLYPH, cy)],
                    col.stroke_width(3),
                ))?
            }
            Kind::Points => root.draw(&Circle::new((mid, cy), 4, col.filled()))?,
            Kind::LowerBounds => root.draw(&TriangleMarker::new((mid, cy), 6, col.stroke_width(2)))?,
            Kind::UpperBounds => root.draw(&(EmptyElement::at((mid, cy)) + down_triangle(col)))?,
            Kind::Crosses => root.draw(&Cross::new((mid, cy), 6, BLACK.stroke_width(2)))?,
            Kind::Rings => root.draw(&Circle::new((mid, cy), 7, col.stroke_width(2)))?,
            Kind::Band => root.draw(&Rectangle::new(
                [(gx, cy - 6), (gx + LEGEND_GLYPH, cy + 6)],
                col.mix(0.18).filled(),
            ))?,
            Kind::ErrorBars => {
                root.draw(&PathElement::new(
                    vec![(mid, cy - 7), (mid, cy + 7)],
                    col.stroke_width(1),
                ))?;
                root.draw(&Circle::new((mid, cy), 4, col.filled()))?
            }
        }
        let style = ("sans-serif", FONT_LEGEND)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(e.label.clone(), (gx + LEGEND_GLYPH + 6, cy), style))?;
    }
    Ok(())
}

/// One disk of a configuration picture: centre, radius, the value its colour shows, and
/// whether it is drawn hollow.
pub struct Disk {
    pub x: f64,
    pub y: f64,
    pub r: f64,
    pub value: f64,
    pub hollow: bool,
}

/// The colour of a value in [lo, hi] (blue → red, linear in each channel, so the colour
/// bar's two-stop gradient is exact).
fn shade(v: f64, (lo, hi): (f64, f64)) -> (u8, u8, u8) {
    let s = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    ((40.0 + 215.0 * s) as u8, 80, (255.0 - 215.0 * s) as u8)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Bubbles in their periodic box at equal aspect, `size` pixels across the longer side.
/// A disk that crosses the boundary is drawn again where its periodic images enter the box
/// (as `<use>` of its `<circle>`), and everything is clipped to the box. A colour bar
/// shows `values` = (lo, hi, label) and a scale bar shows `unit` (a length, named
/// `unit_name`). `id` keeps the SVG's internal references apart when pages hold several.
pub fn bubbles(
    id: &str,
    title: &str,
    (lx, ly): (f64, f64),
    disks: &[Disk],
    (lo, hi, value_label): (f64, f64, &str),
    (unit, unit_name): (f64, &str),
    size: u32,
) -> Result<String, String> {
    if !(lx > 0.0 && ly > 0.0) {
        return Err(format!("box {lx} × {ly} cannot be drawn"));
    }
    use std::fmt::Write;
    let scale = size as f64 / lx.max(ly);
    let (w, h) = (lx * scale, ly * scale);
    let (ox, oy) = (12.0, 34.0);
    let (width, height) = (ox + w + 110.0, oy + h + 44.0);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" \
         xmlns=\"http://www.w3.org/2000/svg\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{ox}\" y=\"22\" font-family=\"sans-serif\" font-size=\"14\">{}</text>\n",
        escape(title)
    );
    let (c0, c1) = (shade(lo, (lo, hi)), shade(hi, (lo, hi)));
    let _ = write!(
        s,
        "<defs><clipPath id=\"{id}-box\"><rect x=\"{ox}\" y=\"{oy}\" width=\"{w:.2}\" height=\"{h:.2}\"/></clipPath>\
         <linearGradient id=\"{id}-bar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\
         <stop offset=\"0\" stop-color=\"rgb({},{},{})\"/><stop offset=\"1\" stop-color=\"rgb({},{},{})\"/>\
         </linearGradient></defs>\n<g clip-path=\"url(#{id}-box)\">\n",
        c0.0, c0.1, c0.2, c1.0, c1.1, c1.2
    );
    let frame = Frame { ox, oy, w, h, scale };
    draw_disks(&mut s, id, (lx, ly), disks, (lo, hi), &frame);
    let _ = writeln!(
        s,
        "</g>\n<rect x=\"{ox}\" y=\"{oy}\" width=\"{w:.2}\" height=\"{h:.2}\" fill=\"none\" stroke=\"black\"/>"
    );
    colour_bar(&mut s, id, (lo, hi, value_label), &frame);
    scale_bar(&mut s, (unit, unit_name), &frame);
    s.push_str("</svg>\n");
    Ok(s)
}

/// Where a periodic box is drawn: its origin in pixels, its size and pixels per length.
#[derive(Clone, Copy)]
struct Frame {
    ox: f64,
    oy: f64,
    w: f64,
    h: f64,
    scale: f64,
}

/// The disks into `s`, coloured by their values on (lo, hi), each with its periodic images
/// where it crosses the box.
fn draw_disks(s: &mut String, id: &str, (lx, ly): (f64, f64), disks: &[Disk], (lo, hi): (f64, f64), f: &Frame) {
    use std::fmt::Write;
    let Frame { ox, oy, w, h, scale } = *f;
    for (i, d) in disks.iter().enumerate() {
        let (x, y) = (d.x.rem_euclid(lx), d.y.rem_euclid(ly));
        let (px, py, pr) = (ox + x * scale, oy + h - y * scale, (d.r * scale).max(0.5));
        let (r, g, b) = shade(d.value, (lo, hi));
        let paint = if d.hollow {
            format!("fill=\"none\" stroke=\"rgb({r},{g},{b})\" stroke-width=\"1\"")
        } else {
            format!("fill=\"rgb({r},{g},{b})\" fill-opacity=\"0.8\"")
        };
        let _ = writeln!(
            s,
            "<circle id=\"{id}-b{i}\" cx=\"{px:.2}\" cy=\"{py:.2}\" r=\"{pr:.2}\" {paint}/>"
        );
        let sx: &[f64] = match (x - d.r < 0.0, x + d.r > lx) {
            (true, _) => &[0.0, 1.0],
            (_, true) => &[0.0, -1.0],
            _ => &[0.0],
        };
        let sy: &[f64] = match (y - d.r < 0.0, y + d.r > ly) {
            (true, _) => &[0.0, 1.0],
            (_, true) => &[0.0, -1.0],
            _ => &[0.0],
        };
        for &a in sx {
            for &b in sy {
                if a != 0.0 || b != 0.0 {
                    let _ = writeln!(s, "<use href=\"#{id}-b{i}\" x=\"{:.2}\" y=\"{:.2}\"/>", a * w, -b * h);
                }
            }
        }
    }
}

/// The colour bar beside the box, with round values of its quantity.
fn colour_bar(s: &mut String, id: &str, (lo, hi, value_label): (f64, f64, &str), f: &Frame) {
    use std::fmt::Write;
    let Frame { ox, oy, w, h, .. } = *f;
    let bx = ox + w + 22.0;
    let _ = writeln!(
        s,
        "<rect x=\"{bx:.2}\" y=\"{oy}\" width=\"14\" height=\"{h:.2}\" fill=\"url(#{id}-bar)\" stroke=\"black\" stroke-width=\"0.5\"/>\n\
         <text x=\"{bx:.2}\" y=\"{:.2}\" font-family=\"sans-serif\" font-size=\"13\">{}</text>",
        oy - 6.0,
        escape(value_label)
    );
    for v in multiples(lo, hi, nice_step(hi - lo, 4.0)) {
        let y = oy + h - (v - lo) / (hi - lo) * h;
        let _ = writeln!(
            s,
            "<line x1=\"{bx:.2}\" x2=\"{:.2}\" y1=\"{y:.2}\" y2=\"{y:.2}\" stroke=\"black\"/>\
             <text x=\"{:.2}\" y=\"{:.2}\" font-family=\"sans-serif\" font-size=\"12\">{}</text>",
            bx + 18.0,
            bx + 21.0,
            y + 4.0,
            short(v)
        );
    }
}

/// The scale bar below the box: the smallest round multiple of the unit at least 30 px long.
fn scale_bar(s: &mut String, (unit, unit_name): (f64, &str), f: &Frame) {
    use std::fmt::Write;
    let Frame { ox, oy, h, scale, .. } = *f;
    if unit > 0.0 && unit.is_finite() {
        let m = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
            .into_iter()
            .find(|m| m * unit * scale >= 30.0)
            .unwrap_or(100.0);
        let (y, len) = (oy + h + 20.0, m * unit * scale);
        let name = if m == 1.0 {
            unit_name.to_string()
        } else {
            format!("{m} {unit_name}")
        };
        let _ = writeln!(
            s,
            "<line x1=\"{ox}\" x2=\"{:.2}\" y1=\"{y:.2}\" y2=\"{y:.2}\" stroke=\"black\" stroke-width=\"3\"/>\
             <text x=\"{:.2}\" y=\"{:.2}\" font-family=\"sans-serif\" font-size=\"13\">{}</text>",
            ox + len,
            ox + len + 8.0,
            y + 5.0,
            escape(&name)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mantissa of a positive number, in [1, 10).
    fn mantissa(v: f64) -> f64 {
        let m = v / 10f64.powf(v.log10().floor());
        if m > 9.999_999 { 1.0 } else { m }
    }

    #[test]
    fn log_ticks_are_decades_or_two_and_five_times_a_decade() {
        for (a, b) in [
            (1.0, 1e4),
            (0.8, 1e3),
            (1e-3, 2.0),
            (3.0, 400.0),
            (0.02, 0.9),
            (1e-6, 1e6),
            (0.08, 0.9),
        ] {
            let (major, minor) = ticks(f64::log10(a), f64::log10(b), true);
            assert!(major.len() >= 3, "{a}..{b}: {major:?}");
            for t in &major {
                let m = mantissa(10f64.powf(*t));
                assert!(
                    [1.0, 2.0, 5.0].iter().any(|k| (m - k).abs() < 1e-9),
                    "{a}..{b}: tick {} is not 1, 2 or 5 times a decade",
                    10f64.powf(*t)
                );
                assert!(*t >= a.log10() - 1e-9 && *t <= b.log10() + 1e-9);
            }
            if b / a <= 1e6 {
                assert!(!minor.is_empty(), "{a}..{b}: a minor grid");
            }
        }
        // narrower than a decade: round values of the data, as the N(t*) axis of a start at 800
        let (major, _) = ticks(200f64.log10(), 800f64.log10(), true);
        let labels: Vec<String> = major.iter().map(|t| short(10f64.powf(*t))).collect();
        assert_eq!(labels, ["200", "300", "400", "500", "600", "700", "800"]);
        let (major, _) = ticks(0.62f64.log10(), 1.12f64.log10(), true);
        let labels: Vec<String> = major.iter().map(|t| short(10f64.powf(*t))).collect();
        assert_eq!(labels, ["0.7", "0.8", "0.9", "1", "1.1"]);
        let (major, _) = ticks(0.9f64.log10(), 2.4f64.log10(), true);
        let labels: Vec<String> = major.iter().map(|t| short(10f64.powf(*t))).collect();
        assert_eq!(labels, ["1", "1.2", "1.4", "1.6", "1.8", "2", "2.2", "2.4"]);
    }

    #[test]
    fn a_symlog_axis_keeps_zero_and_ticks_round_values() {
        let a = Axis::symlog("age", 1.0);
        for v in [0.0, 0.5, 1.0, 4.0, 100.0, -3.0] {
            let m = a.map(v).unwrap();
            assert!((a.unmap(m) - v).abs() < 1e-12 * v.abs().max(1.0), "{v}");
        }
        assert_eq!(a.map(0.0), Some(0.0));
        let (lo, hi) = (a.map(0.0).unwrap() - 0.05, a.map(100.0).unwrap() + 0.05);
        let (major, _) = a.ticks(lo, hi);
        let labels: Vec<String> = major.iter().map(|&m| short(a.unmap(m))).collect();
        assert_eq!(labels, ["0", "1", "10", "100"]);
    }

    #[test]
    fn linear_ticks_are_round_and_inside() {
        let (major, minor) = ticks(-4.2, 1.3, false);
        let labels: Vec<String> = major.iter().map(|&t| short(t)).collect();
        assert_eq!(labels, ["-4", "-3", "-2", "-1", "0", "1"]);
        assert!(minor.iter().all(|m| (-4.2..=1.3).contains(m)) && minor.len() > major.len());
    }
    /// The legend rect's x and the centres of the data circles of a chart SVG.
    fn legend_and_dots(svg: &str) -> (f64, Vec<f64>) {
        let (data, legend) = svg.split_once("<g class=\"legend\">").expect("a legend group");
        let num = |el: &str, k: &str| -> f64 {
            let key = format!(" {k}=\"");
            let a = el.find(&key).unwrap() + key.len();
            el[a..a + el[a..].find('"').unwrap()].parse().unwrap()
        };
        let rect = &legend[legend.find("<rect").unwrap()..];
        let dots = data.split("<circle").skip(1).map(|c| num(c, "cx")).collect();
        (num(rect, "x"), dots)
    }

    #[test]
    fn the_legend_takes_a_free_corner_or_moves_outside() {
        let chart = |points: Vec<(f64, f64)>| Chart {
            title: "t".into(),
            x: Axis::lin("x"),
            y: Axis::lin("y"),
            series: vec![Series::new(Kind::Points, Some("a series".into()), color(0), points)],
            hlines: vec![],
        };
        // data along the diagonal from lower left to upper right: the upper left is free
        let diagonal: Vec<_> = (0..20).map(|i| (i as f64, i as f64)).collect();
        let (x, dots) = legend_and_dots(&svg(&chart(diagonal), (620, 420)).unwrap());
        let min_dot = dots.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(x < min_dot + 60.0, "legend at x = {x}, left of the plot");
        // a filled grid leaves no corner free: the legend goes right of every dot
        let grid: Vec<_> = (0..400).map(|i| ((i % 20) as f64, (i / 20) as f64)).collect();
        let (x, dots) = legend_and_dots(&svg(&chart(grid), (620, 420)).unwrap());
        let max_dot = dots.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(x > max_dot + 4.0, "legend at x = {x}, the rightmost dot at {max_dot}");
    }

    #[test]
    fn a_disk_across_the_boundary_is_drawn_where_it_enters() {
        let disk = |x: f64, y: f64| Disk {
            x,
            y,
            r: 1.0,
            value: 1.0,
            hollow: false,
        };
        let disks = [disk(5.0, 5.0), disk(0.5, 5.0), disk(9.5, 9.5), disk(-0.2, 5.0)];
        let s = bubbles("p", "t", (10.0, 10.0), &disks, (0.3, 2.0, "R"), (1.0, "R̄"), 200).unwrap();
        assert_eq!(s.matches("<circle").count(), 4);
        // none for the inner disk, one for each edge disk, three for the corner disk
        assert_eq!(s.matches("<use ").count(), 1 + 3 + 1);
        assert!(s.contains("clip-path=\"url(#p-box)\""));
        // the scale bar: the smallest round multiple of R̄ at least 30 px (20 px per R̄ here)
        assert!(s.contains(">2 R̄</text>"), "{s}");
    }
}
