//! Building fit rows: one per replica value, and the summaries of a grid point's replicas
//! (means with t intervals; Kaplan–Meier medians for event times that may be bounds).

use super::censoring::{Median, Obs, km_median};
use super::load::{GridKey, ReplicaData};
use super::lsq::t95;
use crate::store::fits::FitRow;
use rand::{RngExt, SeedableRng};

/// A row with only its identity, value and method set.
pub(super) fn row(q: &str, key: &GridKey, run_id: &str, value: f64, method: &str) -> FitRow {
    FitRow {
        quantity: q.into(),
        run_id: run_id.into(),
        point_id: key.point.clone(),
        phi: key.phi,
        kappa: key.kappa,
        n: key.n,
        eps_k: key.eps_k,
        value,
        stderr: f64::NAN,
        ci_low: f64::NAN,
        ci_high: f64::NAN,
        n_replicas: 1,
        method: method.into(),
        window_lo: f64::NAN,
        window_hi: f64::NAN,
        gof: f64::NAN,
        note: String::new(),
        estimate: "value",
        censored_by: String::new(),
        loo_shift: f64::NAN,
        ci_low_loo: f64::NAN,
        ci_high_loo: f64::NAN,
    }
}

/// Bootstrap resamples of a grid point's Kaplan–Meier median.
const KM_BOOTSTRAP: usize = 200;

/// The Kaplan–Meier median of a grid point's replica event times, with a 95% bootstrap
/// percentile interval (open above when more than 2.5% of the resampled medians are only
/// bounds); a lower bound when fewer than half of the replicas saw the event.
pub(super) fn km_summary(q: &str, key: &GridKey, obs: &[Obs], event: &str, seed: u64) -> FitRow {
    let method = format!(
        "Kaplan–Meier median over replicas ({event}; a replica that ended first is a bound at its last t*), 95% bootstrap percentile interval"
    );
    let mut r = row(q, key, "", f64::NAN, &method);
    r.n_replicas = obs.len() as u64;
    let bounded = obs.iter().filter(|o| !o.observed).count();
    if bounded > 0 {
        r.censored_by = format!("{bounded} of {} replicas bounded", obs.len());
    }
    match km_median(obs) {
        None => r.note = "no replica".into(),
        Some(Median::Value(v)) => r.value = v,
        Some(Median::AtLeast(v)) => {
            r.value = v;
            r.estimate = "lower_bound";
            r.note = format!("{event} seen in fewer than half of the replicas: the median exceeds {v:.4}");
        }
    }
    if obs.len() >= 2 && r.value.is_finite() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut vals = Vec::with_capacity(KM_BOOTSTRAP);
        let mut open = 0usize;
        let mut resample = Vec::with_capacity(obs.len());
        for _ in 0..KM_BOOTSTRAP {
            resample.clear();
            resample.extend((0..obs.len()).map(|_| obs[rng.random_range(0..obs.len())]));
            match km_median(&resample) {
                Some(Median::Value(v)) => vals.push(v),
                Some(Median::AtLeast(v)) => {
                    open += 1;
                    vals.push(v)
                }
                None => {}
            }
        }
        use statrs::statistics::{Data, OrderStatistics};
        let mut d = Data::new(vals);
        r.ci_low = d.quantile(0.025);
        // more than 2.5% of the resamples only bound the median: no upper end is known,
        // the interval is open there (null), not closed at infinity
        r.ci_high = if open as f64 > 0.025 * KM_BOOTSTRAP as f64 {
            f64::NAN
        } else {
            d.quantile(0.975)
        };
        r.gof = KM_BOOTSTRAP as f64;
    }
    r
}

/// Mean, standard error and 95% t interval of replica values.
pub(super) fn summarise(q: &str, key: &GridKey, vals: &[f64], total: usize, method: &str) -> FitRow {
    let k = vals.len();
    let mut r = row(q, key, "", f64::NAN, method);
    r.n_replicas = k as u64;
    if k == 0 {
        r.note = format!("no replica of {total} has a value");
        return r;
    }
    let m = vals.iter().sum::<f64>() / k as f64;
    r.value = m;
    if k >= 2 {
        let sd = (vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (k - 1) as f64).sqrt();
        r.stderr = sd / (k as f64).sqrt();
        let h = t95(k - 1) * r.stderr;
        (r.ci_low, r.ci_high) = (m - h, m + h);
    } else {
        r.note = "one replica: no error estimate".into();
    }
    if k < total {
        let more = format!("{} of {total} replicas have no value", total - k);
        r.note = if r.note.is_empty() {
            more
        } else {
            format!("{}; {more}", r.note)
        };
    }
    r
}

/// A replica's event time as an observation: seen, or bounded by the t* the replica ended at.
pub(super) fn obs_of(v: Option<f64>, s: &ReplicaData) -> Obs {
    v.map_or(Obs::bound(s.t_final), Obs::observed)
}

/// The per-replica row of an event time: its value, or the bound and why.
pub(super) fn event_row(q: &str, s: &ReplicaData, v: Option<f64>, method: &str) -> FitRow {
    let mut r = row(q, &s.key, &s.run_id, v.unwrap_or(s.t_final), method);
    if v.is_none() {
        r.estimate = "lower_bound";
        r.censored_by = s.end_reason.clone();
        r.note = format!("not reached by t* = {:.4} (ended by {})", s.t_final, s.end_reason);
        if s.end_reason == "arrested" {
            r.note += ": coarsening arrested, the event will not come";
        }
    }
    r
}
