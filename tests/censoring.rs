//! The divergence fit under censoring, on synthetic data with a planted answer: τ_c drawn
//! from τ_c = A (φ − φ_c)^(−β) with log-normal replica scatter, censored at a t_end that
//! removes a growing share of the near-critical replicas. The censored fit's 95% intervals
//! must cover the planted φ_c and β in at least 90% of 200 trials and its estimates must
//! be unbiased within their Monte Carlo error; today's rule (drop the replicas that did not
//! reach τ_c) is run on the same data, and fails exactly there.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use wetfoam::fit::censoring::Obs;
use wetfoam::fit::jamming::{censored_divergence, divergence};

const PHI_C: f64 = 0.871;
const BETA: f64 = 0.7;
const AMPLITUDE: f64 = 5.0;
const SIGMA: f64 = 0.3;
const PHIS: [f64; 9] = [0.874, 0.876, 0.878, 0.882, 0.886, 0.892, 0.90, 0.91, 0.92];
const REPLICAS: usize = 4;

/// One synthetic scan: replica τ_c at every φ, bounded at t_end.
fn scan(rng: &mut ChaCha8Rng, t_end: f64) -> Vec<(f64, Vec<Obs>)> {
    let noise = Normal::new(0.0, SIGMA).unwrap();
    PHIS.iter()
        .map(|&phi| {
            let median = AMPLITUDE * (phi - PHI_C).powf(-BETA);
            let obs = (0..REPLICAS)
                .map(|_| {
                    let t = median * noise.sample(rng).exp();
                    if t <= t_end {
                        Obs::observed(t)
                    } else {
                        Obs::bound(t_end)
                    }
                })
                .collect();
            (phi, obs)
        })
        .collect()
}

/// (φ_c interval, β interval, φ_c, β) of one fit.
type Fitted = ((f64, f64), (f64, f64), f64, f64);

struct Tally {
    trials: usize,
    covered_phi_c: usize,
    covered_beta: usize,
    phi_c: Vec<f64>,
    beta: Vec<f64>,
    failed: usize,
}

impl Tally {
    fn new() -> Self {
        Tally {
            trials: 0,
            covered_phi_c: 0,
            covered_beta: 0,
            phi_c: vec![],
            beta: vec![],
            failed: 0,
        }
    }
    fn add(&mut self, fit: Option<Fitted>) {
        self.trials += 1;
        let Some((ci_p, ci_b, p, b)) = fit else {
            self.failed += 1;
            return;
        };
        self.covered_phi_c += (ci_p.0 <= PHI_C && PHI_C <= ci_p.1) as usize;
        self.covered_beta += (ci_b.0 <= BETA && BETA <= ci_b.1) as usize;
        self.phi_c.push(p);
        self.beta.push(b);
    }
    /// Coverage counting a failed fit as not covering.
    fn coverage(&self) -> (f64, f64) {
        let n = self.trials as f64;
        (self.covered_phi_c as f64 / n, self.covered_beta as f64 / n)
    }
    /// Mean of the estimates and its Monte Carlo standard error.
    fn bias(v: &[f64], truth: f64) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        (m - truth, sd / n.sqrt())
    }
}

#[test]
fn censored_intervals_cover_the_planted_divergence() {
    const TRIALS: usize = 200;
    println!("t_end   bounded   censored fit: cover φ_c, β; bias φ_c (MC se), β (MC se)   ignore rule: cover φ_c, β");
    let mut ignore_worst: f64 = 1.0;
    for (k, t_end) in [f64::INFINITY, 400.0, 250.0, 150.0].into_iter().enumerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + k as u64);
        let (mut cens, mut ign) = (Tally::new(), Tally::new());
        let mut bounded = 0usize;
        for trial in 0..TRIALS {
            let data = scan(&mut rng, t_end);
            bounded += data
                .iter()
                .map(|s| s.1.iter().filter(|o| !o.observed).count())
                .sum::<usize>();
            cens.add(
                censored_divergence(&data, 0, 0)
                    .ok()
                    .map(|d| (d.ci_phi_c, d.ci_beta, d.phi_c, d.beta)),
            );
            let kept: Vec<(f64, Vec<f64>)> = data
                .iter()
                .map(|(p, o)| (*p, o.iter().filter(|x| x.observed).map(|x| x.t).collect()))
                .collect();
            ign.add(
                divergence(&kept, 100, trial as u64)
                    .ok()
                    .map(|d| (d.ci_phi_c, d.ci_beta, d.phi_c, d.beta)),
            );
        }
        let (cp, cb) = cens.coverage();
        let (ip, ib) = ign.coverage();
        let (bp, sp) = Tally::bias(&cens.phi_c, PHI_C);
        let (bb, sb) = Tally::bias(&cens.beta, BETA);
        println!(
            "{t_end:>6} {:>8.1}%   {cp:.3}, {cb:.3}; {bp:+.5} ({sp:.5}), {bb:+.4} ({sb:.4})   {ip:.3}, {ib:.3}",
            100.0 * bounded as f64 / (TRIALS * PHIS.len() * REPLICAS) as f64
        );
        assert!(cens.failed == 0, "t_end {t_end}: {} censored fits failed", cens.failed);
        assert!(
            cp >= 0.90 && cb >= 0.90,
            "t_end {t_end}: censored coverage φ_c {cp}, β {cb}"
        );
        // unbiased within its error: the mean offset from the truth is small against the
        // estimator's own spread (MC se × sqrt(trials) is that spread)
        let spread = |se: f64| se * (cens.phi_c.len() as f64).sqrt();
        assert!(
            bp.abs() <= 0.5 * spread(sp),
            "t_end {t_end}: φ_c bias {bp} against a spread {}",
            spread(sp)
        );
        assert!(
            bb.abs() <= 0.5 * spread(sb),
            "t_end {t_end}: β bias {bb} against a spread {}",
            spread(sb)
        );
        ignore_worst = ignore_worst.min(ip.min(ib));
    }
    // today's rule under the heaviest censoring: its intervals are far too narrow
    assert!(
        ignore_worst < 0.80,
        "the ignore rule kept coverage {ignore_worst}: the test does not discriminate"
    );
}

#[test]
fn points_with_most_replicas_bounded_still_constrain_the_fit() {
    // the nearest point fully bounded below its true τ_c: dropping it loses the information
    // that τ_c there exceeds t_end; the censored fit must keep its curve above the bound
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let data = scan(&mut rng, 200.0);
    let d = censored_divergence(&data, 50, 3).unwrap();
    let at = |phi: f64| d.amplitude * (phi - d.phi_c).powf(-d.beta);
    for (phi, obs) in &data {
        if obs.iter().all(|o| !o.observed) {
            // the fitted median may sit below a bound only by the scatter it allows
            assert!(
                at(*phi) > 200.0 * (-2.0 * d.sigma).exp(),
                "φ = {phi}: curve {} vs bound 200",
                at(*phi)
            );
        }
    }
    assert!(d.bounded > 0 && d.bootstrap > 40 && d.se_phi_c.is_finite());
    assert!(d.loo_phi_c.is_finite() && d.loo_beta.is_finite());
}

/// The interval claims only what the fit knows. A scan whose nearest point is half
/// censored: the interval widened by the leave-one-φ-out spread holds the estimate made
/// without that point (the plain profile interval need not: the scan put φ_c =
/// 0.8738 [0.8737, 0.8740] with, and 0.8723 without, its nearest point). Where the φ_c
/// profile runs into the smallest φ, that side is open.
#[test]
fn the_widened_interval_holds_the_fit_without_the_nearest_point_and_open_sides_are_open() {
    let mut checked = 0;
    for seed in 0..20u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let mut data = scan(&mut rng, f64::INFINITY);
        // half the nearest point's replicas end before their τ_c
        let nearest = &mut data[0].1;
        for o in nearest.iter_mut().take(2) {
            *o = Obs::bound(0.5 * o.t);
        }
        let (Ok(d), Ok(without)) = (censored_divergence(&data, 0, 0), censored_divergence(&data[1..], 0, 0)) else {
            continue;
        };
        checked += 1;
        let (lo, hi) = d.ci_phi_c_loo;
        assert!(
            lo <= d.ci_phi_c.0 && hi >= d.ci_phi_c.1,
            "seed {seed}: widened {lo}..{hi} vs {:?}",
            d.ci_phi_c
        );
        assert!(
            lo <= without.phi_c && without.phi_c <= hi,
            "seed {seed}: without the nearest point φ_c = {}, outside the widened interval [{lo}, {hi}]",
            without.phi_c
        );
        if d.open_high {
            assert!(d.ci_phi_c.1 >= PHIS[0] - 1e-5, "an open side is the smallest φ's edge");
        }
    }
    assert!(checked >= 15, "only {checked} of 20 scans fitted");
}
