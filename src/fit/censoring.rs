//! Censored observations (docs/model.md, "Derived quantities"): a replica that ends (t_end, n_min, arrest) before
//! an event such as τ_c only bounds its time from below, τ > its last t*. Dropping such
//! replicas biases the times low exactly where they are longest — near φ_c.
//!
//! - `km_median`: the Kaplan–Meier median of event times over replicas, with its lower
//!   bound when fewer than half of the replicas are observed to have the event;
//! - `tobit_line`: the maximum-likelihood straight line y = a + b x with Gaussian scatter σ
//!   for data of which some are only known to exceed a bound (a right-censored, "Tobit"
//!   regression), by expectation–maximisation.

use statrs::function::erf::erfc;
use std::f64::consts::{FRAC_1_SQRT_2, PI};

/// How fits treat replicas that ended before an event (τ_c, a z crossing).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Censoring {
    /// As lower bounds: Kaplan–Meier medians per grid point, the censored divergence fit.
    #[default]
    Bounds,
    /// Dropped (the rule before censoring was handled), for comparison.
    Ignore,
}

/// An event time of one replica: observed, or only known to exceed `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obs {
    pub t: f64,
    pub observed: bool,
}

impl Obs {
    pub fn observed(t: f64) -> Self {
        Obs { t, observed: true }
    }
    pub fn bound(t: f64) -> Self {
        Obs { t, observed: false }
    }
}

/// A median over replicas, or a lower bound on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Median {
    Value(f64),
    /// More than half of the replicas may still be waiting: the median exceeds this.
    AtLeast(f64),
}

impl Median {
    pub fn value(self) -> f64 {
        match self {
            Median::Value(v) | Median::AtLeast(v) => v,
        }
    }
}

/// The Kaplan–Meier median: the first event time at which the estimated survival falls to
/// 1/2 or below. Ties: events before bounds at equal times (a bound at t means the event
/// was not seen up to t). `None` for no data.
pub fn km_median(obs: &[Obs]) -> Option<Median> {
    if obs.is_empty() {
        return None;
    }
    let mut o: Vec<Obs> = obs.iter().filter(|x| x.t.is_finite()).copied().collect();
    if o.is_empty() {
        return None;
    }
    o.sort_by(|a, b| a.t.total_cmp(&b.t).then(b.observed.cmp(&a.observed)));
    let mut at_risk = o.len() as f64;
    let mut s = 1.0;
    let mut k = 0;
    while k < o.len() {
        let t = o[k].t;
        let (mut d, mut c) = (0.0, 0.0);
        while k < o.len() && o[k].t == t {
            if o[k].observed {
                d += 1.0
            } else {
                c += 1.0
            }
            k += 1;
        }
        if d > 0.0 {
            s *= 1.0 - d / at_risk;
            if s <= 0.5 + 1e-12 {
                return Some(Median::Value(t));
            }
        }
        at_risk -= d + c;
    }
    Some(Median::AtLeast(o.last().expect("non-empty").t))
}

/// ln(1 − Φ(u)) and the inverse Mills ratio φ(u)/(1 − Φ(u)), stable for large u.
fn log_sf_and_mills(u: f64) -> (f64, f64) {
    let sf = 0.5 * erfc(u * FRAC_1_SQRT_2);
    let pdf = (-0.5 * u * u).exp() / (2.0 * PI).sqrt();
    if sf > 1e-300 {
        (sf.ln(), pdf / sf)
    } else {
        // asymptotic tail: 1 − Φ(u) ≈ φ(u)/u
        (-0.5 * u * u - u.ln() - 0.5 * (2.0 * PI).ln(), u)
    }
}

/// A fitted censored line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TobitFit {
    pub a: f64,
    pub b: f64,
    pub sigma: f64,
    pub log_lik: f64,
}

/// Log-likelihood of (a, b, σ) for points (x, y, observed): Gaussian density for the
/// observed, the probability of exceeding y for the bounds.
pub fn tobit_log_lik(pts: &[(f64, f64, bool)], a: f64, b: f64, sigma: f64) -> f64 {
    let ln_norm = -sigma.ln() - 0.5 * (2.0 * PI).ln();
    pts.iter()
        .map(|&(x, y, obs)| {
            let u = (y - a - b * x) / sigma;
            if obs {
                ln_norm - 0.5 * u * u
            } else {
                log_sf_and_mills(u).0
            }
        })
        .sum()
}

/// Maximum-likelihood y = a + b x + σ ε (ε standard normal) for points of which the
/// unobserved ones only exceed their y; `slope` fixes b when given. Needs at least three
/// observed points on two distinct x. EM: bounds are replaced by their conditional means
/// and variances, then a least-squares line and σ are refitted, until the likelihood stops
/// rising.
pub fn tobit_line(pts: &[(f64, f64, bool)], slope: Option<f64>) -> Result<TobitFit, String> {
    let n_obs = pts.iter().filter(|p| p.2).count();
    if n_obs < 3 {
        return Err(format!("{n_obs} observed points: a censored line needs at least 3"));
    }
    let xs_obs: Vec<f64> = pts.iter().filter(|p| p.2).map(|p| p.0).collect();
    if slope.is_none() && xs_obs.iter().all(|&x| x == xs_obs[0]) {
        return Err("all observed points share one x".into());
    }
    let n = pts.len() as f64;
    // least squares of (x, y) with weights 1 (y filled in), optionally at a fixed slope
    let ls = |y: &[f64]| -> (f64, f64) {
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = y.iter().sum::<f64>() / n;
        let b = slope.unwrap_or_else(|| {
            let sxy: f64 = pts.iter().zip(y).map(|(p, y)| (p.0 - mx) * (y - my)).sum();
            let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
            sxy / sxx
        });
        (my - b * mx, b)
    };
    // start: the line through the observed points with the bounds taken at face value
    let mut y: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let (mut a, mut b) = ls(&y);
    let mut sigma = (pts.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum::<f64>() / n)
        .sqrt()
        .max(1e-6);
    let mut ll = tobit_log_lik(pts, a, b, sigma);
    let mut var = vec![0.0; pts.len()];
    for _ in 0..2000 {
        for (k, &(x, yb, obs)) in pts.iter().enumerate() {
            if obs {
                y[k] = yb;
                var[k] = 0.0;
            } else {
                let mu = a + b * x;
                let u = (yb - mu) / sigma;
                let lam = log_sf_and_mills(u).1;
                y[k] = mu + sigma * lam;
                var[k] = sigma * sigma * (1.0 + u * lam - lam * lam).max(0.0);
            }
        }
        (a, b) = ls(&y);
        sigma = (pts
            .iter()
            .zip(&y)
            .zip(&var)
            .map(|((p, yk), v)| (yk - a - b * p.0).powi(2) + v)
            .sum::<f64>()
            / n)
            .sqrt()
            .max(1e-9);
        let next = tobit_log_lik(pts, a, b, sigma);
        let gain = next - ll;
        ll = next;
        if gain.abs() < 1e-12 * (1.0 + ll.abs()) {
            break;
        }
    }
    if !(a.is_finite() && b.is_finite() && sigma.is_finite() && ll.is_finite()) {
        return Err("the censored fit did not converge".into());
    }
    Ok(TobitFit {
        a,
        b,
        sigma,
        log_lik: ll,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn km_median_without_censoring_is_the_lower_median() {
        let o: Vec<Obs> = [5.0, 1.0, 3.0, 4.0].into_iter().map(Obs::observed).collect();
        // S drops to 0.5 at the second event
        assert_eq!(km_median(&o), Some(Median::Value(3.0)));
        let o: Vec<Obs> = [5.0, 1.0, 3.0].into_iter().map(Obs::observed).collect();
        assert_eq!(km_median(&o), Some(Median::Value(3.0)));
    }

    #[test]
    fn km_median_with_bounds() {
        // two bounds at 10 beyond two events: S = 0.75, 0.5 → median at the second event
        let o = [
            Obs::observed(2.0),
            Obs::observed(4.0),
            Obs::bound(10.0),
            Obs::bound(10.0),
        ];
        assert_eq!(km_median(&o), Some(Median::Value(4.0)));
        // three of four bounded: never below 1/2 → only a lower bound
        let o = [Obs::observed(2.0), Obs::bound(10.0), Obs::bound(10.0), Obs::bound(12.0)];
        assert_eq!(km_median(&o), Some(Median::AtLeast(12.0)));
        // an early bound removes a replica from the risk set: S = 1·(1 − 1/3) · (1 − 1/2)
        let o = [Obs::bound(1.0), Obs::observed(2.0), Obs::observed(3.0), Obs::bound(9.0)];
        assert_eq!(km_median(&o), Some(Median::Value(3.0)));
    }

    #[test]
    fn tobit_without_bounds_is_least_squares() {
        let pts: Vec<(f64, f64, bool)> = (0..8)
            .map(|k| (k as f64, 1.0 + 0.5 * k as f64 + [0.1, -0.2][k % 2], true))
            .collect();
        let f = tobit_line(&pts, None).unwrap();
        let l = crate::fit::lsq::line(
            &pts.iter().map(|p| p.0).collect::<Vec<_>>(),
            &pts.iter().map(|p| p.1).collect::<Vec<_>>(),
        )
        .unwrap();
        assert!((f.b - l.slope).abs() < 1e-9 && (f.a - l.intercept).abs() < 1e-9);
        // σ is the maximum-likelihood (biased) one: sqrt(SSR / n)
        assert!((f.sigma - (l.ssr / 8.0).sqrt()).abs() < 1e-9);
    }

    #[test]
    fn tobit_bounds_raise_the_line() {
        // the same data with the two largest x only bounded at their values: the fit must
        // put them above the bounds' line, so the slope rises
        let mut pts: Vec<(f64, f64, bool)> = (0..8)
            .map(|k| (k as f64, 1.0 + 0.5 * k as f64 + [0.1, -0.2][k % 2], true))
            .collect();
        let plain = tobit_line(&pts, None).unwrap();
        pts[6].2 = false;
        pts[7].2 = false;
        let cens = tobit_line(&pts, None).unwrap();
        assert!(cens.b > plain.b, "{} vs {}", cens.b, plain.b);
        // and the likelihood is a maximum: small moves lower it
        for (da, db, ds) in [
            (1e-4, 0.0, 0.0),
            (-1e-4, 0.0, 0.0),
            (0.0, 1e-4, 0.0),
            (0.0, -1e-4, 0.0),
            (0.0, 0.0, 1e-4),
            (0.0, 0.0, -1e-4),
        ] {
            assert!(tobit_log_lik(&pts, cens.a + da, cens.b + db, cens.sigma + ds) <= cens.log_lik + 1e-9);
        }
    }
}
