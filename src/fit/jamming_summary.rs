//! Fits across grid points: the φ_c bracket per κ from the jamming classes, the κ = 0
//! divergence τ_c = A (φ − φ_c)^(−β), and the β collapse of the relaxation times.

use super::censoring::Censoring;
use super::censoring::Obs;
use super::jamming::{CensoredDivergence, censored_divergence, divergence};
use super::load::{GridKey, ReplicaData};
use super::rows::row;
use crate::store::dataset::{column_f64, column_str, read_all};
use crate::store::fits::FitRow;
use crate::store::fits::quantity;
use std::collections::BTreeMap;
use std::path::Path;

/// Per family of points (the same κ and every axis but φ: `family`), the highest φ that
/// unjams and the lowest that stays jammed (`classes`: φ and the jamming class of each).
pub(super) fn brackets(family: &GridKey, classes: &[(f64, &str)]) -> Vec<FitRow> {
    let low = classes
        .iter()
        .filter(|(_, c)| *c == "unjams")
        .map(|(p, _)| *p)
        .fold(f64::NAN, f64::max);
    let high = classes
        .iter()
        .filter(|(_, c)| *c == "stays_jammed")
        .map(|(p, _)| *p)
        .fold(f64::NAN, f64::min);
    let mut rows = vec![];
    for (q, v, what) in [
        (quantity::PHI_C_BRACKET_LOW, low, "highest phi that unjams"),
        (quantity::PHI_C_BRACKET_HIGH, high, "lowest phi that stays jammed"),
    ] {
        let mut r = row(q, family, "", v, what);
        r.n_replicas = 0;
        if v.is_nan() {
            r.note = "no such grid point".into();
        }
        rows.push(r);
    }
    rows
}

/// The event times of the κ = 0 points: per φ, τ_c and τ_c^nr of every replica.
pub(super) type EventTimes = BTreeMap<u64, (f64, Vec<Obs>, Vec<Obs>)>;

/// φ_c and β of the κ = 0 divergence (suffix "" for τ_c, "_nr" for τ_c^nr).
pub(super) fn divergence_rows(
    family: &GridKey,
    samples: &[(f64, Vec<Obs>)],
    suffix: &str,
    bootstrap: usize,
    seed: u64,
    censoring: Censoring,
) -> Vec<FitRow> {
    if censoring == Censoring::Ignore {
        uncensored_rows(family, samples, suffix, bootstrap, seed)
    } else {
        censored_rows(family, samples, suffix, bootstrap, seed)
    }
}

/// The row that says why the divergence could not be fitted.
fn failed_row(family: &GridKey, suffix: &str, method: &str, e: String) -> Vec<FitRow> {
    let mut r = row(&format!("phi_c{suffix}"), family, "", f64::NAN, method);
    r.note = e;
    vec![r]
}

/// `--censoring ignore`: the divergence of the replicas that reached τ_c.
fn uncensored_rows(
    family: &GridKey,
    samples: &[(f64, Vec<Obs>)],
    suffix: &str,
    bootstrap: usize,
    seed: u64,
) -> Vec<FitRow> {
    let method = "tau_c = A (phi - phi_c)^-beta: profile over phi_c, OLS of ln(mean tau_c); replicas without tau_c dropped; bootstrap over replicas";
    let kept: Vec<(f64, Vec<f64>)> = samples
        .iter()
        .map(|(p, o)| (*p, o.iter().filter(|x| x.observed).map(|x| x.t).collect()))
        .collect();
    match divergence(&kept, bootstrap, seed) {
        Ok(d) => [
            (quantity::PHI_C, d.phi_c, d.se_phi_c, d.ci_phi_c),
            (quantity::BETA, d.beta, d.se_beta, d.ci_beta),
            // the prefactor A, so that the fitted curve can be drawn
            ("tau_c_amplitude", d.amplitude, f64::NAN, (f64::NAN, f64::NAN)),
        ]
        .into_iter()
        .map(|(q, v, se, ci)| {
            let mut r = row(&format!("{q}{suffix}"), family, "", v, method);
            (r.stderr, r.ci_low, r.ci_high, r.gof) = (se, ci.0, ci.1, d.bootstrap as f64);
            r.n_replicas = kept.iter().map(|s| s.1.len() as u64).sum();
            r.note = "--censoring ignore: intervals ignore the replicas that ended before tau_c".into();
            r
        })
        .collect(),
        Err(e) => failed_row(family, suffix, method, e),
    }
}

/// The divergence by censored maximum likelihood, every replica counted.
fn censored_rows(
    family: &GridKey,
    samples: &[(f64, Vec<Obs>)],
    suffix: &str,
    bootstrap: usize,
    seed: u64,
) -> Vec<FitRow> {
    let total: u64 = samples.iter().map(|s| s.1.len() as u64).sum();
    let method = "tau_c = A (phi - phi_c)^-beta: censored maximum likelihood of ln tau_c (replicas that ended first are bounds), profiled over phi_c; 95% profile-likelihood interval, bootstrap standard error";
    match censored_divergence(samples, bootstrap, seed) {
        Ok(d) => [
            (
                quantity::PHI_C,
                d.phi_c,
                d.se_phi_c,
                d.ci_phi_c,
                d.loo_phi_c,
                d.ci_phi_c_loo,
            ),
            (quantity::BETA, d.beta, d.se_beta, d.ci_beta, d.loo_beta, d.ci_beta_loo),
            // the prefactor A, so that the fitted curve can be drawn
            (
                "tau_c_amplitude",
                d.amplitude,
                f64::NAN,
                (f64::NAN, f64::NAN),
                f64::NAN,
                (f64::NAN, f64::NAN),
            ),
        ]
        .into_iter()
        .map(|(q, v, se, ci, loo, ci_loo)| censored_row(family, suffix, method, &d, total, (q, v, se, ci, loo, ci_loo)))
        .collect(),
        Err(e) => failed_row(family, suffix, method, e),
    }
}

/// One quantity's row of the censored divergence: its intervals (an end the profile ran
/// into is open), the leave-one-φ-out widening and the notes that explain them.
#[allow(clippy::type_complexity)]
fn censored_row(
    family: &GridKey,
    suffix: &str,
    method: &str,
    d: &CensoredDivergence,
    total: u64,
    (q, v, se, ci, loo, ci_loo): (&str, f64, f64, (f64, f64), f64, (f64, f64)),
) -> FitRow {
    let mut r = row(&format!("{q}{suffix}"), family, "", v, method);
    (r.stderr, r.ci_low, r.ci_high, r.gof, r.loo_shift) = (se, ci.0, ci.1, d.bootstrap as f64, loo);
    if !loo.is_nan() {
        (r.ci_low_loo, r.ci_high_loo) = ci_loo;
    }
    // an end the profile ran into is where the search stopped, not a bound the
    // data set: it is open (null), and so is the widened interval there
    if q == quantity::PHI_C {
        if d.open_high {
            (r.ci_high, r.ci_high_loo) = (f64::NAN, f64::NAN);
        }
        if d.open_low {
            (r.ci_low, r.ci_low_loo) = (f64::NAN, f64::NAN);
        }
    }
    r.n_replicas = total;
    if d.bounded > 0 {
        r.censored_by = format!("{} of {total} replicas bounded", d.bounded);
    }
    let mut notes = vec![format!("scatter of ln tau_c {:.3}", d.sigma)];
    if d.open_high && q == quantity::PHI_C {
        notes.push(
            "interval open above (ci_high null): it reaches the smallest phi, so phi_c just below it is not excluded"
                .into(),
        );
    }
    if d.open_low && q == quantity::PHI_C {
        notes.push("interval open below (ci_low null): the profile found no lower bound".into());
    }
    if d.loo_outside {
        notes.push(format!(
            "WARNING: leaving one phi out moves phi_c by up to {:.2e} and beta by up to {:.3}, outside the interval",
            d.loo_phi_c, d.loo_beta
        ));
        if r.ci_low_loo.is_finite() || r.ci_high_loo.is_finite() {
            notes.push(format!(
                "widened to hold every leave-one-phi-out estimate: {} (ci_low_loo, ci_high_loo)",
                crate::store::fits::interval_text(r.ci_low_loo, r.ci_high_loo, |x| format!("{x:.4}"))
            ));
        }
    }
    r.note = notes.join("; ");
    r
}

/// The collapse exponent β of τ_r(t*) curves, one per φ (means over replicas).
pub(super) fn beta_collapse(
    dir: &Path,
    mech: &Path,
    phi_c: Option<f64>,
    series: &[ReplicaData],
) -> Result<FitRow, String> {
    let method = "minimise the pairwise log-log dispersion of (t* dphi^beta, tau_r dphi^beta); width where it doubles";
    let mut r = row(quantity::BETA_COLLAPSE, &GridKey::none(), "", f64::NAN, method);
    r.n_replicas = 0;
    let Some(phi_c) = phi_c else {
        r.note = "no phi_c: fit the kappa = 0 divergence first or pass --phi-c".into();
        return Ok(r);
    };
    let phi_of: BTreeMap<&str, f64> = series.iter().map(|s| (s.run_id.as_str(), s.key.phi)).collect();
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A scan whose φ_c sits against its smallest φ: the profile runs into that edge, so
    /// the row's high end (and its widened one) is null, and the note says it is open.
    #[test]
    fn a_phi_c_interval_that_reaches_the_smallest_phi_is_open_there() {
        let phis = [0.874, 0.876, 0.88, 0.885, 0.89, 0.90, 0.91];
        // τ_c = (φ − 0.87399)^(−0.8), a mild spread, both nearest replicas bounded high
        let samples: Vec<(f64, Vec<Obs>)> = phis
            .iter()
            .map(|&p| {
                let m = (p - 0.87399f64).powf(-0.8);
                let obs = if p == 0.874 {
                    vec![Obs::bound(0.5 * m), Obs::bound(0.6 * m)]
                } else {
                    vec![Obs::observed(0.9 * m), Obs::observed(1.1 * m)]
                };
                (p, obs)
            })
            .collect();
        let d = censored_divergence(&samples, 0, 0).unwrap();
        assert!(
            d.open_high,
            "the planted scan should reach the smallest phi: {:?}",
            d.ci_phi_c
        );
        let rows = divergence_rows(&GridKey::none(), &samples, "", 0, 0, Censoring::Bounds);
        let pc = rows.iter().find(|r| r.quantity == quantity::PHI_C).unwrap();
        assert!(pc.ci_high.is_nan() && pc.ci_high_loo.is_nan(), "{pc:?}");
        assert!(pc.ci_low.is_finite() && pc.ci_low < pc.value, "{pc:?}");
        assert!(pc.note.contains("interval open above"), "{}", pc.note);
        let beta = rows.iter().find(|r| r.quantity == quantity::BETA).unwrap();
        assert!(beta.ci_low.is_finite() && beta.ci_high.is_finite());
    }
}
