//! Per-grid-point summaries: each quantity over the point's replicas, the jamming class, and
//! the scaling-state test between successive size distributions.

use super::censoring::Censoring;
use super::censoring::Obs;
use super::load::{GridKey, GroupKey, ReplicaData};
use super::rows::{km_summary, row, summarise};
use super::scaling::{ks_distance, ks_p_value};
use crate::store::dataset::{column_f64, column_str, read_all};
use crate::store::fits::FitRow;
use crate::store::fits::quantity;
use std::collections::BTreeMap;
use std::path::Path;

/// The replicas of one grid point: their count, the replica values of each quantity, and the
/// event times with their censoring.
#[derive(Debug, Default)]
pub(super) struct Group {
    pub total: usize,
    pub values: BTreeMap<&'static str, Vec<f64>>,
    pub events: BTreeMap<&'static str, Vec<Obs>>,
}

impl Group {
    pub fn value(&mut self, q: &'static str, v: f64) {
        self.values.entry(q).or_default().push(v);
    }

    pub fn event(&mut self, q: &'static str, o: Obs) {
        self.events.entry(q).or_default().push(o);
    }

    fn values_of(&self, q: &str) -> Vec<f64> {
        self.values.get(q).cloned().unwrap_or_default()
    }

    pub fn events_of(&self, q: &str) -> Vec<Obs> {
        self.events.get(q).cloned().unwrap_or_default()
    }
}

/// The event quantities, whose replica values may be bounds.
const EVENTS: [(&str, &str); 4] = [
    (quantity::TAU_C, "<R> reaching 1.5 <R>(0)"),
    (quantity::TAU_C_NR, "<R>_nr reaching 1.5 <R>_nr(0)"),
    (quantity::TAU_C_N, "N falling to N(0)/1.5^2"),
    (quantity::Z_CROSS, "z dropping below 4"),
];

/// The summary rows of one grid point, and its jamming class (stays_jammed | unjams |
/// fluctuates). `seed` seeds the point's bootstrap.
pub(super) fn summarise_point(
    key: &GridKey,
    g: &Group,
    censoring: Censoring,
    seed: u64,
) -> (Vec<FitRow>, &'static str) {
    let mut rows = vec![];
    for q in [
        quantity::TAU_C,
        quantity::TAU_C_NR,
        quantity::TAU_C_N,
        quantity::ALPHA,
        quantity::NU,
        quantity::ALPHA_PLUS_NU_OVER_D,
        quantity::Z_CROSS,
        quantity::Z_BELOW_FRACTION,
    ] {
        if censoring == Censoring::Bounds
            && let Some((_, event)) = EVENTS.iter().find(|e| e.0 == q)
        {
            rows.push(km_summary(q, key, &g.events_of(q), event, seed));
            continue;
        }
        let mut r = summarise(q, key, &g.values_of(q), g.total, "mean over replicas, 95% t interval");
        if q == quantity::Z_BELOW_FRACTION {
            // a fraction of time: the t interval is cut to the values a fraction can take
            (r.ci_low, r.ci_high) = (r.ci_low.max(0.0), r.ci_high.min(1.0));
            r.method = "mean over replicas, 95% t interval cut to [0, 1]".into();
        }
        rows.push(r);
    }
    let crossed = g.values_of("crossed");
    let frac = g.values_of(quantity::Z_BELOW_FRACTION);
    let arrested = g.values_of(quantity::ARRESTED);
    let class = if crossed.iter().all(|&c| c == 0.0) {
        "stays_jammed"
    } else if crossed.iter().all(|&c| c == 1.0) && frac.iter().zip(&arrested).all(|(&f, &a)| f > 0.5 || a == 1.0) {
        "unjams"
    } else {
        "fluctuates"
    };
    let mut r = row(
        quantity::JAMMING,
        key,
        "",
        crossed.iter().sum::<f64>() / crossed.len() as f64,
        "fraction of replicas with z < 4 at some t*; Clopper-Pearson 95% interval; the class in note",
    );
    let k = crossed.iter().filter(|&&c| c == 1.0).count();
    (r.ci_low, r.ci_high) = super::arrest::clopper_pearson(k, crossed.len());
    r.n_replicas = g.total as u64;
    r.note = class.into();
    rows.push(r);
    (rows, class)
}

/// The scaling-state test per grid point: the distance between the pooled distributions of
/// R/⟨R⟩ at successive distribution times.
pub(super) fn scaling_rows(dir: &Path, series: &[ReplicaData]) -> Result<Vec<FitRow>, String> {
    let mut by_point: BTreeMap<GroupKey, Vec<&ReplicaData>> = BTreeMap::new();
    for s in series {
        by_point.entry(s.key.group()).or_default().push(s);
    }
    let method = "Kolmogorov-Smirnov distance of R/<R> pooled over replicas between successive distribution times (window_lo, window_hi); gof: asymptotic p-value assuming independent samples";
    let mut rows = vec![];
    for (gk, reps) in by_point {
        let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
        for s in &reps {
            let part = dir.join("distributions").join(format!("{}.parquet", s.run_id));
            let path = if part.exists() {
                part
            } else {
                dir.join("distributions.parquet")
            };
            let Ok(b) = read_all(&path) else { continue };
            let (ids, t, v) = (
                column_str(&b, "run_id")?,
                column_f64(&b, "t_star")?,
                column_f64(&b, "r_over_mean")?,
            );
            for i in (0..t.len()).filter(|&i| ids[i] == s.run_id) {
                at.entry(t[i].to_bits()).or_default().push(v[i]);
            }
        }
        let times: Vec<(f64, Vec<f64>)> = at.into_iter().map(|(t, v)| (f64::from_bits(t), v)).collect();
        for w in times.windows(2) {
            let ((t1, a), (t2, b)) = (&w[0], &w[1]);
            let d = ks_distance(a, b);
            let mut r = row(quantity::KS_SUCCESSIVE, &GridKey::from_group(&gk), "", d, method);
            (r.window_lo, r.window_hi, r.gof) = (*t1, *t2, ks_p_value(d, a.len(), b.len()));
            r.n_replicas = reps.len() as u64;
            r.note = format!(
                "t* {t1} -> {t2}: {} and {} bubbles, p = {:.2e}",
                a.len(),
                b.len(),
                r.gof
            );
            rows.push(r);
        }
    }
    Ok(rows)
}
