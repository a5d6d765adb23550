//! Stored reference fits and the regression check against them (the physics gate).
//!
//! A reference is a TOML file of `[[quantity]]` entries: the quantity, its group keys, the
//! value, its standard error when known, and an absolute tolerance. `--save-reference`
//! writes tolerances of 1e-9 |value| + 1e-12, a regression tolerance: any change of the
//! computed physics is noticed, and the diff table shows it in units of the standard error
//! so that a reviewer can tell noise from a real shift before updating the reference.

use crate::store::fits::FitRow;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefEntry {
    pub quantity: String,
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

fn key(e: &RefEntry) -> (String, [Option<u64>; 5]) {
    (
        e.quantity.clone(),
        [e.phi, e.kappa, e.n, e.eps_k, e.t_star].map(|x| x.map(f64::to_bits)),
    )
}

/// Group-level rows with a finite value, as reference entries.
pub fn from_rows(rows: &[FitRow], description: &str) -> Reference {
    let quantity = rows
        .iter()
        .filter(|r| r.run_id.is_empty() && r.value.is_finite())
        .map(|r| RefEntry {
            quantity: r.quantity.clone(),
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
}

pub fn check(reference: &Reference, rows: &[FitRow]) -> Vec<Diff> {
    let now = from_rows(rows, "");
    reference
        .quantity
        .iter()
        .map(|e| {
            let found = now.quantity.iter().find(|n| key(n) == key(e));
            let new = found.map(|n| n.value);
            let ok = found.is_some_and(|n| (n.value - e.value).abs() <= e.tol && n.estimate == e.estimate);
            Diff {
                entry: e.clone(),
                new,
                ok,
            }
        })
        .collect()
}

/// A readable diff table.
pub fn render(diffs: &[Diff]) -> String {
    let mut s = format!(
        "{:<22} {:<34} {:>14} {:>14} {:>11} {:>9}  status\n",
        "quantity", "group", "reference", "now", "diff", "diff/se"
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
                e.stderr.map_or("–".into(), |se| format!("{:.2}", (v - e.value) / se)),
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
            if d.ok { "ok" } else { "MOVED" }
        );
    }
    s
}
