//! `wetfoam compare`: several results directories, or the values of one axis in one
//! directory (`--by eps_k`), drawn on one page. Grid points are matched by their point_id
//! without the compared axis; for each match the page overlays ⟨R⟩(t*), N(t*), z(t*) and
//! the size distribution at the last time, and across φ it overlays α and τ_c. The
//! differences of the fitted quantities, in combined standard errors, are computed by the
//! caller (the fit layer's statistical check) and shown as given.

use super::data::{Data, Fit, ReplicaRun};
use super::figures::{Drawing, across, curve, density, drawn, per_phi, pooled};
use super::plot::{Axis, Chart, Kind, Series, color};
use crate::store::fits::quantity;
use crate::store::results::TimeSeries;
use std::collections::BTreeMap;

/// One side of a comparison: a directory, or the replicas of one value of the axis.
pub struct Side {
    pub label: String,
    /// The value of the compared axis (`--by`) the side holds; None for a directory.
    pub value: Option<String>,
    pub data: Data,
}

/// `point_id` without `axis` (its grid point as matched across sides).
pub fn without_axis(point_id: &str, axis: Option<&str>) -> String {
    let Some(axis) = axis else {
        return point_id.to_string();
    };
    point_id
        .split(' ')
        .filter(|a| a.split_once('=').is_none_or(|(k, _)| k != axis))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The value of `axis` in a point_id.
pub fn axis_value<'a>(point_id: &'a str, axis: &str) -> Option<&'a str> {
    point_id
        .split(' ')
        .find_map(|a| a.split_once('=').filter(|(k, _)| *k == axis).map(|(_, v)| v))
}

/// The replicas of `d`, split by the value of `axis` into one side per value (in the
/// order they first appear), each with its own time series, histograms and fits.
pub fn split(mut d: Data, axis: &str) -> Result<Vec<Side>, String> {
    let mut values: Vec<String> = vec![];
    for r in &d.replicas {
        let v = axis_value(&r.point.id, axis)
            .ok_or_else(|| format!("`{axis}` is not an axis of this sweep (grid point {:?})", r.point.id))?;
        if !values.iter().any(|x| x == v) {
            values.push(v.to_string());
        }
    }
    if values.len() < 2 {
        return Err(format!("`{axis}` takes one value here: nothing to compare"));
    }
    let mut sides = vec![];
    for v in values {
        let has = |id: &str| axis_value(id, axis) == Some(v.as_str());
        let replicas: Vec<ReplicaRun> = d.replicas.iter().filter(|r| has(&r.point.id)).cloned().collect();
        let mut side = Data::default();
        for r in &replicas {
            if let Some(s) = d.series.remove(&r.row.run_id) {
                side.series.insert(r.row.run_id.clone(), s);
            }
            if let Some(h) = d.histograms.remove(&r.row.run_id) {
                side.histograms.insert(r.row.run_id.clone(), h);
            }
        }
        side.fits = d.fits.iter().filter(|f| has(&f.point_id)).cloned().collect();
        side.has_fits = d.has_fits;
        side.replicas = replicas;
        sides.push(Side {
            label: format!("{axis} = {v}"),
            value: Some(v),
            data: side,
        });
    }
    Ok(sides)
}

type Value = fn(&TimeSeries, usize) -> f64;

/// The page's figures.
pub fn figures(sides: &[Side], axis: Option<&str>) -> Vec<Drawing> {
    let mut out = vec![];
    let keys = common_points(sides, axis);
    if keys.is_empty() {
        out.push(Drawing::Omitted {
            title: "curves side by side".into(),
            why: "no grid point is common to every side".into(),
        });
    }
    const SHOWN: usize = 6;
    for (ki, key) in keys.iter().enumerate().take(SHOWN) {
        out.extend(point_figures(sides, axis, key, ki));
    }
    if keys.len() > SHOWN {
        out.push(Drawing::Omitted {
            title: format!("curves of the other {} grid points", keys.len() - SHOWN),
            why: format!("the page draws the first {SHOWN}; the differences below cover all"),
        });
    }
    for (q, ylabel, log_y) in [(quantity::ALPHA, "α", false), (quantity::TAU_C, "τ_c (t*)", true)] {
        out.push(against_phi(sides, q, ylabel, log_y));
    }
    let data: Vec<&Data> = sides.iter().map(|s| &s.data).collect();
    out.extend(super::figures::stopped_against_eps_k(&data));
    out
}

/// The grid points (without `axis`) in the first side's order that every side has.
fn common_points(sides: &[Side], axis: Option<&str>) -> Vec<String> {
    let mut keys: Vec<String> = vec![];
    for (p, _) in sides[0].data.points() {
        let k = without_axis(&p.id, axis);
        if !keys.contains(&k)
            && sides
                .iter()
                .all(|s| s.data.points().iter().any(|(q, _)| without_axis(&q.id, axis) == k))
        {
            keys.push(k);
        }
    }
    keys
}

/// The growth curves (⟨R⟩, N, z) and the last distribution of one common grid point, the
/// `ki`-th, one colour per side.
fn point_figures(sides: &[Side], axis: Option<&str>, key: &str, ki: usize) -> Vec<Drawing> {
    let mut out = vec![];
    let quantities: [(&str, &str, Value, bool); 3] = [
        ("r", "⟨R⟩/⟨R⟩(0)", |s, i| s.r[i] / s.r[0], true),
        ("n", "bubbles N", |s, i| s.n[i], true),
        ("z", "z (mean contacts of non-rattlers)", |s, i| s.z[i], false),
    ];
    let label = if key.is_empty() {
        "the sweep".to_string()
    } else {
        key.to_string()
    };
    let reps = |s: &Side| -> Vec<ReplicaRun> {
        s.data
            .replicas
            .iter()
            .filter(|r| r.row.status == "done" && without_axis(&r.point.id, axis) == *key)
            .cloned()
            .collect()
    };
    for (id, ylabel, f, log_y) in quantities {
        let mut series = vec![];
        for (si, s) in sides.iter().enumerate() {
            let rs = reps(s);
            let refs: Vec<&ReplicaRun> = rs.iter().collect();
            let pts: Vec<_> = across(&s.data, &refs, f).into_iter().filter(|q| q.0 > 0.0).collect();
            series.extend(curve(format!("{} ({} replicas)", s.label, rs.len()), si, &pts));
        }
        out.push(drawn(
            format!("compare-{id}-{ki}"),
            Chart {
                title: format!("{ylabel}, {label}"),
                x: Axis::log("t*"),
                y: if log_y { Axis::log(ylabel) } else { Axis::lin(ylabel) },
                series,
                hlines: vec![],
            },
            "Replica mean (band: replica range), one colour per side.".into(),
        ));
    }
    let mut series = vec![];
    for (si, s) in sides.iter().enumerate() {
        let rs = reps(s);
        let refs: Vec<&ReplicaRun> = rs.iter().collect();
        if let Some((t, v)) = pooled(&s.data, &refs).into_iter().next_back() {
            series.push(Series::new(
                Kind::Line,
                Some(format!("{} (t* = {})", s.label, super::plot::short(f64::from_bits(t)))),
                color(si),
                density(&v),
            ));
        }
    }
    out.push(drawn(
        format!("compare-p-{ki}"),
        Chart {
            title: format!("R/⟨R⟩ at the last time, {label}"),
            x: Axis::lin("R/⟨R⟩"),
            y: Axis::lin("probability density"),
            series,
            hlines: vec![],
        },
        "Pooled over each side's replicas at its last distribution time.".into(),
    ));
    out
}

/// A per-point fit `q` against φ, one curve per side and κ.
fn against_phi(sides: &[Side], q: &str, ylabel: &str, log_y: bool) -> Drawing {
    let mut series = vec![];
    for (si, s) in sides.iter().enumerate() {
        let mut by_kappa: BTreeMap<u64, Vec<&Fit>> = BTreeMap::new();
        for f in s
            .data
            .fits
            .iter()
            .filter(|f| f.quantity == q && f.run_id.is_empty() && f.phi.is_finite() && f.value.is_finite())
        {
            by_kappa.entry(f.kappa.to_bits()).or_default().push(f);
        }
        for (kj, (k, rows)) in by_kappa.into_iter().enumerate() {
            let name = format!("{}, κ = {}", s.label, f64::from_bits(k));
            series.extend(per_phi(&name, color(si + kj * sides.len()), rows));
        }
    }
    drawn(
        format!("compare-{q}-phi"),
        Chart {
            title: format!("{ylabel} against φ, side by side"),
            x: Axis::lin("gas fraction φ"),
            y: if log_y { Axis::log(ylabel) } else { Axis::lin(ylabel) },
            series,
            hlines: vec![],
        },
        "Per-point fits of each side with their 95% intervals; triangles are lower bounds.".into(),
    )
}

/// The jamming fits of each side (φ_c, β), as table rows.
pub fn jamming_rows(sides: &[Side]) -> Vec<[String; 5]> {
    let mut rows = vec![];
    for s in sides {
        for f in s.data.fits.iter().filter(|f| {
            f.run_id.is_empty()
                && (f.quantity == quantity::PHI_C
                    || f.quantity == quantity::BETA
                    || f.quantity == quantity::ARREST_BOUNDARY
                    || f.quantity == quantity::STOPPED_BOUNDARY)
        }) {
            rows.push([
                s.label.clone(),
                f.quantity.clone(),
                if f.value.is_finite() {
                    format!("{:.4}", f.value)
                } else {
                    "–".into()
                },
                crate::store::fits::interval_text(f.ci_low, f.ci_high, |x| format!("{x:.4}")),
                f.point_id.clone(),
            ]);
        }
    }
    rows
}

/// The page: figures, the jamming fits, and the differences table (`diffs`, as text).
pub fn page(title: &str, sides: &[Side], outcomes: &[Drawing], diffs: &str) -> String {
    use std::fmt::Write;
    let esc = super::escape;
    let mut html = super::page_head(&format!("wetfoam compare: {title}"));
    let _ = writeln!(html, "<h1>wetfoam compare: {}</h1><ul>", esc(title));
    for (i, s) in sides.iter().enumerate() {
        let done = s.data.replicas.iter().filter(|r| r.row.status == "done").count();
        let _ = writeln!(
            html,
            "<li>side {}: {} ({} replicas done of {})</li>",
            i + 1,
            esc(&s.label),
            done,
            s.data.replicas.len()
        );
    }
    let _ = writeln!(html, "</ul><h2>Figures</h2>");
    for o in outcomes {
        html.push_str(&super::outcome_html(o));
    }
    let _ = writeln!(
        html,
        "<h2>Jamming fits</h2><table><tr><th>side</th><th>quantity</th><th>value</th><th>95% interval</th><th>family</th></tr>"
    );
    for r in jamming_rows(sides) {
        let _ = writeln!(
            html,
            "<tr>{}</tr>",
            r.iter().map(|c| format!("<td>{}</td>", esc(c))).collect::<String>()
        );
    }
    let _ = writeln!(
        html,
        "</table><h2>Differences</h2><p>Every per-point and per-family quantity of side 1 against each other side, in combined standard errors |b − a| / √(se_a² + se_b²) (as <code>wetfoam check --statistical</code> computes them; a quantity without an uncertainty on either side is shown, not gated).</p><pre>{}</pre></body></html>",
        esc(diffs)
    );
    html
}
