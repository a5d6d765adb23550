//! Stored reference fits and the regression check against them (the physics gate).
//!
//! A reference is a TOML file of `[[quantity]]` entries: the quantity, its group keys, the
//! value, its standard error when known, and an absolute tolerance. `--save-reference`
//! writes tolerances of 1e-9 |value| + 1e-12, a regression tolerance: any change of the
//! computed physics is noticed, and the diff table shows it in units of the standard error
//! so that a reviewer can tell noise from a real shift before updating the reference.
//!
//! `check_statistical` is the second, physics tolerance (as LAMMPS's reference tests keep
//! regression and physics tolerances apart): a quantity passes when it lies within `k`
//! combined standard errors of the reference, √(se_ref² + se_now²), so that a change which
//! alters the bits (a new kernel, an integrator) can be shown to keep the physics. The
//! standard error is the fit's, or for an interval without one (Kaplan–Meier medians) the
//! 95% half-width / 1.96. Quantities without any uncertainty on either side (φ_c brackets,
//! jamming fractions, KS distances) are shown but not gated.

use crate::store::fits::FitRow;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefEntry {
    pub quantity: String,
    /// The grid point (runs.point_id) or family of points the value belongs to; absent in
    /// references written before points were recorded, which then match on the numbers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kappa: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eps_k: Option<f64>,
    /// The later time of a quantity of two times (`ks_successive`): part of its key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_star: Option<f64>,
    pub value: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stderr: Option<f64>,
    pub tol: f64,
    /// `lower_bound` when the value only bounds the quantity (absent for a value); a change
    /// of kind counts as a move.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate: Option<String>,
    /// Leave-one-φ-out shift of φ_c and β when the fit reported one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loo_shift: Option<f64>,
    /// The 95% interval when the fit gave one (the statistical check reads it when there is
    /// no standard error).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ci_low: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ci_high: Option<f64>,
    /// Replicas behind the value (the interval of fewer than three says nothing of the spread).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_replicas: Option<u64>,
}

impl RefEntry {
    /// The standard error, or one read off a finite 95% interval of at least three
    /// replicas (a bootstrap over two replicas only spans the two: measured on the smoke
    /// sweep, new packings moved such a Kaplan–Meier median by 4.9 of these "errors").
    pub fn uncertainty(&self) -> Option<f64> {
        if let Some(se) = self.stderr.filter(|se| se.is_finite() && *se > 0.0) {
            return Some(se);
        }
        if self.n_replicas.is_some_and(|k| k < 3) {
            return None;
        }
        match (self.ci_low, self.ci_high) {
            (Some(lo), Some(hi)) if lo.is_finite() && hi.is_finite() && hi > lo => Some((hi - lo) / (2.0 * 1.96)),
            _ => None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    pub description: String,
    pub quantity: Vec<RefEntry>,
}

fn opt(x: f64) -> Option<f64> {
    if x.is_nan() { None } else { Some(x) }
}

/// The row of `now` that a reference entry stands for: the same quantity, numbers and
/// point (any point when the reference predates them).
fn find<'a>(now: &'a Reference, e: &RefEntry) -> Option<&'a RefEntry> {
    now.quantity
        .iter()
        .find(|n| key(n) == key(e) && (e.point.is_none() || n.point == e.point))
}

fn key(e: &RefEntry) -> (String, [Option<u64>; 5]) {
    (
        e.quantity.clone(),
        [e.phi, e.kappa, e.n, e.eps_k, e.t_star].map(|x| x.map(f64::to_bits)),
    )
}

/// Group-level rows with a finite value, as reference entries.
/// Read a stored reference (size-capped), naming the file in any error.
pub fn load(path: &std::path::Path) -> Result<Reference, String> {
    let text = crate::store::owned::read_capped(path)?;
    toml::from_str(&text).map_err(|e| format!("{} is not a wetfoam reference: {e}", path.display()))
}

/// Whether `text` is a stored reference (what `fit --save-reference` may replace).
pub fn is_reference(text: &str) -> bool {
    toml::from_str::<Reference>(text).is_ok()
}

pub fn from_rows(rows: &[FitRow], description: &str) -> Reference {
    let quantity = rows
        .iter()
        .filter(|r| r.run_id.is_empty() && r.value.is_finite())
        .map(|r| RefEntry {
            quantity: r.quantity.clone(),
            point: (!r.point_id.is_empty()).then(|| r.point_id.clone()),
            phi: opt(r.phi),
            kappa: opt(r.kappa),
            n: opt(r.n),
            eps_k: opt(r.eps_k),
            // group-level rows carry a window only when they belong to a pair of times
            t_star: opt(r.window_hi),
            value: r.value,
            stderr: opt(r.stderr),
            tol: 1e-9 * r.value.abs() + 1e-12,
            estimate: (r.estimate != "value").then(|| r.estimate.to_string()),
            loo_shift: opt(r.loo_shift),
            ci_low: opt(r.ci_low),
            ci_high: opt(r.ci_high),
            n_replicas: Some(r.n_replicas),
        })
        .collect();
    Reference {
        description: description.into(),
        quantity,
    }
}

/// One line of the comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct Diff {
    pub entry: RefEntry,
    pub new: Option<f64>,
    pub ok: bool,
    /// Statistical check: |now − ref| / √(se_ref² + se_now²), when both are known.
    pub z: Option<f64>,
    /// Statistical check: false for a quantity without an uncertainty (shown, not gated).
    pub gated: bool,
}

/// The default gate of the statistical check, in combined standard errors. Replica means of
/// two or three replicas have heavy-tailed t statistics, so the gate is wider than 3.
pub const STATISTICAL_SIGMAS: f64 = 4.0;

/// Compare with the physics tolerance: within `k` combined standard errors.
pub fn check_statistical(reference: &Reference, rows: &[FitRow], k: f64) -> Vec<Diff> {
    let now = from_rows(rows, "");
    reference
        .quantity
        .iter()
        .map(|e| {
            let found = find(&now, e);
            let new = found.map(|n| n.value);
            let z = found.and_then(|n| {
                let (a, b) = (e.uncertainty()?, n.uncertainty()?);
                Some((n.value - e.value).abs() / (a * a + b * b).sqrt())
            });
            let equal = found.is_some_and(|n| n.value == e.value);
            let gated = found.is_none() || z.is_some();
            let ok = equal || found.is_some() && z.is_none_or(|z| z <= k);
            Diff {
                entry: e.clone(),
                new,
                ok,
                z: if equal { Some(0.0) } else { z },
                gated: gated || equal,
            }
        })
        .collect()
}

pub fn check(reference: &Reference, rows: &[FitRow]) -> Vec<Diff> {
    let now = from_rows(rows, "");
    reference
        .quantity
        .iter()
        .map(|e| {
            let found = find(&now, e);
            let new = found.map(|n| n.value);
            let ok = found.is_some_and(|n| (n.value - e.value).abs() <= e.tol && n.estimate == e.estimate);
            Diff {
                entry: e.clone(),
                new,
                ok,
                z: None,
                gated: true,
            }
        })
        .collect()
}

/// A readable diff table.
pub fn render(diffs: &[Diff]) -> String {
    let mut s = format!(
        "{:<22} {:<34} {:>14} {:>14} {:>11} {:>9}  status\n",
        "quantity",
        "group",
        "reference",
        "now",
        "diff",
        if diffs.iter().any(|d| d.z.is_some()) {
            "z"
        } else {
            "diff/se"
        }
    );
    for d in diffs {
        let e = &d.entry;
        let g: Vec<String> = [
            ("phi", e.phi),
            ("kappa", e.kappa),
            ("n", e.n),
            ("eps_k", e.eps_k),
            ("t*", e.t_star),
        ]
        .iter()
        .filter_map(|(k, v)| v.map(|v| format!("{k}={v}")))
        .collect();
        let bound = if e.estimate.is_some() { ">=" } else { "" };
        let (now, diff, rel) = match d.new {
            Some(v) => (
                format!("{v:.6e}"),
                format!("{:.2e}", v - e.value),
                match d.z {
                    Some(z) => format!("{z:.2}"),
                    None => e.stderr.map_or("–".into(), |se| format!("{:.2}", (v - e.value) / se)),
                },
            ),
            None => ("missing".into(), "–".into(), "–".into()),
        };
        s += &format!(
            "{:<22} {:<34} {:>14} {:>14} {:>11} {:>9}  {}\n",
            e.quantity,
            g.join(" "),
            format!("{bound}{:.6e}", e.value),
            now,
            diff,
            rel,
            if !d.gated {
                "no se"
            } else if d.ok {
                "ok"
            } else {
                "MOVED"
            }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::fits::quantity;

    fn point(q: &str, value: f64, stderr: f64) -> FitRow {
        let key = crate::fit::load::GridKey {
            point: "kappa=0.1 phi=0.9".into(),
            phi: 0.9,
            kappa: 0.1,
            n: 800.0,
            eps_k: 1e-4,
        };
        let mut r = crate::fit::rows::row(q, &key, "", value, "");
        (r.stderr, r.n_replicas) = (stderr, 3);
        r
    }

    /// The physics tolerance passes a shift of 3.9 combined standard errors and fails one of
    /// 4.1 (se 0.03 and 0.04 combine to 0.05); a quantity without any uncertainty is shown
    /// but not gated; the regression tolerance fails all three shifts.
    #[test]
    fn statistical_check_gates_on_combined_standard_errors() {
        let reference = from_rows(
            &[
                point(quantity::ALPHA, 0.30, 0.03),
                point(quantity::BETA, 1.0, 0.03),
                point("bracket", 0.88, f64::NAN),
            ],
            "",
        );
        let now = [
            point(quantity::ALPHA, 0.30 + 3.9 * 0.05, 0.04),
            point(quantity::BETA, 1.0 - 4.1 * 0.05, 0.04),
            point("bracket", 0.86, f64::NAN),
        ];
        let d = check_statistical(&reference, &now, STATISTICAL_SIGMAS);
        assert!(
            d[0].ok && d[0].gated && (d[0].z.unwrap() - 3.9).abs() < 1e-9,
            "{:?}",
            d[0]
        );
        assert!(
            !d[1].ok && d[1].gated && (d[1].z.unwrap() - 4.1).abs() < 1e-9,
            "{:?}",
            d[1]
        );
        assert!(d[2].ok && !d[2].gated && d[2].z.is_none(), "{:?}", d[2]);
        assert!(check(&reference, &now).iter().all(|d| !d.ok));
        // an interval stands in for a missing standard error: (hi − lo) / (2 · 1.96)
        let mut km = point(quantity::TAU_C, 10.0, f64::NAN);
        (km.ci_low, km.ci_high) = (10.0 - 1.96, 10.0 + 1.96);
        let r = from_rows(&[km.clone()], "");
        assert!((r.quantity[0].uncertainty().unwrap() - 1.0).abs() < 1e-12);
        km.value = 10.0 + 4.0 * 2f64.sqrt() + 1e-6;
        assert!(!check_statistical(&r, &[km.clone()], STATISTICAL_SIGMAS)[0].ok);
        // ... but not the interval of two replicas
        km.n_replicas = 2;
        assert_eq!(from_rows(&[km], "").quantity[0].uncertainty(), None);
    }
}
