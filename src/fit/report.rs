//! From a results directory to fit rows (and back to tables).

use super::censoring::{Median, Obs, km_median};
use super::coarsening::{
    TAU_C_FACTOR, coarsening_time, coarsening_time_from_count, exponents, late_window, local_slope, z_crossing,
};
use super::jamming::{censored_divergence, divergence};
use super::lsq::t95;
use super::scaling::{ks_distance, ks_p_value};
use crate::store::dataset::{column_f64, column_str, read_all};
use crate::store::table::Table;
use rand::{RngExt, SeedableRng};
use std::collections::BTreeMap;
use std::path::Path;

/// One fitted number. Group-level rows have an empty `run_id`.
#[derive(Clone, Debug, PartialEq)]
pub struct FitRow {
    pub quantity: String,
    pub run_id: String,
    pub phi: f64,
    pub kappa: f64,
    pub n: f64,
    pub eps_k: f64,
    pub value: f64,
    pub stderr: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    pub n_replicas: u64,
    pub method: String,
    pub window_lo: f64,
    pub window_hi: f64,
    /// R² of a line fit, or the bootstrap size, as the method says (NaN when none).
    pub gof: f64,
    pub note: String,
    /// `value`, or `lower_bound` when the event (τ_c, a z crossing) was not seen: for a
    /// replica the t* it ended at, for a grid point the bound on the median.
    pub estimate: &'static str,
    /// Why a replica's event time is only a bound (its end_reason), or for a grid point the
    /// number of its replicas that are bounds ("" when none).
    pub censored_by: String,
    /// Largest change of the value when one gas fraction is left out of the fit (NaN when
    /// not computed).
    pub loo_shift: f64,
}

/// How fits treat replicas that ended before an event (τ_c, a z crossing).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Censoring {
    /// As lower bounds: Kaplan–Meier medians per grid point, the censored divergence fit.
    #[default]
    Bounds,
    /// Dropped (the rule before censoring was handled), for comparison.
    Ignore,
}

struct Series {
    run_id: String,
    key: [f64; 4],
    t_end: f64,
    n_min: f64,
    /// The replica's last t* and why it ended.
    t_final: f64,
    end_reason: String,
    t: Vec<f64>,
    r: Vec<f64>,
    r_nr: Vec<f64>,
    n: Vec<f64>,
    z: Vec<f64>,
}

/// Read the runs table and every replica's time series.
fn load(dir: &Path) -> Result<Vec<Series>, String> {
    let runs = read_all(&dir.join("runs.parquet")).map_err(|e| e.to_string())?;
    let ids = column_str(&runs, "run_id")?;
    let status = column_str(&runs, "status")?;
    let cols = ["phi", "kappa", "n", "eps_k", "t_end", "n_min", "t_star_final"].map(|c| column_f64(&runs, c));
    let [phi, kappa, n, eps, t_end, n_min, t_final] = cols;
    let (phi, kappa, n, eps, t_end, n_min, t_final) = (phi?, kappa?, n?, eps?, t_end?, n_min?, t_final?);
    let end_reason = column_str(&runs, "end_reason")?;
    let parts = dir.join("timeseries");
    let mut out = vec![];
    // in a sweep directory a replica is complete while its completion record exists: a row
    // of runs.parquet whose record has been removed since (to rerun it) is stale
    let records = dir.join("runs");
    for (k, id) in ids.iter().enumerate() {
        if status[k] != "done" || (records.is_dir() && !records.join(format!("{id}.parquet")).exists()) {
            continue;
        }
        let path = if parts.is_dir() {
            parts.join(format!("{id}.parquet"))
        } else {
            dir.join("timeseries.parquet")
        };
        let ts = read_all(&path).map_err(|e| e.to_string())?;
        let rid = column_str(&ts, "run_id")?;
        let sel: Vec<usize> = (0..rid.len()).filter(|&i| &rid[i] == id).collect();
        let pick = |name: &str| -> Result<Vec<f64>, String> {
            let c = column_f64(&ts, name)?;
            Ok(sel.iter().map(|&i| c[i]).collect())
        };
        out.push(Series {
            run_id: id.clone(),
            key: [phi[k], kappa[k], n[k], eps[k]],
            t_end: t_end[k],
            n_min: n_min[k],
            t_final: t_final[k],
            end_reason: end_reason[k].clone(),
            t: pick("t_star")?,
            r: pick("mean_r")?,
            r_nr: pick("mean_r_nr")?,
            n: pick("n")?,
            z: pick("z")?,
        });
    }
    if out.is_empty() {
        return Err(format!("{}: no completed replica to fit", dir.display()));
    }
    Ok(out)
}

fn row(q: &str, s_key: [f64; 4], run_id: &str, value: f64, method: &str) -> FitRow {
    FitRow {
        quantity: q.into(),
        run_id: run_id.into(),
        phi: s_key[0],
        kappa: s_key[1],
        n: s_key[2],
        eps_k: s_key[3],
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
    }
}

/// Bootstrap resamples of a grid point's Kaplan–Meier median.
const KM_BOOTSTRAP: usize = 200;

/// The Kaplan–Meier median of a grid point's replica event times, with a 95% bootstrap
/// percentile interval (open above when more than 2.5% of the resampled medians are only
/// bounds); a lower bound when fewer than half of the replicas saw the event.
fn km_summary(q: &str, key: [f64; 4], obs: &[Obs], event: &str, seed: u64) -> FitRow {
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
        r.ci_high = if open as f64 > 0.025 * KM_BOOTSTRAP as f64 {
            f64::INFINITY
        } else {
            d.quantile(0.975)
        };
        r.gof = KM_BOOTSTRAP as f64;
    }
    r
}

/// Mean, standard error and 95% t interval of replica values.
fn summarise(q: &str, key: [f64; 4], vals: &[f64], total: usize, method: &str) -> FitRow {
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

/// Replicas of one grid point (keyed by the bits of φ, κ, n, ε_K): their count, the replica
/// values of each quantity, and the event times with their censoring.
type Group = (
    usize,
    BTreeMap<&'static str, Vec<f64>>,
    BTreeMap<&'static str, Vec<Obs>>,
);

/// The event quantities, whose replica values may be bounds.
const EVENTS: [(&str, &str); 4] = [
    ("tau_c", "<R> reaching 1.5 <R>(0)"),
    ("tau_c_nr", "<R>_nr reaching 1.5 <R>_nr(0)"),
    ("tau_c_n", "N falling to N(0)/1.5^2"),
    ("z_cross", "z dropping below 4"),
];

/// Fit everything in a results directory; also returns the local-slope series.
/// `phi_c` fixes φ_c for the β collapse; otherwise the divergence fit's φ_c is used.
pub fn fit_directory(
    dir: &Path,
    bootstrap: usize,
    seed: u64,
    phi_c: Option<f64>,
    censoring: Censoring,
) -> Result<(Vec<FitRow>, Table), String> {
    let series = load(dir)?;
    let mut rows = vec![];
    let mut slopes: Vec<(String, f64, f64, f64)> = vec![];
    // per grid point: quantity -> values
    let mut groups: BTreeMap<[u64; 4], Group> = BTreeMap::new();
    for s in &series {
        let gk = s.key.map(f64::to_bits);
        let g = groups.entry(gk).or_default();
        g.0 += 1;
        let tc = coarsening_time(&s.t, &s.r);
        let tc_nr = coarsening_time(&s.t, &s.r_nr);
        let tc_n = coarsening_time_from_count(&s.t, &s.n);
        let m_tc = format!("first t* with <R> >= {TAU_C_FACTOR} <R>(0), interpolated in ln t*");
        let m_tc_n = format!("first t* with N <= N(0)/{TAU_C_FACTOR}^2, interpolated in ln t* (tau_c from the count)");
        for (q, v) in [("tau_c", tc), ("tau_c_nr", tc_nr), ("tau_c_n", tc_n)] {
            let r = event_row(q, s, v, if q == "tau_c_n" { &m_tc_n } else { &m_tc });
            if let Some(v) = v {
                g.1.entry(q).or_default().push(v);
            }
            g.2.entry(q).or_default().push(obs_of(v, s));
            rows.push(r);
        }
        let lo = late_window(tc, s.t_end);
        match exponents(&s.t, &s.r, &s.n, s.n_min, lo) {
            Ok(e) => {
                let method = "OLS of ln y on ln t* over t* >= max(3 tau_c, t_end/10), N >= n_min";
                for (q, f) in [("alpha", e.alpha), ("nu", e.nu)] {
                    let mut r = row(q, s.key, &s.run_id, f.slope, method);
                    r.stderr = f.se_slope;
                    let h = t95(f.points - 2) * f.se_slope;
                    (r.ci_low, r.ci_high) = (f.slope - h, f.slope + h);
                    (r.window_lo, r.window_hi, r.gof) = (e.t_lo, e.t_hi, f.r2);
                    if tc.is_none() {
                        r.note = "tau_c not reached: window from t_end/10".into();
                    }
                    g.1.entry(q).or_default().push(f.slope);
                    rows.push(r);
                }
                let c = e.alpha.slope + e.nu.slope / 2.0;
                let mut r = row(
                    "alpha_plus_nu_over_d",
                    s.key,
                    &s.run_id,
                    c,
                    "alpha + nu/D (0 in a scaling state)",
                );
                r.stderr = (e.alpha.se_slope.powi(2) + (e.nu.se_slope / 2.0).powi(2)).sqrt();
                (r.window_lo, r.window_hi) = (e.t_lo, e.t_hi);
                g.1.entry("alpha_plus_nu_over_d").or_default().push(c);
                rows.push(r);
            }
            Err(e) => {
                let mut r = row("alpha", s.key, &s.run_id, f64::NAN, "OLS of ln <R> on ln t*");
                r.note = e;
                rows.push(r);
            }
        }
        let (zc, below) = z_crossing(&s.t, &s.z);
        rows.push(event_row("z_cross", s, zc, "first t* with z < 4, linear in t*"));
        g.2.entry("z_cross").or_default().push(obs_of(zc, s));
        rows.push(row(
            "z_below_fraction",
            s.key,
            &s.run_id,
            below,
            "fraction of the t* span with z < 4",
        ));
        g.1.entry("z_below_fraction").or_default().push(below);
        g.1.entry("crossed")
            .or_default()
            .push(if zc.is_some() { 1.0 } else { 0.0 });
        // an arrested replica (quasistatic, κ = 0) has unjammed for good, however little of
        // its run was left after the crossing
        let arrested = s.end_reason == "arrested";
        g.1.entry("arrested")
            .or_default()
            .push(if arrested { 1.0 } else { 0.0 });
        if let Some(v) = zc {
            g.1.entry("z_cross").or_default().push(v);
        }
        for (t, sr, sn) in local_slope(&s.t, &s.r, &s.n) {
            slopes.push((s.run_id.clone(), t, sr, sn));
        }
    }
    // grid-point summaries
    let mut jam_by_kappa: BTreeMap<u64, Vec<(f64, &'static str)>> = BTreeMap::new();
    let mut tau_by_phi: BTreeMap<u64, (f64, Vec<Obs>, Vec<Obs>)> = BTreeMap::new();
    for (gi, (gk, (total, vals, events))) in groups.iter().enumerate() {
        let key = gk.map(f64::from_bits);
        for q in [
            "tau_c",
            "tau_c_nr",
            "tau_c_n",
            "alpha",
            "nu",
            "alpha_plus_nu_over_d",
            "z_cross",
            "z_below_fraction",
        ] {
            if censoring == Censoring::Bounds
                && let Some((_, event)) = EVENTS.iter().find(|e| e.0 == q)
            {
                let obs = events.get(q).cloned().unwrap_or_default();
                rows.push(km_summary(q, key, &obs, event, seed.wrapping_add(gi as u64)));
                continue;
            }
            let v = vals.get(q).cloned().unwrap_or_default();
            rows.push(summarise(q, key, &v, *total, "mean over replicas, 95% t interval"));
        }
        let crossed = vals.get("crossed").cloned().unwrap_or_default();
        let frac = vals.get("z_below_fraction").cloned().unwrap_or_default();
        let arrested = vals.get("arrested").cloned().unwrap_or_default();
        let class = if crossed.iter().all(|&c| c == 0.0) {
            "stays_jammed"
        } else if crossed.iter().all(|&c| c == 1.0) && frac.iter().zip(&arrested).all(|(&f, &a)| f > 0.5 || a == 1.0) {
            "unjams"
        } else {
            "fluctuates"
        };
        let mut r = row(
            "jamming",
            key,
            "",
            crossed.iter().sum::<f64>() / crossed.len() as f64,
            "fraction of replicas with z < 4 at some t*",
        );
        r.n_replicas = *total as u64;
        r.note = class.into();
        rows.push(r);
        jam_by_kappa.entry(key[1].to_bits()).or_default().push((key[0], class));
        if key[1] == 0.0 {
            let e = tau_by_phi.entry(key[0].to_bits()).or_insert((key[0], vec![], vec![]));
            e.1.extend(events.get("tau_c").cloned().unwrap_or_default());
            e.2.extend(events.get("tau_c_nr").cloned().unwrap_or_default());
        }
    }
    rows.extend(scaling_rows(dir, &series)?);
    for (kb, list) in &jam_by_kappa {
        let kappa = f64::from_bits(*kb);
        let low = list
            .iter()
            .filter(|(_, c)| *c == "unjams")
            .map(|(p, _)| *p)
            .fold(f64::NAN, f64::max);
        let high = list
            .iter()
            .filter(|(_, c)| *c == "stays_jammed")
            .map(|(p, _)| *p)
            .fold(f64::NAN, f64::min);
        for (q, v, what) in [
            ("phi_c_bracket_low", low, "highest phi that unjams"),
            ("phi_c_bracket_high", high, "lowest phi that stays jammed"),
        ] {
            let mut r = row(q, [f64::NAN, kappa, f64::NAN, f64::NAN], "", v, what);
            r.n_replicas = 0;
            if v.is_nan() {
                r.note = "no such grid point".into();
            }
            rows.push(r);
        }
    }
    if tau_by_phi.len() >= 4 {
        for (suffix, pick) in [("", 1usize), ("_nr", 2usize)] {
            let samples: Vec<(f64, Vec<Obs>)> = tau_by_phi
                .values()
                .map(|(p, a, b)| (*p, if pick == 1 { a.clone() } else { b.clone() }))
                .collect();
            rows.extend(divergence_rows(&samples, suffix, bootstrap, seed, censoring));
        }
    }
    let mech = dir.join("mechanics");
    if mech.is_dir() {
        let fitted = rows
            .iter()
            .find(|r| r.quantity == "phi_c" && r.value.is_finite())
            .map(|r| r.value);
        rows.push(beta_collapse(dir, &mech, phi_c.or(fitted), &series)?);
    }
    Ok((rows, slopes_table(&slopes)))
}

/// A replica's event time as an observation: seen, or bounded by the t* the replica ended at.
fn obs_of(v: Option<f64>, s: &Series) -> Obs {
    v.map_or(Obs::bound(s.t_final), Obs::observed)
}

/// The per-replica row of an event time: its value, or the bound and why.
fn event_row(q: &str, s: &Series, v: Option<f64>, method: &str) -> FitRow {
    let mut r = row(q, s.key, &s.run_id, v.unwrap_or(s.t_final), method);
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

/// φ_c and β of the κ = 0 divergence (suffix "" for τ_c, "_nr" for τ_c^nr).
fn divergence_rows(
    samples: &[(f64, Vec<Obs>)],
    suffix: &str,
    bootstrap: usize,
    seed: u64,
    censoring: Censoring,
) -> Vec<FitRow> {
    let nan_key = [f64::NAN, 0.0, f64::NAN, f64::NAN];
    let total: u64 = samples.iter().map(|s| s.1.len() as u64).sum();
    let failed = |method: &str, e: String| {
        let mut r = row(&format!("phi_c{suffix}"), nan_key, "", f64::NAN, method);
        r.note = e;
        vec![r]
    };
    if censoring == Censoring::Ignore {
        let method = "tau_c = A (phi - phi_c)^-beta: profile over phi_c, OLS of ln(mean tau_c); replicas without tau_c dropped; bootstrap over replicas";
        let kept: Vec<(f64, Vec<f64>)> = samples
            .iter()
            .map(|(p, o)| (*p, o.iter().filter(|x| x.observed).map(|x| x.t).collect()))
            .collect();
        return match divergence(&kept, bootstrap, seed) {
            Ok(d) => [
                ("phi_c", d.phi_c, d.se_phi_c, d.ci_phi_c),
                ("beta", d.beta, d.se_beta, d.ci_beta),
                // the prefactor A, so that the fitted curve can be drawn
                ("tau_c_amplitude", d.amplitude, f64::NAN, (f64::NAN, f64::NAN)),
            ]
            .into_iter()
            .map(|(q, v, se, ci)| {
                let mut r = row(&format!("{q}{suffix}"), nan_key, "", v, method);
                (r.stderr, r.ci_low, r.ci_high, r.gof) = (se, ci.0, ci.1, d.bootstrap as f64);
                r.n_replicas = kept.iter().map(|s| s.1.len() as u64).sum();
                r.note = "--censoring ignore: intervals ignore the replicas that ended before tau_c".into();
                r
            })
            .collect(),
            Err(e) => failed(method, e),
        };
    }
    let method = "tau_c = A (phi - phi_c)^-beta: censored maximum likelihood of ln tau_c (replicas that ended first are bounds), profiled over phi_c; 95% profile-likelihood interval, bootstrap standard error";
    match censored_divergence(samples, bootstrap, seed) {
        Ok(d) => [
            ("phi_c", d.phi_c, d.se_phi_c, d.ci_phi_c, d.loo_phi_c),
            ("beta", d.beta, d.se_beta, d.ci_beta, d.loo_beta),
            // the prefactor A, so that the fitted curve can be drawn
            ("tau_c_amplitude", d.amplitude, f64::NAN, (f64::NAN, f64::NAN), f64::NAN),
        ]
        .into_iter()
        .map(|(q, v, se, ci, loo)| {
            let mut r = row(&format!("{q}{suffix}"), nan_key, "", v, method);
            (r.stderr, r.ci_low, r.ci_high, r.gof, r.loo_shift) = (se, ci.0, ci.1, d.bootstrap as f64, loo);
            r.n_replicas = total;
            if d.bounded > 0 {
                r.censored_by = format!("{} of {total} replicas bounded", d.bounded);
            }
            let mut notes = vec![format!("scatter of ln tau_c {:.3}", d.sigma)];
            if d.open_high && q == "phi_c" {
                notes.push("interval reaches the smallest phi: phi_c just below it is not excluded".into());
            }
            if d.loo_outside {
                notes.push(format!(
                    "WARNING: leaving one phi out moves phi_c by up to {:.2e} and beta by up to {:.3}, outside the interval",
                    d.loo_phi_c, d.loo_beta
                ));
            }
            r.note = notes.join("; ");
            r
        })
        .collect(),
        Err(e) => failed(method, e),
    }
}

/// The scaling-state test per grid point: the distance between the pooled distributions of
/// R/⟨R⟩ at successive distribution times.
fn scaling_rows(dir: &Path, series: &[Series]) -> Result<Vec<FitRow>, String> {
    let mut by_point: BTreeMap<[u64; 4], Vec<&Series>> = BTreeMap::new();
    for s in series {
        by_point.entry(s.key.map(f64::to_bits)).or_default().push(s);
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
            let mut r = row("ks_successive", gk.map(f64::from_bits), "", d, method);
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

/// The collapse exponent β of τ_r(t*) curves, one per φ (means over replicas).
fn beta_collapse(dir: &Path, mech: &Path, phi_c: Option<f64>, series: &[Series]) -> Result<FitRow, String> {
    let method = "minimise the pairwise log-log dispersion of (t* dphi^beta, tau_r dphi^beta); width where it doubles";
    let mut r = row(
        "beta_collapse",
        [f64::NAN, f64::NAN, f64::NAN, f64::NAN],
        "",
        f64::NAN,
        method,
    );
    r.n_replicas = 0;
    let Some(phi_c) = phi_c else {
        r.note = "no phi_c: fit the kappa = 0 divergence first or pass --phi-c".into();
        return Ok(r);
    };
    let phi_of: BTreeMap<&str, f64> = series.iter().map(|s| (s.run_id.as_str(), s.key[0])).collect();
    let mut per: BTreeMap<(u64, u64), Vec<f64>> = BTreeMap::new();
    let mut files: Vec<_> = std::fs::read_dir(mech)
        .map_err(|e| format!("{}: {e}", mech.display()))?
        .flatten()
        .map(|e| e.path())
        .collect();
    files.sort();
    for f in files.iter().filter(|f| f.extension().is_some_and(|x| x == "parquet")) {
        let b = read_all(f).map_err(|e| e.to_string())?;
        let (ids, t, tau) = (
            column_str(&b, "run_id")?,
            column_f64(&b, "t_star")?,
            column_f64(&b, "tau_r")?,
        );
        // saddles (not stable minima) have no solid's relaxation time: left out
        let stable = b
            .column_by_name("stable")
            .and_then(|c| c.as_any().downcast_ref::<arrow_array::BooleanArray>().cloned());
        for k in 0..ids.len() {
            if let Some(&phi) = phi_of.get(ids[k].as_str())
                && tau[k].is_finite()
                && t[k] > 0.0
                && stable.as_ref().is_none_or(|s| s.value(k))
            {
                per.entry((phi.to_bits(), t[k].to_bits())).or_default().push(tau[k]);
            }
        }
    }
    let mut curves: BTreeMap<u64, super::collapse::Curve> = BTreeMap::new();
    for ((pb, tb), v) in &per {
        let phi = f64::from_bits(*pb);
        let c = curves.entry(*pb).or_insert(super::collapse::Curve {
            dphi: phi - phi_c,
            points: vec![],
        });
        c.points
            .push((f64::from_bits(*tb), v.iter().sum::<f64>() / v.len() as f64));
        r.n_replicas = r.n_replicas.max(v.len() as u64);
    }
    let curves: Vec<_> = curves.into_values().collect();
    match super::collapse::collapse(&curves, 0.05, 4.0) {
        Ok(c) => {
            (r.value, r.stderr, r.gof) = (c.beta, c.width, c.measure);
            r.phi = phi_c;
            r.note = format!(
                "phi_c = {phi_c}; {} curves, {} overlapping points",
                curves.len(),
                c.overlaps
            );
            if c.beta - 0.05 < 1e-3 || 4.0 - c.beta < 1e-3 {
                r.note += "; beta at the search boundary [0.05, 4]: not determined by these curves";
            }
        }
        Err(e) => r.note = format!("{}: {e}", dir.display()),
    }
    Ok(r)
}

/// Local slopes per replica and time (results-schema/local_slopes.md).
pub fn slopes_table(slopes: &[(String, f64, f64, f64)]) -> Table {
    Table::new(
        "local_slopes",
        "Local slopes d ln<R>/d ln t* and d ln N/d ln t* per replica and time: has a scaling state been reached?",
    )
    .str("run_id", "", "replica identity", slopes.iter().map(|s| s.0.as_str()))
    .f64("t_star", "t*", "coarsening time", slopes.iter().map(|s| s.1))
    .f64("slope_r", "", "d ln<R> / d ln t* (centred)", slopes.iter().map(|s| s.2))
    .f64("slope_n", "", "d ln N / d ln t* (centred)", slopes.iter().map(|s| s.3))
}

/// The fits as a table (results-schema/fits.md).
pub fn fits_table(rows: &[FitRow]) -> Table {
    Table::new(
        "fits",
        "Fitted quantities in long form: per replica (run_id set) and per grid point (run_id empty).",
    )
    .str(
        "quantity",
        "",
        "what was fitted (see src/fit/mod.rs)",
        rows.iter().map(|r| r.quantity.as_str()),
    )
    .str(
        "run_id",
        "",
        "replica, or empty for a grid-point summary",
        rows.iter().map(|r| r.run_id.as_str()),
    )
    .f64(
        "phi",
        "",
        "target gas fraction (NaN when not a grouping key)",
        rows.iter().map(|r| r.phi),
    )
    .f64("kappa", "", "κ", rows.iter().map(|r| r.kappa))
    .f64(
        "n",
        "",
        "initial bubble count (NaN when not a grouping key)",
        rows.iter().map(|r| r.n),
    )
    .f64(
        "eps_k",
        "",
        "ε_K (NaN when not a grouping key)",
        rows.iter().map(|r| r.eps_k),
    )
    .f64("value", "quantity's", "the estimate", rows.iter().map(|r| r.value))
    .f64(
        "stderr",
        "quantity's",
        "standard error (NaN when none)",
        rows.iter().map(|r| r.stderr),
    )
    .f64(
        "ci_low",
        "quantity's",
        "95% interval, low end",
        rows.iter().map(|r| r.ci_low),
    )
    .f64(
        "ci_high",
        "quantity's",
        "95% interval, high end",
        rows.iter().map(|r| r.ci_high),
    )
    .count(
        "n_replicas",
        "",
        "replicas behind the value",
        rows.iter().map(|r| r.n_replicas),
    )
    .str(
        "method",
        "",
        "how it was computed",
        rows.iter().map(|r| r.method.as_str()),
    )
    .f64(
        "window_lo",
        "t*",
        "fit window start (NaN when none)",
        rows.iter().map(|r| r.window_lo),
    )
    .f64(
        "window_hi",
        "t*",
        "fit window end (NaN when none)",
        rows.iter().map(|r| r.window_hi),
    )
    .f64(
        "gof",
        "",
        "R² of a line fit or bootstrap size, per method (NaN when none)",
        rows.iter().map(|r| r.gof),
    )
    .str(
        "note",
        "",
        "caveats: never reached, no window, classification",
        rows.iter().map(|r| r.note.as_str()),
    )
    .str(
        "estimate",
        "",
        "value, or lower_bound: the event (tau_c, tau_c_nr, tau_c_n, z_cross) was not seen; a replica's value is then the t* it ended at, a grid point's the bound on its median",
        rows.iter().map(|r| r.estimate),
    )
    .str(
        "censored_by",
        "",
        "a replica's bound: why it ended first (t_end | n_min | arrested); a grid point or fit: how many of its replicas are bounds; empty when none",
        rows.iter().map(|r| r.censored_by.as_str()),
    )
    .f64(
        "loo_shift",
        "quantity's",
        "phi_c and beta: the largest change when one gas fraction is left out (NaN otherwise)",
        rows.iter().map(|r| r.loo_shift),
    )
}
