//! Divergence of the coarsening time at jamming (κ = 0): τ_c = A (φ − φ_c)^(−β), φ_c and β
//! fitted together.
//!
//! - `censored_divergence` (the default): every replica is a point (ln(φ − φ_c), ln τ_c);
//!   a replica that ended before τ_c is a lower bound (docs/model.md, "Derived quantities"). Maximum likelihood of
//!   ln τ_c = ln A − β ln(φ − φ_c) + σ ε with Gaussian ε, bounds entering through their
//!   probability of being exceeded (a censored regression, `censoring::tobit_line`), profiled
//!   over φ_c. Intervals are profile-likelihood intervals (with the small-sample threshold
//!   n ln(1 + F₁,ₙ₋₃/(n − 3)) in place of χ²₁), standard errors come from a seeded bootstrap
//!   over replicas with their censoring, and the leave-one-φ-out shifts of φ_c and β are
//!   reported beside them.
//! - `divergence` (today's rule, `--censoring ignore`): replicas without τ_c are dropped,
//!   the per-φ mean is fitted by least squares, percentile intervals from the bootstrap.

use super::censoring::{Obs, TobitFit, tobit_line};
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
    let lt: Vec<f64> = tau.iter().map(|t| t.ln()).collect();
    let (pmin, grid) = delta_grid(phi, 120);
    let ssr_at = |delta: f64| -> Option<(f64, f64, f64)> {
        let x: Vec<f64> = phi.iter().map(|p| (p - (pmin - delta)).ln()).collect();
        line(&x, &lt).ok().map(|f| (f.ssr, -f.slope, f.intercept.exp()))
    };
    let (delta, _) = maximise_over_delta(&grid, |d| ssr_at(d).map_or(f64::NEG_INFINITY, |r| -r.0))
        .ok_or("no φ_c gives a finite fit")?;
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

/// The censored divergence fit and its uncertainties.
#[derive(Clone, Debug, PartialEq)]
pub struct CensoredDivergence {
    pub phi_c: f64,
    pub beta: f64,
    pub amplitude: f64,
    /// Scatter of ln τ_c about the law.
    pub sigma: f64,
    pub log_lik: f64,
    /// Gas fractions, replicas with τ_c observed, replicas only bounded.
    pub points: usize,
    pub observed: usize,
    pub bounded: usize,
    /// 95% profile-likelihood intervals; `open_high` when φ_c's interval reaches the
    /// smallest fitted φ (the law then cannot exclude φ_c just below it), `open_low` when
    /// it reaches the far end of the profile (no lower bound found): those ends are not
    /// bounds the data set, and are reported as open.
    pub ci_phi_c: (f64, f64),
    pub ci_beta: (f64, f64),
    pub open_high: bool,
    pub open_low: bool,
    /// The intervals widened to hold every leave-one-φ-out estimate (equal to the
    /// intervals with fewer than five gas fractions): what the fit knows once its
    /// sensitivity to single grid points is counted.
    pub ci_phi_c_loo: (f64, f64),
    pub ci_beta_loo: (f64, f64),
    /// Bootstrap standard deviations (NaN without bootstrap) and the resamples that fitted.
    pub se_phi_c: f64,
    pub se_beta: f64,
    pub bootstrap: usize,
    /// Largest |change| of φ_c and β when one gas fraction is left out (NaN with fewer than
    /// five), and whether some such change leaves the interval.
    pub loo_phi_c: f64,
    pub loo_beta: f64,
    pub loo_outside: bool,
}

type Pts = Vec<(f64, f64, bool)>;

fn phis(samples: &[(f64, Vec<Obs>)]) -> Vec<f64> {
    samples.iter().map(|s| s.0).collect()
}

/// (ln(φ − φ_c), ln τ, observed) of every replica for φ_c = φ_min − δ.
fn points_at(samples: &[(f64, Vec<Obs>)], phi_min: f64, delta: f64, out: &mut Pts) {
    out.clear();
    for (phi, obs) in samples {
        let x = (phi - (phi_min - delta)).ln();
        out.extend(obs.iter().map(|o| (x, o.t.ln(), o.observed)));
    }
}

/// The δ = φ_min − φ_c grid of the profiles (φ_c = φ_min − δ): log-spaced from 1e-6 to the
/// φ span plus 0.2. Returns φ_min too.
fn delta_grid(phi: &[f64], n: usize) -> (f64, Vec<f64>) {
    let pmin = phi.iter().copied().fold(f64::INFINITY, f64::min);
    let pmax = phi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = (1e-6f64.ln(), (pmax - pmin + 0.2).ln());
    (
        pmin,
        (0..n)
            .map(|k| (lo + (hi - lo) * k as f64 / (n - 1) as f64).exp())
            .collect(),
    )
}

/// Maximise `f` over ln δ on the grid, then by golden-section refinement in ln δ around the
/// best grid point.
fn maximise_over_delta(grid: &[f64], mut f: impl FnMut(f64) -> f64) -> Option<(f64, f64)> {
    let (mut best, mut k) = (f64::NEG_INFINITY, 0usize);
    for (i, &d) in grid.iter().enumerate() {
        let v = f(d);
        if v > best {
            (best, k) = (v, i);
        }
    }
    if !best.is_finite() {
        return None;
    }
    let (mut a, mut b) = (grid[k.saturating_sub(1)].ln(), grid[(k + 1).min(grid.len() - 1)].ln());
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c.exp()) > f(d.exp()) { b = d } else { a = c }
    }
    let d = (0.5 * (a + b)).exp();
    let v = f(d);
    Some(if v >= best { (d, v) } else { (grid[k], best) })
}

/// The censored fit at its optimum: (δ, fit), or why none.
fn censored_point_fit(samples: &[(f64, Vec<Obs>)]) -> Result<(f64, f64, TobitFit), String> {
    let gas_fractions = samples.iter().filter(|s| !s.1.is_empty()).count();
    if gas_fractions < 4 {
        return Err(format!(
            "{gas_fractions} gas fractions with replicas; the divergence fit needs at least 4"
        ));
    }
    let observed_at = samples.iter().filter(|s| s.1.iter().any(|o| o.observed)).count();
    if observed_at < 3 {
        return Err(format!(
            "τ_c observed at {observed_at} gas fractions; the fit needs at least 3"
        ));
    }
    let (pmin, grid) = delta_grid(&phis(samples), 120);
    let mut pts = Pts::new();
    let mut ll = |d: f64| {
        points_at(samples, pmin, d, &mut pts);
        tobit_line(&pts, None).map_or(f64::NEG_INFINITY, |f| f.log_lik)
    };
    let (delta, _) = maximise_over_delta(&grid, &mut ll).ok_or("no φ_c gives a finite fit")?;
    points_at(samples, pmin, delta, &mut pts);
    let fit = tobit_line(&pts, None)?;
    Ok((pmin, delta, fit))
}

/// The small-sample likelihood-ratio threshold for one parameter of a Gaussian model with
/// three mean parameters fitted to `n` points: n ln(1 + F_{1,n−3}(0.95)/(n − 3)) (exact for
/// linear least squares, χ²₁(0.95) = 3.84 as n → ∞).
fn lr_threshold(n: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, FisherSnedecor};
    if n <= 4 {
        return f64::INFINITY;
    }
    let dof = (n - 3) as f64;
    let f = FisherSnedecor::new(1.0, dof).expect("dof > 0").inverse_cdf(0.95);
    n as f64 * (1.0 + f / dof).ln()
}

/// The interval of `x` around `best` where `ll(x)` stays within `drop` of `ll(best)`,
/// searched on `grid` (sorted) and refined by bisection; an end at the grid's edge is
/// returned as that edge, with a flag.
fn profile_interval(
    grid: &[f64],
    best: f64,
    ll_best: f64,
    drop: f64,
    mut ll: impl FnMut(f64) -> f64,
) -> ((f64, f64), (bool, bool)) {
    let inside = |v: f64| v.is_finite() && ll_best - v <= drop;
    let mut edge = |from: f64, towards: &mut dyn Iterator<Item = &f64>| -> (f64, bool) {
        let mut last_in = from;
        for &x in towards {
            if inside(ll(x)) {
                last_in = x;
            } else {
                // bisection between last_in (inside) and x (outside)
                let (mut a, mut b) = (last_in, x);
                for _ in 0..40 {
                    let m = 0.5 * (a + b);
                    if inside(ll(m)) { a = m } else { b = m }
                }
                return (0.5 * (a + b), false);
            }
        }
        (last_in, true)
    };
    let lo = edge(best, &mut grid.iter().rev().filter(|&&x| x < best));
    let hi = edge(best, &mut grid.iter().filter(|&&x| x > best));
    ((lo.0, hi.0), (lo.1, hi.1))
}

/// Fit the divergence to replica coarsening times with their censoring (see the module
/// comment); `bootstrap` seeded resamplings of replicas within each φ.
pub fn censored_divergence(
    samples: &[(f64, Vec<Obs>)],
    bootstrap: usize,
    seed: u64,
) -> Result<CensoredDivergence, String> {
    let samples: Vec<(f64, Vec<Obs>)> = samples.iter().filter(|s| !s.1.is_empty()).cloned().collect();
    let (pmin, delta, fit) = censored_point_fit(&samples)?;
    let n: usize = samples.iter().map(|s| s.1.len()).sum();
    let observed: usize = samples.iter().map(|s| s.1.iter().filter(|o| o.observed).count()).sum();
    let drop = 0.5 * lr_threshold(n);
    // φ_c: profile over δ
    let (_, grid) = delta_grid(&phis(&samples), 120);
    let mut pts = Pts::new();
    let ((d_lo, d_hi), (at_small, at_large)) = profile_interval(&grid, delta, fit.log_lik, drop, |d| {
        points_at(&samples, pmin, d, &mut pts);
        tobit_line(&pts, None).map_or(f64::NEG_INFINITY, |f| f.log_lik)
    });
    // β: profile over β, maximising over δ at each fixed slope
    let coarse: Vec<f64> = delta_grid(&phis(&samples), 40).1;
    let beta_hat = -fit.b;
    let beta_grid: Vec<f64> = (0..61)
        .map(|k| beta_hat + (k as f64 - 30.0) / 30.0 * (3.0 * beta_hat.abs() + 1.0))
        .collect();
    let ((b_lo, b_hi), _) = profile_interval(&beta_grid, beta_hat, fit.log_lik, drop, |b| {
        maximise_over_delta(&coarse, |d| {
            points_at(&samples, pmin, d, &mut pts);
            tobit_line(&pts, Some(-b)).map_or(f64::NEG_INFINITY, |f| f.log_lik)
        })
        .map_or(f64::NEG_INFINITY, |(_, v)| v)
    });
    let (phi_c, beta) = (pmin - delta, beta_hat);
    let ci_phi_c = (pmin - d_hi, pmin - d_lo);
    let (pcs, betas) = censored_bootstrap(&samples, bootstrap, seed);
    let loo = leave_one_phi_out(&samples, (phi_c, beta), ci_phi_c, (b_lo, b_hi));
    Ok(CensoredDivergence {
        phi_c,
        beta,
        amplitude: fit.a.exp(),
        sigma: fit.sigma,
        log_lik: fit.log_lik,
        points: samples.len(),
        observed,
        bounded: n - observed,
        ci_phi_c,
        ci_beta: (b_lo, b_hi),
        open_high: at_small,
        open_low: at_large,
        ci_phi_c_loo: loo.ci_phi_c,
        ci_beta_loo: loo.ci_beta,
        se_phi_c: sample_sd(&pcs),
        se_beta: sample_sd(&betas),
        bootstrap: pcs.len(),
        loo_phi_c: loo.shift_phi_c,
        loo_beta: loo.shift_beta,
        loo_outside: loo.outside,
    })
}

/// φ_c and β of `bootstrap` seeded resamplings of replicas within each φ, censoring kept
/// with each replica (resamplings the fit refuses are left out).
fn censored_bootstrap(samples: &[(f64, Vec<Obs>)], bootstrap: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut pcs, mut betas) = (vec![], vec![]);
    for _ in 0..bootstrap {
        let resample: Vec<(f64, Vec<Obs>)> = samples
            .iter()
            .map(|(p, o)| (*p, (0..o.len()).map(|_| o[rng.random_range(0..o.len())]).collect()))
            .collect();
        if let Ok((pm, d, f)) = censored_point_fit(&resample) {
            pcs.push(pm - d);
            betas.push(-f.b);
        }
    }
    (pcs, betas)
}

/// The sample standard deviation (NaN below two values).
fn sample_sd(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return f64::NAN;
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// What leaving one gas fraction out does to the censored fit.
struct LeaveOneOut {
    /// The largest shifts of φ_c and β (NaN below 5 gas fractions).
    shift_phi_c: f64,
    shift_beta: f64,
    /// Whether any estimate fell outside the interval.
    outside: bool,
    /// The intervals widened to hold every estimate.
    ci_phi_c: (f64, f64),
    ci_beta: (f64, f64),
}

/// Refit without each gas fraction in turn (from 5 of them up).
fn leave_one_phi_out(
    samples: &[(f64, Vec<Obs>)],
    (phi_c, beta): (f64, f64),
    ci_phi_c: (f64, f64),
    (b_lo, b_hi): (f64, f64),
) -> LeaveOneOut {
    let (mut loo_phi_c, mut loo_beta, mut loo_outside) = (f64::NAN, f64::NAN, false);
    let (mut ci_phi_c_loo, mut ci_beta_loo) = (ci_phi_c, (b_lo, b_hi));
    if samples.len() >= 5 {
        let (mut dp, mut db) = (0.0f64, 0.0f64);
        for k in 0..samples.len() {
            let rest: Vec<(f64, Vec<Obs>)> = samples
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, s)| s.clone())
                .collect();
            if let Ok((pm, d, f)) = censored_point_fit(&rest) {
                let (pc, b) = (pm - d, -f.b);
                dp = dp.max((pc - phi_c).abs());
                db = db.max((b - beta).abs());
                loo_outside |= pc < ci_phi_c.0 || pc > ci_phi_c.1 || b < b_lo || b > b_hi;
                ci_phi_c_loo = (ci_phi_c_loo.0.min(pc), ci_phi_c_loo.1.max(pc));
                ci_beta_loo = (ci_beta_loo.0.min(b), ci_beta_loo.1.max(b));
            }
        }
        (loo_phi_c, loo_beta) = (dp, db);
    }
    LeaveOneOut {
        shift_phi_c: loo_phi_c,
        shift_beta: loo_beta,
        outside: loo_outside,
        ci_phi_c: ci_phi_c_loo,
        ci_beta: ci_beta_loo,
    }
}
