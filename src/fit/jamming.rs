//! Divergence of the coarsening time at jamming (κ = 0): τ_c = A (φ − φ_c)^(−β), φ_c and β
//! fitted together by profiling φ_c with a straight-line fit of ln τ_c against ln(φ − φ_c),
//! with percentile intervals from a seeded bootstrap over replicas.

use super::lsq::line;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use statrs::statistics::{Data, OrderStatistics};

#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    pub phi_c: f64,
    pub beta: f64,
    pub amplitude: f64,
    /// Residual sum of squares of ln τ_c at the optimum.
    pub ssr: f64,
    pub points: usize,
    /// Bootstrap standard deviations and 95% percentile intervals.
    pub se_phi_c: f64,
    pub se_beta: f64,
    pub ci_phi_c: (f64, f64),
    pub ci_beta: (f64, f64),
    pub bootstrap: usize,
}

/// Best (φ_c, β, A, SSR) for mean coarsening times `tau` at gas fractions `phi`.
pub fn profile_fit(phi: &[f64], tau: &[f64]) -> Result<(f64, f64, f64, f64), String> {
    if phi.len() < 4 {
        return Err(format!(
            "{} gas fractions with a coarsening time; the divergence fit needs at least 4",
            phi.len()
        ));
    }
    if tau.iter().any(|t| !(t.is_finite() && *t > 0.0)) {
        return Err("coarsening times must be finite and > 0".into());
    }
    let pmin = phi.iter().cloned().fold(f64::INFINITY, f64::min);
    let pmax = phi.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let lt: Vec<f64> = tau.iter().map(|t| t.ln()).collect();
    let ssr_at = |delta: f64| -> Option<(f64, f64, f64)> {
        let x: Vec<f64> = phi.iter().map(|p| (p - (pmin - delta)).ln()).collect();
        line(&x, &lt).ok().map(|f| (f.ssr, -f.slope, f.intercept.exp()))
    };
    // φ_c = φ_min − δ, δ log-spaced from 1e-6 to the span plus 0.2
    let (lo, hi) = (1e-6f64.ln(), (pmax - pmin + 0.2).ln());
    let grid: Vec<f64> = (0..120).map(|k| (lo + (hi - lo) * k as f64 / 119.0).exp()).collect();
    let mut best = (f64::INFINITY, 0usize);
    for (k, &d) in grid.iter().enumerate() {
        if let Some((s, _, _)) = ssr_at(d)
            && s < best.0
        {
            best = (s, k);
        }
    }
    if !best.0.is_finite() {
        return Err("no φ_c gives a finite fit".into());
    }
    // golden-section refinement in ln δ around the best grid point
    let k = best.1;
    let (mut a, mut b) = (grid[k.saturating_sub(1)].ln(), grid[(k + 1).min(grid.len() - 1)].ln());
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let f = |u: f64| ssr_at(u.exp()).map_or(f64::INFINITY, |r| r.0);
    for _ in 0..40 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) < f(d) { b = d } else { a = c }
    }
    let delta = (0.5 * (a + b)).exp();
    let (ssr, beta, amp) = ssr_at(delta).ok_or("fit failed at the optimum")?;
    Ok((pmin - delta, beta, amp, ssr))
}

/// Fit the divergence from per-φ replica coarsening times (replicas that never reached
/// 1.5 ⟨R⟩(0) left out), with `bootstrap` seeded resamplings of replicas within each φ.
pub fn divergence(samples: &[(f64, Vec<f64>)], bootstrap: usize, seed: u64) -> Result<Divergence, String> {
    let usable: Vec<&(f64, Vec<f64>)> = samples.iter().filter(|(_, t)| !t.is_empty()).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let phi: Vec<f64> = usable.iter().map(|s| s.0).collect();
    let tau: Vec<f64> = usable.iter().map(|s| mean(&s.1)).collect();
    let (phi_c, beta, amplitude, ssr) = profile_fit(&phi, &tau)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut pcs, mut betas) = (vec![], vec![]);
    for _ in 0..bootstrap {
        let tb: Vec<f64> = usable
            .iter()
            .map(|(_, t)| (0..t.len()).map(|_| t[rng.random_range(0..t.len())]).sum::<f64>() / t.len() as f64)
            .collect();
        if let Ok((pc, b, _, _)) = profile_fit(&phi, &tb) {
            pcs.push(pc);
            betas.push(b);
        }
    }
    let sd = |v: &[f64]| {
        let m = mean(v);
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len().max(2) - 1) as f64).sqrt()
    };
    let ci = |v: &[f64]| {
        if v.len() < 2 {
            return (f64::NAN, f64::NAN);
        }
        let mut d = Data::new(v.to_vec());
        (d.quantile(0.025), d.quantile(0.975))
    };
    Ok(Divergence {
        phi_c,
        beta,
        amplitude,
        ssr,
        points: phi.len(),
        se_phi_c: if pcs.len() > 1 { sd(&pcs) } else { f64::NAN },
        se_beta: if betas.len() > 1 { sd(&betas) } else { f64::NAN },
        ci_phi_c: ci(&pcs),
        ci_beta: ci(&betas),
        bootstrap: pcs.len(),
    })
}
