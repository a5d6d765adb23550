//! One chart as an SVG string (plotters' SVG backend): lines, points, bands, error bars,
//! lower bounds, reference lines and a legend, on linear or logarithmic axes. Log axes are
//! drawn on log10 of the data with labels in data units, so every chart has one coordinate
//! type. The figures of the report are built from these parts only.

use plotters::prelude::*;

/// One axis: its label (with units) and whether it is logarithmic.
#[derive(Clone, Debug)]
pub struct Axis {
    pub label: String,
    pub log: bool,
}

impl Axis {
    pub fn lin(label: &str) -> Self {
        Axis {
            label: label.into(),
            log: false,
        }
    }
    pub fn log(label: &str) -> Self {
        Axis {
            label: label.into(),
            log: true,
        }
    }
    fn map(&self, v: f64) -> Option<f64> {
        if !v.is_finite() || (self.log && v <= 0.0) {
            return None;
        }
        Some(if self.log { v.log10() } else { v })
    }
}

/// How a series is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    Line,
    /// A fitted line: thicker and dashed.
    Fit,
    Points,
    /// Values that are lower bounds: upward triangles.
    LowerBounds,
    /// A shaded band between `lo` and `hi` of each point.
    Band,
    /// Points with vertical bars from `lo` to `hi`.
    ErrorBars,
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
    let ((x0, x1), (y0, y1)) = ranges(c).ok_or("no finite data to draw")?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw(c, &root, (x0..x1, y0..y1)).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn draw(
    c: &Chart,
    root: &Area<'_>,
    (xr, yr): (std::ops::Range<f64>, std::ops::Range<f64>),
) -> Result<(), Box<dyn std::error::Error>> {
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(&c.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(64)
        .build_cartesian_2d(xr.clone(), yr.clone())?;
    let (lx, ly) = (c.x.log, c.y.log);
    let fx = move |v: &f64| if lx { short(10f64.powf(*v)) } else { short(*v) };
    let fy = move |v: &f64| if ly { short(10f64.powf(*v)) } else { short(*v) };
    chart
        .configure_mesh()
        .x_desc(c.x.label.as_str())
        .y_desc(c.y.label.as_str())
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_labels(7)
        .y_labels(7)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for &h in &c.hlines {
        if let Some(h) = c.y.map(h) {
            chart.draw_series(LineSeries::new(
                [(xr.start, h), (xr.end, h)],
                BLACK.mix(0.6).stroke_width(1),
            ))?;
        }
    }
    let mut legend = false;
    for s in &c.series {
        let pts = mapped(c, s);
        let col = s.color;
        let anno = match s.kind {
            Kind::Line => chart.draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), col.stroke_width(2)))?,
            Kind::Fit => chart.draw_series(DashedLineSeries::new(
                pts.iter().map(|p| (p.0, p.1)),
                8,
                5,
                BLACK.stroke_width(3),
            ))?,
            Kind::Points => chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 4, col.filled())))?,
            Kind::LowerBounds => chart.draw_series(
                pts.iter()
                    .map(|p| TriangleMarker::new((p.0, p.1), 6, col.stroke_width(2))),
            )?,
            Kind::Band => {
                let mut poly: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.2)).collect();
                poly.extend(pts.iter().rev().map(|p| (p.0, p.3)));
                chart.draw_series(std::iter::once(Polygon::new(poly, col.mix(0.18).filled())))?
            }
            Kind::ErrorBars => {
                chart.draw_series(
                    pts.iter()
                        .map(|p| PathElement::new(vec![(p.0, p.2), (p.0, p.3)], col.stroke_width(1))),
                )?;
                chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 4, col.filled())))?
            }
        };
        if let Some(label) = &s.label {
            legend = true;
            let kind = s.kind.clone();
            anno.label(label.as_str()).legend(move |(x, y)| match kind {
                Kind::Fit => PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(3)),
                _ => PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3)),
            });
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}

/// Bubbles as circles in their periodic box, filled by `shade` in [0, 1] (blue → red);
/// `marked` bubbles are drawn hollow.
pub fn bubbles(
    title: &str,
    (lx, ly): (f64, f64),
    circles: &[(f64, f64, f64, f64, bool)],
    size: u32,
) -> Result<String, String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (size, size + 30)).into_drawing_area();
        let res = (|| -> Result<(), Box<dyn std::error::Error>> {
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 16))
                .margin(8)
                .build_cartesian_2d(0.0..lx, 0.0..ly)?;
            // bubbles that cross the periodic boundary are drawn where their centre is
            let (w, h) = chart.plotting_area().dim_in_pixel();
            let scale = (w as f64 / lx).min(h as f64 / ly);
            chart.draw_series(circles.iter().map(|&(x, y, r, shade, marked)| {
                let s = shade.clamp(0.0, 1.0);
                let col = RGBColor((40.0 + 215.0 * s) as u8, 80, (255.0 - 215.0 * s) as u8);
                let px = ((r * scale).round() as i32).max(1);
                let style = if marked {
                    col.stroke_width(1)
                } else {
                    col.mix(0.8).filled()
                };
                Circle::new((x, y), px, style)
            }))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(0.0, 0.0), (lx, ly)],
                BLACK.stroke_width(1),
            )))?;
            Ok(())
        })();
        res.map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(out)
}
