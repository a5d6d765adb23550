//! Coarsening observables of one replica (docs/model.md, "Derived quantities"): the coarsening time τ_c, the growth
//! exponent α over a late-time window, the bubble-number exponent, the local slope, and
//! the moments the packing unjams (z below z_c = 4).

use super::lsq::{LineFit, line};

/// τ_c is when ⟨R⟩ first reaches this multiple of its value at t* = 0 (docs/model.md, "Derived quantities").
pub const TAU_C_FACTOR: f64 = 1.5;
/// Isostatic coordination z_c = 2D.
pub const Z_C: f64 = 4.0;

/// The coarsening time τ_c: the first t* with r(t*) ≥ 1.5 r(0), interpolated linearly in
/// ln t* between the bracketing samples (linearly in t* from t* = 0). `None` when never
/// reached. Samples with non-finite r are skipped.
pub fn coarsening_time(t: &[f64], r: &[f64]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(r)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    let &(t0, r0) = pts.first()?;
    if t0 != 0.0 {
        return None;
    }
    let target = TAU_C_FACTOR * r0;
    for w in pts.windows(2) {
        let ((ta, ra), (tb, rb)) = (w[0], w[1]);
        if rb >= target {
            let f = ((target - ra) / (rb - ra)).clamp(0.0, 1.0);
            return Some(if ta > 0.0 {
                (ta.ln() + f * (tb.ln() - ta.ln())).exp()
            } else {
                ta + f * (tb - ta)
            });
        }
    }
    None
}

/// τ_c from the bubble count, the definition compatible with τ_c in two dimensions: with
/// the gas area conserved N ⟨R²⟩ stays constant, so ⟨R⟩ reaching 1.5 ⟨R⟩(0) at a fixed
/// distribution shape is N falling to N(0)/1.5^D. The first t* with N ≤ N(0)/1.5², found
/// as the crossing of the equivalent radius N^(−1/2), interpolated like τ_c.
pub fn coarsening_time_from_count(t: &[f64], n: &[f64]) -> Option<f64> {
    let r_equiv: Vec<f64> = n
        .iter()
        .map(|&x| if x > 0.0 { x.powf(-0.5) } else { f64::NAN })
        .collect();
    coarsening_time(t, &r_equiv)
}

/// The late-time window rule for α: t* ≥ max(3 τ_c, t_end/10) and N ≥ n_min (only a
/// replica that reached τ_c has one).
pub fn late_window(tau_c: f64, t_end: f64) -> f64 {
    (3.0 * tau_c).max(t_end / 10.0)
}

/// Exponents over a window: α from ⟨R⟩ ∝ t*^α and ν from N ∝ t*^ν (ν = −Dα in a scaling state).
#[derive(Clone, Copy, Debug)]
pub struct Exponents {
    pub alpha: LineFit,
    pub nu: LineFit,
    pub t_lo: f64,
    pub t_hi: f64,
}

pub fn exponents(t: &[f64], r: &[f64], n: &[f64], n_min: f64, t_lo: f64) -> Result<Exponents, String> {
    let sel: Vec<usize> = (0..t.len())
        .filter(|&k| t[k] >= t_lo && t[k] > 0.0 && n[k] >= n_min && r[k].is_finite() && r[k] > 0.0 && n[k] > 0.0)
        .collect();
    if sel.len() < 3 {
        return Err(format!(
            "no late-time window: {} samples with t* >= {t_lo:.4} and N >= {n_min}",
            sel.len()
        ));
    }
    let lt: Vec<f64> = sel.iter().map(|&k| t[k].ln()).collect();
    let lr: Vec<f64> = sel.iter().map(|&k| r[k].ln()).collect();
    let ln: Vec<f64> = sel.iter().map(|&k| n[k].ln()).collect();
    Ok(Exponents {
        alpha: line(&lt, &lr)?,
        nu: line(&lt, &ln)?,
        t_lo: t[sel[0]],
        t_hi: t[*sel.last().expect("non-empty")],
    })
}

/// Local slopes d ln⟨R⟩/d ln t* and d ln N/d ln t* by centred differences at interior
/// samples with t* > 0 (NaN where a value is not positive).
pub fn local_slope(t: &[f64], r: &[f64], n: &[f64]) -> Vec<(f64, f64, f64)> {
    let d = |y: &[f64], k: usize| {
        if y[k - 1] > 0.0 && y[k + 1] > 0.0 {
            (y[k + 1].ln() - y[k - 1].ln()) / (t[k + 1].ln() - t[k - 1].ln())
        } else {
            f64::NAN
        }
    };
    (1..t.len().saturating_sub(1))
        .filter(|&k| t[k - 1] > 0.0)
        .map(|k| (t[k], d(r, k), d(n, k)))
        .collect()
}

/// When z first drops below z_c (interpolated linearly in t*) and the fraction of the run's
/// t* span spent below it (interval by interval, by the mean of its end values). A sample
/// without a backbone (z NaN: every bubble a rattler) is below z_c: rigidity is gone. The
/// crossing into it is the first such sample's time (z is known below z_c there, and no
/// value between the samples is known to interpolate with), and an interval with such an
/// end counts as below.
pub fn z_crossing(t: &[f64], z: &[f64]) -> (Option<f64>, f64) {
    // None: no backbone
    let pts: Vec<(f64, Option<f64>)> = t
        .iter()
        .zip(z)
        .filter(|(a, _)| a.is_finite())
        .map(|(&a, &b)| (a, b.is_finite().then_some(b)))
        .collect();
    let below_zc = |z: Option<f64>| z.is_none_or(|z| z < Z_C);
    let mut first = None;
    if let Some(&(t0, z0)) = pts.first()
        && below_zc(z0)
    {
        first = Some(t0);
    }
    let (mut below, mut span) = (0.0, 0.0);
    for w in pts.windows(2) {
        let ((ta, za), (tb, zb)) = (w[0], w[1]);
        if first.is_none() && below_zc(zb) {
            first = Some(match (za, zb) {
                (Some(za), Some(zb)) => ta + (za - Z_C) / (za - zb) * (tb - ta),
                _ => tb,
            });
        }
        span += tb - ta;
        let mean_below = match (za, zb) {
            (Some(za), Some(zb)) => 0.5 * (za + zb) < Z_C,
            _ => true,
        };
        if mean_below {
            below += tb - ta;
        }
    }
    (first, if span > 0.0 { below / span } else { 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// In a self-similar state with the gas area conserved (N ⟨R⟩² fixed) both definitions
    /// give the same τ_c; a count that falls faster gives an earlier one.
    #[test]
    fn tau_c_from_the_count_agrees_with_tau_c_when_area_is_conserved() {
        let t: Vec<f64> = (0..60)
            .map(|k| if k == 0 { 0.0 } else { 0.01 * 1.15f64.powi(k) })
            .collect();
        let r: Vec<f64> = t.iter().map(|x| 1.0 + 0.3 * x.powf(0.5)).collect();
        let n: Vec<f64> = r.iter().map(|x| 5000.0 / (x * x)).collect();
        let (a, b) = (
            coarsening_time(&t, &r).unwrap(),
            coarsening_time_from_count(&t, &n).unwrap(),
        );
        assert!((a - b).abs() < 1e-9 * a, "{a} vs {b}");
        let faster: Vec<f64> = r.iter().map(|x| 5000.0 / x.powi(3)).collect();
        assert!(coarsening_time_from_count(&t, &faster).unwrap() < a);
        assert_eq!(coarsening_time_from_count(&t, &vec![5000.0; t.len()]), None);
    }

    #[test]
    fn tau_c_interpolates_in_log_time() {
        // r = 1 + t: reaches 1.5 at t = 0.5 exactly on a grid containing no 0.5
        let t = [0.0, 0.1, 0.3, 0.9, 2.7];
        let r: Vec<f64> = t.iter().map(|x| 1.0 + x).collect();
        let tc = coarsening_time(&t, &r).unwrap();
        // linear in ln t between 0.3 (1.3) and 0.9 (1.9): f = 1/3
        assert!((tc - (0.3f64.ln() + (0.9f64.ln() - 0.3f64.ln()) / 3.0).exp()).abs() < 1e-12);
        assert_eq!(coarsening_time(&t, &[1.0, 1.1, 1.2, 1.3, 1.4]), None);
    }

    #[test]
    fn z_crossing_and_fraction() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let z = [4.4, 4.2, 3.8, 3.6, 3.6];
        let (first, frac) = z_crossing(&t, &z);
        assert!((first.unwrap() - 1.5).abs() < 1e-12);
        // interval means: 4.3, 4.0, 3.7, 3.6 → two of four below
        assert!((frac - 0.5).abs() < 1e-12);
    }

    /// Losing the backbone (z null) is a crossing, at the first sample without one, and
    /// the time after it counts as below z_c; 0 would have been interpolated to 4.
    #[test]
    fn no_backbone_is_below_z_c_and_crosses_at_its_first_sample() {
        let t = [0.0, 1.0, 2.0, 4.0];
        let z = [4.6, 4.2, f64::NAN, f64::NAN];
        let (first, frac) = z_crossing(&t, &z);
        assert_eq!(first, Some(2.0));
        assert!((frac - 0.75).abs() < 1e-12, "{frac}");
        // a backbone throughout: no crossing
        assert_eq!(z_crossing(&t, &[4.6, 4.5, 4.4, 4.3]), (None, 0.0));
    }
}
