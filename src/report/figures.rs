//! The figures of the morning report, each drawn only when the sweep has its data: growth
//! of ⟨R⟩ with the fitted α, N(t*) with ν, local slopes, the size distributions, α(φ),
//! τ_c(φ), the jamming divergence, z − 4, G'(ω) and G''(ω), τ_r against age and its
//! collapse, and configuration pictures. Replica means are over the replicas that reached
//! each output time; bands span the replicas' minimum to maximum.

use super::data::{Data, Point, ReplicaRun};
use super::plot::{self, Axis, Chart, Kind, Series, color};
use crate::store::fits::interval_text;
use crate::store::fits::quantity;
use crate::store::tables::phi_family;
use serde_json::json;
use std::collections::BTreeMap;

pub struct Figure {
    pub id: String,
    pub title: String,
    pub caption: String,
    pub svg: String,
    /// What was drawn, series by series (label, kind, points in data units), for checks.
    pub data: serde_json::Value,
}

/// A figure, or why it is left out.
pub enum Drawing {
    Drawn(Figure),
    Omitted { title: String, why: String },
}

const SIZE: (u32, u32) = (620, 420);

/// The size of one panel of small multiples (the size distribution of each grid point).
pub const PANEL: (u32, u32) = (330, 260);

pub(super) fn drawn(id: String, chart: Chart, caption: String) -> Drawing {
    drawn_sized(id, chart, caption, SIZE)
}

fn drawn_sized(id: String, chart: Chart, caption: String, size: (u32, u32)) -> Drawing {
    match plot::svg(&chart, size) {
        Ok(svg) => Drawing::Drawn(Figure {
            id,
            title: chart.title.clone(),
            caption,
            data: chart_data(&chart),
            svg,
        }),
        Err(why) => Drawing::Omitted {
            title: chart.title,
            why,
        },
    }
}

fn chart_data(c: &Chart) -> serde_json::Value {
    let series: Vec<_> = c
        .series
        .iter()
        .map(|s| {
            json!({
                "label": s.label,
                "kind": format!("{:?}", s.kind),
                "points": s.points.iter().map(|&(x, y)| [x, y]).collect::<Vec<_>>(),
                "spread": s.spread.iter().map(|&(a, b)| [a, b]).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({ "x_log": c.x.log, "y_log": c.y.log, "x_symlog": c.x.symlog, "series": series })
}

/// The κ values of the sweep, in order.
fn kappas(d: &Data) -> Vec<f64> {
    let mut k: Vec<f64> = d.points().iter().map(|(p, _)| p.kappa).collect();
    k.sort_by(f64::total_cmp);
    k.dedup();
    k
}

/// Mean and min–max over replicas of `f` at each output time, from the replicas that
/// reached it: (t, mean, lo, hi, count).
pub(super) fn across(
    d: &Data,
    reps: &[&ReplicaRun],
    f: impl Fn(&crate::store::results::TimeSeries, usize) -> f64,
) -> Vec<(f64, f64, f64, f64, usize)> {
    let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for r in reps {
        if let Some(s) = d.series.get(&r.row.run_id) {
            for i in 0..s.t.len() {
                let v = f(s, i);
                if v.is_finite() {
                    at.entry(s.t[i].to_bits()).or_default().push(v);
                }
            }
        }
    }
    let mut out: Vec<_> = at
        .into_iter()
        .map(|(t, v)| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (f64::from_bits(t), m, lo, hi, v.len())
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// At one κ, each grid point's replicas and their mean (and range) of `f` at every output
/// time t* > 0 (log-time figures), with the point's colour index.
type MeanCurve<'a> = (usize, Point, Vec<&'a ReplicaRun>, Vec<(f64, f64, f64, f64, usize)>);

fn mean_curves<'a>(
    d: &'a Data,
    k: f64,
    f: impl Fn(&crate::store::results::TimeSeries, usize) -> f64 + Copy,
) -> Vec<MeanCurve<'a>> {
    d.points()
        .into_iter()
        .filter(|(p, _)| p.kappa == k)
        .enumerate()
        .map(|(i, (p, reps))| {
            let pts = across(d, &reps, f).into_iter().filter(|q| q.0 > 0.0).collect();
            (i, p, reps, pts)
        })
        .collect()
}

/// Mean curve as a line plus its replica band.
pub(super) fn curve(label: String, i: usize, pts: &[(f64, f64, f64, f64, usize)]) -> Vec<Series> {
    let mut band = Series::new(Kind::Band, None, color(i), pts.iter().map(|p| (p.0, p.1)).collect());
    band.spread = pts.iter().map(|p| (p.2, p.3)).collect();
    vec![
        band,
        Series::new(
            Kind::Line,
            Some(label),
            color(i),
            pts.iter().map(|p| (p.0, p.1)).collect(),
        ),
    ]
}

/// The fitted power law of exponent `slope` over [lo, hi], placed through the mean curve's
/// centre in log–log coordinates within that window (the fit stores the exponent, not the
/// prefactor).
fn power_line(slope: f64, lo: f64, hi: f64, pts: &[(f64, f64)]) -> Option<Vec<(f64, f64)>> {
    let inside: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|&(t, y)| t >= lo && t <= hi && t > 0.0 && y > 0.0)
        .collect();
    if !(slope.is_finite() && lo > 0.0 && hi > lo) || inside.is_empty() {
        return None;
    }
    let c = inside.iter().map(|&(t, y)| y.ln() - slope * t.ln()).sum::<f64>() / inside.len() as f64;
    Some(vec![
        (lo, (c + slope * lo.ln()).exp()),
        (hi, (c + slope * hi.ln()).exp()),
    ])
}

/// The window of the per-replica fits of `quantity` at a point: [min lo, max hi].
fn window(d: &Data, quantity: &str, reps: &[&ReplicaRun]) -> Option<(f64, f64)> {
    let w: Vec<(f64, f64)> = d
        .replica_fits(quantity, reps)
        .filter(|f| f.value.is_finite() && f.window_lo.is_finite() && f.window_hi.is_finite())
        .map(|f| (f.window_lo, f.window_hi))
        .collect();
    if w.is_empty() {
        return None;
    }
    Some((
        w.iter().map(|x| x.0).fold(f64::INFINITY, f64::min),
        w.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max),
    ))
}

/// ⟨R⟩/⟨R⟩(0) (or N) against t* on log axes, one panel per κ, with the fitted exponent
/// line and (for ⟨R⟩) τ_c marked where the curve reaches 1.5.
fn growth(d: &Data, which: &str) -> Vec<Drawing> {
    let (ylabel, quantity, value): (&str, &str, fn(&crate::store::results::TimeSeries, usize) -> f64) = match which {
        "r" => ("⟨R⟩/⟨R⟩(0)", quantity::ALPHA, |s, i| s.r[i] / s.r[0]),
        _ => ("bubbles N", quantity::NU, |s, i| s.n[i]),
    };
    let mut out = vec![];
    for (ki, k) in kappas(d).into_iter().enumerate() {
        let mut series = vec![];
        let mut notes = vec![];
        for (i, p, reps, pts) in mean_curves(d, k, value) {
            series.extend(curve(p.label_within_kappa(), i, &pts));
            let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
            if let (Some(f), Some((lo, hi))) = (d.point_fit(quantity, &p), window(d, quantity, &reps))
                && let Some(line) = power_line(f.value, lo, hi, &xy)
            {
                let sym = if quantity == quantity::ALPHA { "α" } else { "ν" };
                series.push(Series::new(
                    Kind::Fit,
                    Some(format!("{sym} = {:.3} ({})", f.value, p.label_within_kappa())),
                    color(i),
                    line,
                ));
            }
            if which == "r"
                && let Some(f) = d.point_fit(quantity::TAU_C, &p).filter(|f| f.value.is_finite())
            {
                let kind = if f.estimate == "lower_bound" {
                    Kind::LowerBounds
                } else {
                    Kind::Points
                };
                series.push(Series::new(kind, None, color(i), vec![(f.value, 1.5)]));
                if f.estimate == "lower_bound" {
                    notes.push(format!("φ = {}: τ_c ≥ {:.3} (triangle)", p.phi, f.value));
                }
            }
        }
        let chart = Chart {
            title: format!("{ylabel} against t*, κ = {k}"),
            x: Axis::log("t* (coarsening time)"),
            y: Axis::log(ylabel),
            series,
            hlines: if which == "r" { vec![1.5] } else { vec![] },
        };
        let caption = if which == "r" {
            format!(
                "Replica mean (band: replica range) of ⟨R⟩/⟨R⟩(0); dashed: the fitted growth exponent α over its window, placed through the mean curve; dots: τ_c, where ⟨R⟩ reaches 1.5 ⟨R⟩(0) (horizontal line). {}",
                notes.join("; ")
            )
        } else {
            "Replica mean (band: replica range) of the number of bubbles; dashed: the fitted exponent ν of N ∝ t*^ν over its window.".into()
        };
        out.push(drawn(
            format!("{}-kappa{ki}", if which == "r" { "growth" } else { "count" }),
            chart,
            caption,
        ));
    }
    out
}

fn local_slopes(d: &Data) -> Vec<Drawing> {
    if d.slopes.is_empty() {
        return vec![Drawing::Omitted {
            title: "local slopes d ln⟨R⟩/d ln t*".into(),
            why: "no local_slopes.parquet: run `wetfoam fit` on the directory".into(),
        }];
    }
    let mut out = vec![];
    for (ki, k) in kappas(d).into_iter().enumerate() {
        let mut series = vec![];
        for (i, (p, reps)) in d.points().into_iter().filter(|(p, _)| p.kappa == k).enumerate() {
            let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
            for r in &reps {
                for &(t, s) in d.slopes.get(&r.row.run_id).into_iter().flatten() {
                    if s.is_finite() && t > 0.0 {
                        at.entry(t.to_bits()).or_default().push(s);
                    }
                }
            }
            let pts: Vec<(f64, f64)> = at
                .into_iter()
                .map(|(t, v)| (f64::from_bits(t), v.iter().sum::<f64>() / v.len() as f64))
                .collect();
            series.push(Series::new(Kind::Line, Some(p.label_within_kappa()), color(i), pts));
        }
        out.push(drawn(
            format!("slopes-kappa{ki}"),
            Chart {
                title: format!("local slope d ln⟨R⟩/d ln t*, κ = {k}"),
                x: Axis::log("t*"),
                y: Axis::lin("d ln⟨R⟩ / d ln t*"),
                series,
                hlines: vec![0.5],
            },
            "Replica mean of the local slope; a scaling state shows a plateau (the line marks 1/2, the growth law of the dry limit).".into(),
        ));
    }
    out
}

/// Pooled counts of the replicas per distribution time: t bits → (bin_lo, bin_hi, count).
pub(super) fn pooled(d: &Data, reps: &[&ReplicaRun]) -> BTreeMap<u64, Vec<(f64, f64, f64)>> {
    let mut at: BTreeMap<u64, Vec<(f64, f64, f64)>> = BTreeMap::new();
    for r in reps {
        for (t, bins) in d.histograms.get(&r.row.run_id).into_iter().flatten() {
            let acc = at
                .entry(*t)
                .or_insert_with(|| bins.iter().map(|b| (b.0, b.1, 0.0)).collect());
            for (a, b) in acc.iter_mut().zip(bins) {
                a.2 += b.2;
            }
        }
    }
    at
}

/// The probability density on the finite bins (the overflow bin counts in the total).
pub(super) fn density(bins: &[(f64, f64, f64)]) -> Vec<(f64, f64)> {
    let total: f64 = bins.iter().map(|b| b.2).sum::<f64>().max(1.0);
    bins.iter()
        .filter(|b| b.1.is_finite())
        .map(|b| (0.5 * (b.0 + b.1), b.2 / (total * (b.1 - b.0))))
        .collect()
}

fn bubbles(bins: &[(f64, f64, f64)]) -> usize {
    bins.iter().map(|b| b.2).sum::<f64>() as usize
}

/// The caption of one point's size distributions, with the Kolmogorov–Smirnov distances
/// between successive times where `fit` gave them.
fn distribution_caption(d: &Data, p: &Point) -> String {
    let ks: Vec<String> = d
        .fits
        .iter()
        .filter(|f| {
            f.quantity == quantity::KS_SUCCESSIVE && f.run_id.is_empty() && f.phi == p.phi && f.kappa == p.kappa
        })
        .map(|f| {
            format!(
                "{:.3} (t* {} → {})",
                f.value,
                plot::short(f.window_lo),
                plot::short(f.window_hi)
            )
        })
        .collect();
    let ks = if ks.is_empty() {
        String::new()
    } else {
        format!(
            " Kolmogorov–Smirnov distance between successive times: {}.",
            ks.join(", ")
        )
    };
    format!(
        "Pooled over replicas from the histograms table (bins of 0.1 on [0, 3)); curves that collapse at late times mark the scaling state.{ks}"
    )
}

/// The last distribution time, one curve per κ, at the highest φ every κ has (with two κ
/// or more).
fn last_by_kappa(d: &Data, points: &[(Point, Vec<&ReplicaRun>)]) -> Option<Drawing> {
    let ks = kappas(d);
    if ks.len() < 2 {
        return None;
    }
    let phi = points
        .iter()
        .map(|(p, _)| p.phi)
        .filter(|phi| {
            ks.iter()
                .all(|k| points.iter().any(|(p, _)| p.phi == *phi && p.kappa == *k))
        })
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))?;
    let series = points
        .iter()
        .filter(|(p, _)| p.phi == phi)
        .enumerate()
        .filter_map(|(i, (p, reps))| {
            let (t, v) = pooled(d, reps).into_iter().next_back()?;
            Some(Series::new(
                Kind::Line,
                Some(format!("κ = {} (t* = {})", p.kappa, plot::short(f64::from_bits(t)))),
                color(i),
                density(&v),
            ))
        })
        .collect();
    Some(drawn(
        "distribution-last".into(),
        Chart {
            title: format!("R/⟨R⟩ at the last distribution time, φ = {phi}"),
            x: Axis::lin("R/⟨R⟩"),
            y: Axis::lin("probability density"),
            series,
            hlines: vec![],
        },
        "One curve per κ at the last distribution time, pooled over replicas.".into(),
    ))
}

fn distributions(d: &Data) -> Vec<Drawing> {
    if d.histograms.values().all(|v| v.is_empty()) {
        return vec![Drawing::Omitted {
            title: "size distributions".into(),
            why: "no histograms (no distribution times, or tables of an older wetfoam)".into(),
        }];
    }
    let mut out = vec![];
    let points = d.points();
    for (ki, k) in kappas(d).into_iter().enumerate() {
        // the point of highest φ at this κ: the wettest-to-driest choice is the user's; the
        // report shows one per κ
        let Some((p, reps)) = points.iter().rfind(|(p, _)| p.kappa == k) else {
            continue;
        };
        let series = pooled(d, reps)
            .into_iter()
            .enumerate()
            .map(|(i, (t, v))| {
                Series::new(
                    Kind::Line,
                    Some(format!(
                        "t* = {} ({} bubbles)",
                        plot::short(f64::from_bits(t)),
                        bubbles(&v)
                    )),
                    color(i),
                    density(&v),
                )
            })
            .collect();
        out.push(drawn(
            format!("distribution-kappa{ki}"),
            Chart {
                title: format!("distribution of R/⟨R⟩, {}", p.label()),
                x: Axis::lin("R/⟨R⟩"),
                y: Axis::lin("probability density"),
                series,
                hlines: vec![],
            },
            distribution_caption(d, p),
        ));
    }
    out.extend(last_by_kappa(d, &points));
    out
}

/// A histogram drawn: its step line, the bin centres and their error bars (lo, hi).
struct Steps {
    line: Vec<(f64, f64)>,
    centres: Vec<(f64, f64)>,
    bars: Vec<(f64, f64)>,
}

/// A histogram as a step line over its finite bins, and its Poisson error bars at the
/// bin centres (density ± √count / (total × width)).
fn steps(bins: &[(f64, f64, f64)]) -> Steps {
    // the densities are the distribution figures' (`density`); a count's Poisson error is
    // its square root, so a bar's half-width is the density over √count
    let centres = density(bins);
    let finite: Vec<_> = bins.iter().filter(|b| b.1.is_finite()).collect();
    let line = finite
        .iter()
        .zip(&centres)
        .flat_map(|(b, c)| [(b.0, c.1), (b.1, c.1)])
        .collect();
    let bars = finite
        .iter()
        .zip(&centres)
        .map(|(b, c)| {
            let s = if b.2 > 0.0 { c.1 / b.2.sqrt() } else { 0.0 };
            (c.1 - s, c.1 + s)
        })
        .collect();
    Steps { line, centres, bars }
}

/// Small multiples: per grid point, the size distribution at the last distribution time
/// (dashed: the candidate scaling form) over that of the time before it as a step
/// histogram with Poisson error bars, once on a linear and once on a log axis (the tail).
fn distribution_panels(d: &Data) -> Vec<Drawing> {
    let mut out = vec![];
    for (pi, (p, reps)) in d.points().into_iter().enumerate() {
        let at = pooled(d, &reps);
        let mut times = at.iter().rev();
        let Some((t_last, last)) = times.next() else {
            continue;
        };
        let before = times.next();
        let (t1, t0) = (f64::from_bits(*t_last), before.map(|b| f64::from_bits(*b.0)));
        for log in [false, true] {
            let mut series = vec![];
            if let Some((_, b)) = before {
                let Steps { line, centres, bars } = steps(b);
                // no legends in the panels: the caption names both curves
                series.push(Series::new(Kind::Line, None, color(1), line));
                let mut e = Series::new(Kind::ErrorBars, None, color(1), centres);
                e.spread = bars;
                series.push(e);
            }
            let line = steps(last).line;
            series.push(Series::new(Kind::Fit, None, color(0), line));
            let suffix = if log { "-log" } else { "" };
            out.push(drawn_sized(
                format!("histogram-{pi}{suffix}"),
                Chart {
                    title: format!("{}{}", p.label(), if log { ", tail" } else { "" }),
                    x: Axis::lin("R/⟨R⟩"),
                    y: if log {
                        Axis::log("probability density")
                    } else {
                        Axis::lin("probability density")
                    },
                    series,
                    hlines: vec![],
                },
                format!(
                    "{}: R/⟨R⟩ pooled over {} replicas; {} bubbles at t* = {} (dashed blue, the last time){}. Bars: Poisson errors of the counts.{}",
                    p.label(),
                    reps.len(),
                    bubbles(last),
                    plot::short(t1),
                    before.map_or(String::new(), |(_, b)| format!(
                        ", {} at t* = {} (orange steps)",
                        bubbles(b),
                        plot::short(t0.unwrap_or(f64::NAN))
                    )),
                    if log { " Log axis: empty bins are not drawn." } else { "" }
                ),
                PANEL,
            ));
        }
    }
    out
}

/// Per-point fits against φ, one series per κ and quantity (`quantities`: name and legend
/// suffix): values with their 95% interval, lower bounds as triangles.
fn against_phi(d: &Data, quantities: &[(&str, &str)], title: &str, ylabel: &str, log_y: bool) -> Drawing {
    drawn(
        format!("{}-phi", quantities[0].0),
        against_phi_chart(d, quantities, title, ylabel, log_y),
        "Per grid point, from fits.parquet: dots with their 95% interval; triangles are lower bounds (replicas ended before the event).".into(),
    )
}

/// Per family of points across φ (one curve each), the grid-point rows of `quantities`.
/// Per-point fit rows across φ as drawn: values with their 95% intervals (a side without
/// one drawn at the value), and lower bounds as triangles, each named in the legend.
pub(super) fn per_phi(name: &str, c: plotters::style::RGBColor, rows: Vec<&super::data::Fit>) -> Vec<Series> {
    let (vals, bounds): (Vec<_>, Vec<_>) = rows.into_iter().partition(|f| f.estimate != "lower_bound");
    let mut s = Series::new(
        Kind::ErrorBars,
        (!vals.is_empty()).then(|| name.to_string()),
        c,
        vals.iter().map(|f| (f.phi, f.value)).collect(),
    );
    s.spread = vals
        .iter()
        .map(|f| {
            let lo = if f.ci_low.is_finite() { f.ci_low } else { f.value };
            let hi = if f.ci_high.is_finite() { f.ci_high } else { f.value };
            (lo, hi)
        })
        .collect();
    let mut out = vec![s];
    if !bounds.is_empty() {
        out.push(Series::new(
            Kind::LowerBounds,
            Some(format!("{name}, lower bound")),
            c,
            bounds.iter().map(|f| (f.phi, f.value)).collect(),
        ));
    }
    out
}

fn against_phi_chart(d: &Data, quantities: &[(&str, &str)], title: &str, ylabel: &str, log_y: bool) -> Chart {
    let mut series = vec![];
    let families = d.phi_families();
    for (i, (family, k)) in families.iter().enumerate() {
        for (qi, (quantity, suffix)) in quantities.iter().enumerate() {
            let rows: Vec<_> = d
                .fits
                .iter()
                .filter(|f| f.quantity == *quantity && f.run_id.is_empty() && f.kappa == *k && f.phi.is_finite())
                .filter(|f| f.point_id.is_empty() || phi_family(&f.point_id) == *family)
                .filter(|f| f.value.is_finite())
                .collect();
            if rows.is_empty() {
                continue;
            }
            let name = format!("{}{suffix}", family_label(family, *k));
            series.extend(per_phi(&name, color(i + qi * families.len()), rows));
        }
    }
    Chart {
        title: title.into(),
        x: Axis::lin("gas fraction φ"),
        y: if log_y { Axis::log(ylabel) } else { Axis::lin(ylabel) },
        series,
        hlines: vec![],
    }
}

/// A family of points across φ as a legend names it: its axes, or κ alone.
fn family_label(family: &str, kappa: f64) -> String {
    if family.is_empty() || family == format!("kappa={kappa}") || family == crate::store::tables::SINGLE_POINT {
        return format!("κ = {kappa}");
    }
    let p = Point {
        phi: f64::NAN,
        kappa,
        eps_k: f64::NAN,
        n: f64::NAN,
        dynamics: String::new(),
        id: family.into(),
    };
    p.label()
}

/// How far apart in φ the arrest fractions of the families are drawn at one φ.
const ARREST_DODGE: f64 = 0.003;

/// The fraction of replicas that arrested against φ, one curve per family (e.g. per N), with
/// each family's boundary in the caption; only for directories with quasistatic replicas.
fn arrest(d: &Data) -> Option<Drawing> {
    if !d.fits.iter().any(|f| f.quantity == quantity::ARREST_FRACTION) {
        return None;
    }
    let mut caption = vec![
        "Per grid point, from fits.parquet: the fraction of replicas whose gas exchange stopped (arrested), with its Clopper–Pearson 95% interval.".to_string(),
    ];
    for f in d.fits.iter().filter(|f| f.quantity == quantity::ARREST_BOUNDARY) {
        let who = family_label(&f.point_id, f.kappa);
        caption.push(if f.value.is_finite() {
            format!(
                "{who}: the fraction falls through ½ at φ_a = {:.4} {} (logistic fit, 95% profile-likelihood interval).",
                f.value,
                interval_text(f.ci_low, f.ci_high, |x| format!("{x:.4}"))
            )
        } else {
            format!("{who}: no boundary ({}).", f.note)
        });
    }
    let mut chart = against_phi_chart(
        d,
        &[(quantity::ARREST_FRACTION, "")],
        "fraction of replicas that arrest against φ",
        "arrested fraction",
        false,
    );
    // families share their φ: set them side by side so that no bar hides another
    let k = chart.series.len();
    if k > 1 {
        let gap = ARREST_DODGE / (k - 1) as f64;
        for (i, s) in chart.series.iter_mut().enumerate() {
            let dx = (i as f64 - 0.5 * (k - 1) as f64) * gap;
            s.points.iter_mut().for_each(|p| p.0 += dx);
        }
        caption.push(format!(
            "Curves are set side by side, spread over {ARREST_DODGE} in φ, so that their bars do not overlap."
        ));
    }
    Some(drawn("arrest-phi".into(), chart, caption.join(" ")))
}

/// One family's `stopped_boundary` row with what its replicas say of it.
struct StopBoundary<'a> {
    row: &'a super::data::Fit,
    eps_k: f64,
    n: f64,
    quasistatic: bool,
}

/// The `stopped_boundary` rows of `d`, each with its family's mode, ε_K and N (from the
/// family's replicas; a row whose replicas are gone is left out).
fn stop_boundaries(d: &Data) -> Vec<StopBoundary<'_>> {
    let mut out = vec![];
    for row in d.fits.iter().filter(|f| f.quantity == quantity::STOPPED_BOUNDARY) {
        let of: Vec<&Point> = d
            .replicas
            .iter()
            .map(|r| &r.point)
            .filter(|p| p.kappa == row.kappa && phi_family(&p.id) == row.point_id)
            .collect();
        let Some(first) = of.first() else { continue };
        out.push(StopBoundary {
            row,
            eps_k: first.eps_k,
            n: first.n,
            quasistatic: first.dynamics == "quasistatic",
        });
    }
    out
}

/// Where coarsening stops against ε_K (`stopped_boundary`, the record's rule, the same in
/// both modes): per (κ, N) the overdamped families at their ε_K, with their intervals, and
/// the quasistatic families' boundary across the plot as the limit (ε_K → 0). A boundary
/// beyond a family's scan is drawn as a bound at its end. Drawn from one directory, or
/// from the sides of a comparison together; only where an overdamped boundary has a
/// quasistatic one or another ε_K to stand beside.
pub(super) fn stopped_against_eps_k(sides: &[&Data]) -> Option<Drawing> {
    let all: Vec<StopBoundary<'_>> = sides.iter().flat_map(|d| stop_boundaries(d)).collect();
    let finite: Vec<&StopBoundary<'_>> = all.iter().filter(|b| !b.quasistatic && b.eps_k > 0.0).collect();
    let mut eps: Vec<f64> = finite.iter().map(|b| b.eps_k).collect();
    eps.sort_by(f64::total_cmp);
    eps.dedup();
    if finite.is_empty() || (eps.len() < 2 && all.iter().all(|b| !b.quasistatic)) {
        return None;
    }
    // whole decades, with room on either side, so that the log axis has its labelled ticks
    let span = (
        10f64.powf((eps[0] / 2.0).log10().floor()),
        10f64.powf((eps[eps.len() - 1] * 2.0).log10().ceil()),
    );
    let mut groups: Vec<(u64, u64)> = all.iter().map(|b| (b.row.kappa.to_bits(), b.n.to_bits())).collect();
    groups.sort_unstable();
    groups.dedup();
    let mut series = vec![];
    let mut caption = vec!["From fits.parquet: stopped_boundary, the φ where the fraction of replicas whose coarsening stopped by the end of the run falls through ½ (the same rule in both modes: the run reached t_end or arrested, and at its last record the gas exchange per bubble was below 10⁻³ R̄² per unit t*). Bars: 95% profile-likelihood intervals (to the value where open). ▽: no replica of the family stopped, the boundary lies below the triangle, at the family's smallest φ; △: every replica stopped, it lies above.".to_string()];
    for (gi, (kb, nb)) in groups.iter().enumerate() {
        series.extend(stop_series(
            &all,
            f64::from_bits(*kb),
            f64::from_bits(*nb),
            color(gi),
            span,
        ));
    }
    for b in &all {
        let mode = if b.quasistatic {
            "quasistatic".to_string()
        } else {
            format!("ε_K = {}", b.eps_k)
        };
        let r = b.row;
        caption.push(if r.value.is_finite() {
            let ci = match interval_text(r.ci_low, r.ci_high, |x| format!("{x:.4}")) {
                open if open == "–" => "(interval open on both sides)".to_string(),
                ci => ci,
            };
            // the fit's note qualifies the value (replicas, open sides, doubtful stops)
            format!(
                "κ = {}, N = {}, {mode}: φ = {:.4} {ci} ({}).",
                r.kappa, b.n, r.value, r.note
            )
        } else {
            format!("κ = {}, N = {}, {mode}: {}.", r.kappa, b.n, r.note)
        });
    }
    let chart = Chart {
        title: "where coarsening stops, against ε_K".into(),
        x: Axis::log("rate ratio ε_K"),
        y: Axis::lin("gas fraction φ"),
        series,
        hlines: vec![],
    };
    Some(drawn("stopped-eps-k".into(), chart, caption.join(" ")))
}

/// The series of one (κ, N): the quasistatic limit as a band with its line across `span`,
/// the overdamped boundaries as points with bars, and the bounds.
fn stop_series(
    all: &[StopBoundary<'_>],
    kappa: f64,
    n: f64,
    c: plotters::style::RGBColor,
    span: (f64, f64),
) -> Vec<Series> {
    let mut series = vec![];
    let who = format!("κ = {kappa}, N = {n}");
    let mine = |q: bool| {
        all.iter()
            .filter(move |b| b.quasistatic == q && b.row.kappa == kappa && b.n == n)
    };
    let bar = |r: &super::data::Fit| {
        let lo = if r.ci_low.is_finite() { r.ci_low } else { r.value };
        let hi = if r.ci_high.is_finite() { r.ci_high } else { r.value };
        (lo, hi)
    };
    for b in mine(true).filter(|b| b.row.value.is_finite()) {
        let v = b.row.value;
        let mut band = Series::new(Kind::Band, None, c, vec![(span.0, v), (span.1, v)]);
        band.spread = vec![bar(b.row); 2];
        series.push(band);
        let line = vec![(span.0, v), (span.1, v)];
        series.push(Series::new(
            Kind::Fit,
            Some(format!("{who}, quasistatic limit")),
            c,
            line,
        ));
    }
    let (mut fitted, mut below, mut above) = (vec![], vec![], vec![]);
    for b in mine(false).filter(|b| b.eps_k > 0.0) {
        // a boundary beyond the scan has no value and the one bounded side of its interval
        let r = b.row;
        if r.value.is_finite() {
            fitted.push((b.eps_k, r.value, bar(r)));
        } else if r.ci_high.is_finite() {
            below.push((b.eps_k, r.ci_high));
        } else if r.ci_low.is_finite() {
            above.push((b.eps_k, r.ci_low));
        }
    }
    let label = (!fitted.is_empty()).then(|| format!("{who}, overdamped"));
    let mut bars = Series::new(Kind::ErrorBars, label, c, fitted.iter().map(|f| (f.0, f.1)).collect());
    bars.spread = fitted.iter().map(|f| f.2).collect();
    series.push(bars);
    for (kind, pts, what) in [(Kind::UpperBounds, below, "below"), (Kind::LowerBounds, above, "above")] {
        if !pts.is_empty() {
            series.push(Series::new(kind, Some(format!("{who}, overdamped, {what}")), c, pts));
        }
    }
    series
}

fn divergence(d: &Data) -> Vec<Drawing> {
    let mut out = vec![];
    for (ki, (family, k)) in d.phi_families().into_iter().enumerate() {
        let of = if family.is_empty() || family == format!("kappa={k}") {
            format!("κ = {k}")
        } else {
            family.clone()
        };
        let (Some(pc), Some(beta), Some(amp)) = (
            d.sweep_fit(quantity::PHI_C, &family, k),
            d.sweep_fit(quantity::BETA, &family, k),
            d.sweep_fit("tau_c_amplitude", &family, k),
        ) else {
            out.push(Drawing::Omitted {
                title: format!("τ_c against φ − φ_c, {of}"),
                why: "no divergence fit in fits.parquet (it needs several φ above the jamming bracket at κ = 0)".into(),
            });
            continue;
        };
        let mut series = vec![];
        let mut xs = vec![];
        for (i, q) in [quantity::TAU_C, quantity::TAU_C_NR].into_iter().enumerate() {
            let rows: Vec<_> = d
                .fits
                .iter()
                .filter(|f| f.quantity == q && f.run_id.is_empty() && f.kappa == k && f.phi > pc.value)
                .filter(|f| f.point_id.is_empty() || phi_family(&f.point_id) == family)
                .filter(|f| f.value.is_finite())
                .collect();
            let (vals, bounds): (Vec<_>, Vec<_>) = rows.into_iter().partition(|f| f.estimate != "lower_bound");
            xs.extend(vals.iter().chain(&bounds).map(|f| f.phi - pc.value));
            let name = if q == quantity::TAU_C { "τ_c" } else { "τ_c^nr" };
            series.push(Series::new(
                Kind::Points,
                Some(name.into()),
                color(i),
                vals.iter().map(|f| (f.phi - pc.value, f.value)).collect(),
            ));
            series.push(Series::new(
                Kind::LowerBounds,
                (!bounds.is_empty()).then(|| format!("{name} (lower bound)")),
                color(i),
                bounds.iter().map(|f| (f.phi - pc.value, f.value)).collect(),
            ));
        }
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() && hi > lo {
            series.push(Series::new(
                Kind::Fit,
                Some(format!("fit: φ_c = {:.4}, β = {:.2}", pc.value, beta.value)),
                color(0),
                vec![
                    (lo, amp.value * lo.powf(-beta.value)),
                    (hi, amp.value * hi.powf(-beta.value)),
                ],
            ));
        }
        out.push(drawn(
            format!("divergence-kappa{ki}"),
            Chart {
                title: format!("τ_c against φ − φ_c, {of}"),
                x: Axis::log("φ − φ_c"),
                y: Axis::log("τ_c (t*)"),
                series,
                hlines: vec![],
            },
            format!(
                "Per-point τ_c (and τ_c from ⟨R⟩ without rattlers), triangles lower bounds; dashed: τ_c = A (φ − φ_c)^(−β) with the fitted A, φ_c {} and β {} (95%; an open side is one the data do not bound).",
                interval_text(pc.ci_low, pc.ci_high, |x| format!("{x:.4}")),
                interval_text(beta.ci_low, beta.ci_high, |x| format!("{x:.2}"))
            ),
        ));
    }
    out
}

fn coordination(d: &Data) -> Vec<Drawing> {
    let mut out = vec![];
    for (ki, k) in kappas(d).into_iter().enumerate() {
        // the rattler fraction: how a packing loses its film network (in both dynamics
        // modes, which a dynamics axis labels apart)
        let mut series = vec![];
        for (i, p, _, pts) in mean_curves(d, k, |s, i| s.rattlers[i]) {
            series.extend(curve(p.label_within_kappa(), i, &pts));
        }
        out.push(drawn(
            format!("rattlers-kappa{ki}"),
            Chart {
                title: format!("rattler fraction against t*, κ = {k}"),
                x: Axis::log("t*"),
                y: Axis::lin("fraction of bubbles that are rattlers"),
                series,
                hlines: vec![],
            },
            "Replica mean (band: replica range) of the fraction of bubbles with fewer than 3 contacts among non-rattlers. Rattlers exchange no gas through films, so at κ = 0 a fraction that reaches 1 means coarsening has stopped.".into(),
        ));
        let mut series = vec![];
        for (i, p, _, pts) in mean_curves(d, k, |s, i| s.z[i] - 4.0) {
            series.extend(curve(p.label_within_kappa(), i, &pts));
        }
        out.push(drawn(
            format!("z-kappa{ki}"),
            Chart {
                title: format!("z − 4 against t*, κ = {k}"),
                x: Axis::log("t*"),
                y: Axis::lin("z − 4 (mean contacts of non-rattlers − 4)"),
                series,
                hlines: vec![0.0],
            },
            "Replica mean over the replicas that still have a backbone (band: their range); the packing unjams where the curve crosses zero. A replica without a backbone (every bubble a rattler) has no z and drops out of the mean: the next figure shows how many keep one.".into(),
        ));
        // z exists only with a backbone: how many replicas still have one
        let lost = d.points().into_iter().filter(|(p, _)| p.kappa == k).any(|(_, reps)| {
            reps.iter()
                .filter_map(|r| d.series.get(&r.row.run_id))
                .any(|s| s.z.iter().any(|z| z.is_nan()))
        });
        if !lost {
            out.push(Drawing::Omitted {
                title: format!("replicas with a backbone, κ = {k}"),
                why: "every replica keeps a backbone at every output".into(),
            });
            continue;
        }
        let mut series = vec![];
        for (i, p, _, pts) in mean_curves(d, k, |s, i| if s.z[i].is_nan() { 0.0 } else { 1.0 }) {
            series.push(Series::new(
                Kind::Line,
                Some(p.label_within_kappa()),
                color(i),
                pts.iter().map(|q| (q.0, q.1)).collect(),
            ));
        }
        out.push(drawn(
            format!("backbone-kappa{ki}"),
            Chart {
                title: format!("replicas with a backbone, κ = {k}"),
                x: Axis::log("t*"),
                y: Axis::lin("fraction of replicas with non-rattlers"),
                series,
                hlines: vec![],
            },
            "Fraction of the replicas still running at t* whose packing has a backbone (a bubble with 3 or more contacts among non-rattlers); without one z is undefined.".into(),
        ));
    }
    out
}

/// The two exchange channels: continuous-phase over film exchange against t*, per κ > 0.
fn channels(d: &Data) -> Vec<Drawing> {
    let mut out = vec![];
    for (ki, k) in kappas(d).into_iter().enumerate().filter(|(_, k)| *k > 0.0) {
        let mut series = vec![];
        for (i, p, _, pts) in mean_curves(d, k, |s, i| s.continuous[i] / s.film[i]) {
            series.extend(curve(p.label_within_kappa(), i, &pts));
        }
        out.push(drawn(
            format!("channels-kappa{ki}"),
            Chart {
                title: format!("continuous-phase / film exchange, κ = {k}"),
                x: Axis::log("t*"),
                y: Axis::log("Σ|dV/dt*| continuous / Σ|dV/dt*| films"),
                series,
                hlines: vec![1.0],
            },
            "Ratio of the gas moved through the continuous phase to that moved through films (replica mean, band: range); above 1 the continuous phase dominates.".into(),
        ));
    }
    if out.is_empty() {
        out.push(Drawing::Omitted {
            title: "continuous-phase / film exchange".into(),
            why: "every grid point has κ = 0 (no continuous-phase exchange)".into(),
        });
    }
    out
}

/// Film chord against overlap at t* = 0, one dot per replica: small overlaps ε give
/// A ≈ 2 (R ε)^½, the paper's A ∝ Δφ^½.
fn films(d: &Data) -> Drawing {
    let mut series = vec![];
    let mut all = vec![];
    for (i, k) in kappas(d).into_iter().enumerate() {
        // in units of R̄: packings of different R̄ compare
        let pts: Vec<(f64, f64)> = d
            .points()
            .into_iter()
            .filter(|(p, _)| p.kappa == k)
            .flat_map(|(_, reps)| {
                reps.into_iter()
                    .filter_map(|r| d.series.get(&r.row.run_id).map(|s| (s, r.row.mean_radius)))
            })
            .filter(|(s, rbar)| !s.t.is_empty() && s.t[0] == 0.0 && *rbar > 0.0)
            .map(|(s, rbar)| (s.overlap[0] / rbar, s.chord[0] / rbar))
            .collect();
        all.extend(pts.iter().copied());
        // the first κ as rings around the others' dots: paired packings put every κ on the
        // same places
        let kind = if i == 0 { Kind::Rings } else { Kind::Points };
        series.push(Series::new(kind, Some(format!("κ = {k}")), color(i), pts));
    }
    // the slope-½ guide A ∝ ε^½, through the geometric mean of the data
    let good: Vec<(f64, f64)> = all.into_iter().filter(|p| p.0 > 0.0 && p.1 > 0.0).collect();
    if good.len() >= 2 {
        let (lx, ly) = good.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0.ln(), a.1 + p.1.ln()));
        let (cx, cy) = (lx / good.len() as f64, ly / good.len() as f64);
        let lo = good.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let hi = good.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        if hi > lo {
            let at = |x: f64| (x, (cy + 0.5 * (x.ln() - cx)).exp());
            series.push(Series::new(
                Kind::Fit,
                Some("slope ½: A ∝ ε^½".into()),
                color(7),
                vec![at(lo), at(hi)],
            ));
        }
    }
    drawn(
        "films".into(),
        Chart {
            title: "mean film chord against mean overlap at t* = 0".into(),
            x: Axis::log("mean overlap ε = R_i + R_j − d (R̄)"),
            y: Axis::log("mean chord A_ij (R̄)"),
            series,
            hlines: vec![],
        },
        "One mark per replica (its prepared packing), lengths in units of R̄; wetter packings overlap less. \
         Rings: the first κ; dots: the others (grid points that share a packing lie on each other). \
         Dashed: the slope ½ of A ∝ ε^½, drawn through the data's geometric mean (a guide, not a fit)."
            .into(),
    )
}

fn moduli(d: &Data) -> Vec<Drawing> {
    if d.moduli.is_empty() {
        return vec![Drawing::Omitted {
            title: "G'(ω) and G''(ω)".into(),
            why: "no moduli in this sweep (it has no [mechanics] section)".into(),
        }];
    }
    let mut out = vec![];
    for (pi, (p, reps)) in d.points().into_iter().enumerate() {
        // mean over replicas per (age, ω)
        let mut at: BTreeMap<u64, BTreeMap<u64, Vec<(f64, f64)>>> = BTreeMap::new();
        for ((id, t), rows) in &d.moduli {
            if reps.iter().any(|r| &r.row.run_id == id) {
                for &(w, g1, g2) in rows {
                    at.entry(*t).or_default().entry(w.to_bits()).or_default().push((g1, g2));
                }
            }
        }
        if at.is_empty() {
            continue;
        }
        let (mut series, mut crossings) = (vec![], vec![]);
        for (i, (t, by_w)) in at.into_iter().enumerate() {
            let mean = |f: fn(&(f64, f64)) -> f64| -> Vec<(f64, f64)> {
                by_w.iter()
                    .map(|(w, v)| (f64::from_bits(*w), v.iter().map(f).sum::<f64>() / v.len() as f64))
                    .collect()
            };
            let age = plot::short(f64::from_bits(t));
            let (g1, g2) = (mean(|g| g.0), mean(|g| g.1));
            crossings.extend(crossing(&g1, &g2));
            series.push(Series::new(Kind::Line, Some(format!("G' at t* = {age}")), color(i), g1));
            series.push(Series::new(
                Kind::Points,
                Some(format!("G'' at t* = {age}")),
                color(i),
                g2,
            ));
        }
        let at_cross = if crossings.is_empty() {
            " G' and G'' do not cross in the ω range.".to_string()
        } else {
            let w: Vec<String> = crossings.iter().map(|c| plot::short(c.0)).collect();
            format!(" Crosses: G' = G'' (at ω = {}).", w.join(", "))
        };
        if !crossings.is_empty() {
            series.push(Series::new(Kind::Crosses, Some("G' = G''".into()), color(0), crossings));
        }
        out.push(drawn(
            format!("moduli-{pi}"),
            Chart {
                title: format!("G'(ω) and G''(ω), {}", p.label()),
                x: Axis::log("ω (1 / mechanical time)"),
                y: Axis::log("G', G'' (F0 / length)"),
                series,
                hlines: vec![],
            },
            format!(
                "Storage (lines) and loss (dots) moduli of the frozen states, mean over replicas, one colour per age.{at_cross}"
            ),
        ));
    }
    out
}

/// Where two curves on the same ω grid cross: ω and the modulus there, interpolated
/// linearly in ln ω and ln G between the two grid points where G' − G'' changes sign.
fn crossing(g1: &[(f64, f64)], g2: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let d: Vec<(f64, f64, f64)> = g1
        .iter()
        .zip(g2)
        .filter(|(a, b)| a.0 == b.0 && a.0 > 0.0 && a.1 > 0.0 && b.1 > 0.0)
        .map(|(a, b)| (a.0.ln(), a.1.ln(), b.1.ln()))
        .collect();
    d.windows(2)
        .filter_map(|w| {
            let ((x0, a0, b0), (x1, a1, b1)) = (w[0], w[1]);
            let (e0, e1) = (a0 - b0, a1 - b1);
            if e0 == 0.0 {
                return Some((x0.exp(), a0.exp()));
            }
            (e0 * e1 < 0.0).then(|| {
                let s = e0 / (e0 - e1);
                ((x0 + s * (x1 - x0)).exp(), (a0 + s * (a1 - a0)).exp())
            })
        })
        .collect()
}

/// τ_r per age, the mean over the replicas `reps` of one grid point; a state that is not a
/// stable minimum (a saddle) is left out of means and collapse.
fn mean_tau_r(d: &Data, reps: &[&ReplicaRun]) -> Vec<(f64, f64)> {
    let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for m in &d.mechanics {
        if reps.iter().any(|r| r.row.run_id == m.run_id) && m.tau_r.is_finite() && m.stable {
            at.entry(m.t.to_bits()).or_default().push(m.tau_r);
        }
    }
    at.into_iter()
        .map(|(t, v)| (f64::from_bits(t), v.iter().sum::<f64>() / v.len() as f64))
        .collect()
}

/// The age axis of the τ_r curves, and what the caption says of it. An age of 0 (the fresh
/// packing) is kept: a symmetric log axis, linear up to the smallest positive age.
fn age_axis(series: &[Series]) -> (Axis, String) {
    let ages: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).collect();
    let first = ages.iter().copied().filter(|&a| a > 0.0).fold(f64::INFINITY, f64::min);
    if ages.contains(&0.0) {
        let c = if first.is_finite() { first } else { 1.0 };
        (
            Axis::symlog("age t*", c),
            format!(
                " The age axis is logarithmic beyond t* = {} and linear below it, so that age 0 is drawn.",
                plot::short(c)
            ),
        )
    } else {
        (Axis::log("age t*"), String::new())
    }
}

fn relaxation(d: &Data) -> Vec<Drawing> {
    if d.mechanics.is_empty() {
        return vec![Drawing::Omitted {
            title: "τ_r against age".into(),
            why: "no mechanics table in this sweep".into(),
        }];
    }
    let unstable: Vec<&super::data::Mechanics> = d
        .mechanics
        .iter()
        .filter(|m| !m.stable && m.tau_r.is_finite())
        .collect();
    let mut out = vec![];
    let mut collapse = vec![];
    let beta = d
        .fits
        .iter()
        .find(|f| f.quantity == quantity::BETA_COLLAPSE && f.value.is_finite());
    let phi_c = d
        .fits
        .iter()
        .find(|f| f.quantity == quantity::PHI_C && f.value.is_finite());
    let mut series = vec![];
    for (i, (p, reps)) in d.points().into_iter().enumerate() {
        let pts = mean_tau_r(d, &reps);
        if let (Some(b), Some(pc)) = (beta, phi_c)
            && p.phi > pc.value
        {
            let s = (p.phi - pc.value).powf(b.value);
            collapse.push(Series::new(
                Kind::Points,
                Some(p.label()),
                color(i),
                pts.iter().map(|&(t, tau)| (t * s, tau * s)).collect(),
            ));
        }
        series.push(Series::new(Kind::Line, Some(p.label()), color(i), pts));
    }
    let note = if unstable.is_empty() {
        String::new()
    } else {
        format!(
            " {} frozen states that are not stable minima (saddles: the stiffness has a negative mode) are left out.",
            unstable.len()
        )
    };
    let (x, axis_note) = age_axis(&series);
    out.push(drawn(
        "tau-r".into(),
        Chart {
            title: "relaxation time τ_r against age".into(),
            x,
            y: Axis::log("τ_r (mechanical time)"),
            series,
            hlines: vec![],
        },
        format!("Mean over replicas per grid point.{axis_note}{note}"),
    ));
    if collapse.is_empty() {
        out.push(Drawing::Omitted {
            title: "collapse of τ_r".into(),
            why: "no collapse exponent β (or no φ_c) in fits.parquet".into(),
        });
    } else {
        let b = beta.expect("collapse needs β").value;
        out.push(drawn(
            "tau-r-collapse".into(),
            Chart {
                title: format!("collapse of τ_r with β = {b:.2}"),
                x: Axis::log("t* (φ − φ_c)^β"),
                y: Axis::log("τ_r (φ − φ_c)^β"),
                series: collapse,
                hlines: vec![],
            },
            format!("The curves of τ_r(t*) rescaled by (φ − φ_c)^β with the fitted β.{note}"),
        ));
    }
    out
}

fn pictures(d: &Data) -> Vec<Drawing> {
    let mut out = vec![];
    for (pi, (p, reps)) in d.points().into_iter().enumerate().take(8) {
        let Some((rep, snaps)) = reps.iter().find_map(|r| d.snapshots.get(&r.row.run_id).map(|s| (r, s))) else {
            continue;
        };
        let (Some(first), Some(last)) = (snaps.first(), snaps.last()) else {
            continue;
        };
        let mut frames: Vec<&super::data::SnapshotTable> = vec![first];
        if last.t != first.t {
            frames.push(last);
        }
        for (fi, s) in frames.into_iter().enumerate() {
            let mean = s.r.iter().sum::<f64>() / s.r.len().max(1) as f64;
            let disks: Vec<_> = (0..s.r.len())
                .map(|i| plot::Disk {
                    x: s.x[i],
                    y: s.y[i],
                    r: s.r[i],
                    value: s.r[i] / mean,
                    hollow: s.rattler[i],
                })
                .collect();
            let rattlers = s.rattler.iter().filter(|r| **r).count();
            let title = format!(
                "{}, t* = {}, N = {}, {rattlers} rattlers",
                p.label(),
                plot::short(s.t),
                s.r.len()
            );
            let id = format!("snapshot-{pi}-{fi}");
            match plot::bubbles(
                &id,
                &title,
                (s.lx, s.ly),
                &disks,
                (0.3, 2.0, "R/⟨R⟩"),
                (rep.row.mean_radius, "R̄"),
                360,
            ) {
                Ok(svg) => out.push(Drawing::Drawn(Figure {
                    id,
                    title: title.clone(),
                    caption: "Bubbles in the periodic box (bubbles that cross its edge drawn where they \
                              enter again), coloured by R/⟨R⟩; rattlers drawn hollow. The bar below is a \
                              length in R̄, the mean initial radius."
                        .into(),
                    svg,
                    data: json!({ "bubbles": s.r.len(), "rattlers": rattlers }),
                })),
                Err(why) => out.push(Drawing::Omitted { title, why }),
            }
        }
    }
    if out.is_empty() {
        out.push(Drawing::Omitted {
            title: "configuration pictures".into(),
            why: "no snapshots in this sweep".into(),
        });
    }
    out
}

/// Every figure of the report, in the order of the page.
pub fn all(d: &Data) -> Vec<Drawing> {
    let mut out = vec![];
    out.extend(growth(d, "r"));
    out.extend(growth(d, "n"));
    out.extend(local_slopes(d));
    out.extend(distributions(d));
    out.extend(distribution_panels(d));
    if d.has_fits {
        out.push(against_phi(
            d,
            &[(quantity::ALPHA, "")],
            "growth exponent α against φ",
            "α",
            false,
        ));
        out.push(against_phi(
            d,
            &[(quantity::TAU_C, ""), (quantity::TAU_C_N, ", from N")],
            "coarsening time τ_c against φ (from ⟨R⟩ and from N)",
            "τ_c (t*)",
            true,
        ));
        out.extend(divergence(d));
        out.extend(arrest(d));
        out.extend(stopped_against_eps_k(&[d]));
    } else {
        out.push(Drawing::Omitted {
            title: "fits against φ".into(),
            why: "no fits.parquet: run `wetfoam fit` on the directory".into(),
        });
    }
    out.extend(coordination(d));
    out.extend(channels(d));
    out.push(films(d));
    out.extend(moduli(d));
    out.extend(relaxation(d));
    out.extend(pictures(d));
    out
}

/// A grid point's parameters in full, for the summary's list of points.
pub fn describe(p: &Point) -> String {
    let all = format!(
        "φ = {}, κ = {}, N = {}, ε_K = {}, {}",
        p.phi, p.kappa, p.n, p.eps_k, p.dynamics
    );
    if p.id.is_empty() {
        all
    } else {
        format!("{} ({all})", p.id)
    }
}
