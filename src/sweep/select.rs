//! Running part of a plan, and how long it will take: `--where` and `--run-id` select
//! replicas; the time estimate converts `Replica::cost` to seconds with a rate calibrated
//! on the directory's completed replicas (or, before any, the reference machine's).

use super::expand::Replica;
use super::manifest::{AxisValue, canonical_f64};
use crate::store::dataset::{Dataset, PartState, column_f64, read_all};
use std::collections::BTreeSet;

/// One condition of `--where`: a value, or an inclusive range of numbers.
#[derive(Clone, Debug)]
enum Want {
    Value(String),
    Range(f64, f64),
}

impl Want {
    fn holds(&self, x: &AxisValue) -> bool {
        match (self, x) {
            (Want::Value(v), x) => same(x, v),
            (Want::Range(lo, hi), AxisValue::Float(f)) => *f >= *lo && *f <= *hi,
            (Want::Range(lo, hi), AxisValue::Int(i)) => (*i as f64) >= *lo && (*i as f64) <= *hi,
            (Want::Range(..), _) => false,
        }
    }
}

/// `v` of a condition: `a|b` alternatives, `lo..hi` an inclusive range, or one value.
fn wants(c: &str, v: &str) -> Result<Vec<Want>, String> {
    v.split('|')
        .map(str::trim)
        .map(|w| match w.split_once("..") {
            Some((lo, hi)) => {
                let num = |x: &str| x.trim().parse::<f64>().ok().filter(|x| x.is_finite());
                match (num(lo), num(hi)) {
                    (Some(lo), Some(hi)) if lo <= hi => Ok(Want::Range(lo, hi)),
                    _ => Err(format!(
                        "--where {c:?}: `{w}` is not a range LOW..HIGH of two numbers, LOW <= HIGH (e.g. phi=0.86..0.90)"
                    )),
                }
            }
            None if w.is_empty() => Err(format!("--where {c:?}: an empty value")),
            None => Ok(Want::Value(w.to_string())),
        })
        .collect()
}

/// The replicas that `--where AXIS=VALUE[,AXIS=VALUE…]` and `--run-id ID` select; None
/// when neither is given. Within one `--where`, conditions on different axes must all hold
/// and several on one axis are alternatives (`phi=0.88,phi=0.9` or `phi=0.88|0.9`:
/// either); a value may be an inclusive range (`phi=0.86..0.90`). Repeated `--where`
/// options must all hold. With `--run-id` too, a replica must be among the run ids and
/// satisfy the conditions. A selection that matches nothing is an error listing the axes'
/// values.
pub fn select(
    plan: &[Replica],
    axes: &[(String, Vec<AxisValue>)],
    wheres: &[String],
    run_ids: &[String],
) -> Result<Option<BTreeSet<String>>, String> {
    if wheres.is_empty() && run_ids.is_empty() {
        return Ok(None);
    }
    if wheres.iter().any(|w| w.split(',').all(|c| c.trim().is_empty())) {
        return Err("--where '': an empty selection; give AXIS=VALUE, e.g. phi=0.9".to_string());
    }
    // per --where: (axis, its alternatives), sorted by axis
    let mut groups: Vec<Vec<(String, Want)>> = vec![];
    for w in wheres {
        groups.push(conditions(w, axes)?);
    }
    for id in run_ids {
        if !plan.iter().any(|r| &r.run_id == id) {
            return Err(format!(
                "--run-id {id}: no replica of this plan has it (see `wetfoam plan`)"
            ));
        }
    }
    // within a group, per axis: any of its alternatives; across axes and groups: all
    let holds = |r: &Replica| {
        groups.iter().all(|conds| {
            let mut axes_named: Vec<&str> = conds.iter().map(|(k, _)| k.as_str()).collect();
            axes_named.dedup();
            axes_named.iter().all(|axis| {
                conds
                    .iter()
                    .filter(|(k, _)| k == axis)
                    .any(|(k, want)| r.point.iter().any(|(a, x)| a == k && want.holds(x)))
            })
        })
    };
    let chosen: BTreeSet<String> = plan
        .iter()
        .filter(|r| holds(r) && (run_ids.is_empty() || run_ids.contains(&r.run_id)))
        .map(|r| r.run_id.clone())
        .collect();
    if chosen.is_empty() {
        return Err(matches_nothing(axes, wheres, run_ids));
    }
    Ok(Some(chosen))
}

/// One `--where`'s conditions: (axis, wanted value or range), sorted by axis, each checked
/// against the sweep's axes and values.
fn conditions(w: &str, axes: &[(String, Vec<AxisValue>)]) -> Result<Vec<(String, Want)>, String> {
    let mut conds: Vec<(String, Want)> = vec![];
    for c in w.split(',').map(str::trim).filter(|c| !c.is_empty()) {
        let (k, v) = c
            .split_once('=')
            .ok_or_else(|| format!("--where {c:?}: expected AXIS=VALUE, e.g. phi=0.9"))?;
        let (k, v) = (k.trim(), v.trim());
        let Some((_, values)) = axes.iter().find(|(a, _)| a == k) else {
            let names: Vec<&str> = axes.iter().map(|(a, _)| a.as_str()).collect();
            return Err(format!(
                "--where {c:?}: `{k}` is not an axis of this sweep (axes: {})",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ));
        };
        for want in wants(c, v)? {
            if !values.iter().any(|x| want.holds(x)) {
                let vals: Vec<String> = values.iter().map(|x| x.to_string()).collect();
                let what = match &want {
                    Want::Value(v) => format!("no value {v}"),
                    Want::Range(lo, hi) => format!("no value in {lo}..{hi}"),
                };
                return Err(format!("--where {c:?}: `{k}` has {what} (values: {})", vals.join(", ")));
            }
            conds.push((k.to_string(), want));
        }
    }
    conds.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(conds)
}

/// The error of a selection that matches no replica, with the axes' values.
fn matches_nothing(axes: &[(String, Vec<AxisValue>)], wheres: &[String], run_ids: &[String]) -> String {
    let values: Vec<String> = axes
        .iter()
        .map(|(a, v)| {
            format!(
                "{a}: {}",
                v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ")
            )
        })
        .collect();
    format!(
        "the selection ({}) matches no replica of this plan (axes: {}); nothing was run",
        wheres
            .iter()
            .map(|w| format!("--where {w}"))
            .chain(run_ids.iter().map(|i| format!("--run-id {i}")))
            .collect::<Vec<_>>()
            .join(" "),
        values.join("; ")
    )
}

/// An axis value and a value typed on the command line: numbers compare canonically.
fn same(x: &AxisValue, v: &str) -> bool {
    match x {
        AxisValue::Float(f) => v.parse::<f64>().is_ok_and(|g| canonical_f64(g) == *f),
        AxisValue::Int(i) => v.parse::<i64>().is_ok_and(|g| g == *i),
        AxisValue::Str(s) => s == v || s.replace('_', "-") == v,
        AxisValue::Bool(b) => v.parse::<bool>().is_ok_and(|g| g == *b),
    }
}

pub use super::expand::REFERENCE_SECONDS_PER_COST;

/// Seconds per cost unit from the completed replicas of `plan` in `ds` and how many there
/// were; None before any.
pub fn calibrate(ds: &Dataset, plan: &[Replica]) -> Option<(f64, usize)> {
    let (mut secs, mut cost, mut n) = (0.0, 0.0, 0);
    for r in plan {
        if ds.state(&r.run_id) != PartState::Done {
            continue;
        }
        let Ok(b) = read_all(&ds.part("runs", &r.run_id)) else {
            continue;
        };
        if let Some(w) = column_f64(&b, "wall_seconds").ok().and_then(|w| w.first().copied())
            && w.is_finite()
            && w > 0.0
        {
            secs += w;
            cost += r.cost();
            n += 1;
        }
    }
    (n > 0 && cost > 0.0).then(|| (secs / cost, n))
}

/// Wall seconds of running these replicas on `jobs` threads at `rate` seconds per cost
/// unit: the larger of the even share and the longest replica (most expensive first).
pub fn wall_seconds(replicas: &[&Replica], rate: f64, jobs: usize) -> f64 {
    let costs: Vec<f64> = replicas.iter().map(|r| r.cost() * rate).collect();
    let total: f64 = costs.iter().sum();
    let longest = costs.iter().copied().fold(0.0, f64::max);
    (total / jobs.max(1) as f64).max(longest)
}

/// Seconds as a short duration: 45 s, 12 min, 3.4 h, 2.1 d.
pub fn duration(s: f64) -> String {
    if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.0} min", s / 60.0)
    } else if s < 172_800.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.1} d", s / 86400.0)
    }
}
