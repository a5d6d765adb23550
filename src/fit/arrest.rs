//! Where coarsening stops (docs/jamming.md): per grid point the fraction of replicas whose
//! gas exchange stopped, and per family of points across φ the boundary φ_a where that
//! fraction falls through one half. Two rules say when a replica stopped:
//! - `ARREST`: the engine's (`end_reason = arrested`, quasistatic replicas only);
//! - `STOPPED`: read off the record, the same for every mode, so that the overdamped mode's
//!   boundary at finite ε_K can be set beside the limit's (`stopped`).
//!
//! The fraction's interval is Clopper–Pearson's (exact, inside [0, 1]). The boundary is the
//! maximum-likelihood φ_a of a logistic law p(φ) = 1 / (1 + exp((φ − φ_a)/w)) over the
//! replicas (binomial), with w > 0 profiled out; its interval is the profile-likelihood
//! region 2 (ℓ_max − ℓ(φ_a)) ≤ 3.84. When the replicas separate completely (every one
//! below some φ arrests, none above) the likelihood is flat across the gap between the
//! two grid points and the interval is that gap (widened by where the profile stays
//! within 3.84), so it claims no more than the grid resolves.

use super::load::GridKey;
use super::rows::row;
use crate::store::fits::FitRow;
use crate::store::fits::quantity;
use statrs::distribution::{Beta, ContinuousCDF};

/// χ²₁ 95% quantile: the profile-likelihood interval's height.
const CHI2_95: f64 = 3.841_458_820_694_124;

/// Replicas of one grid point: how many stopped (by the rule at hand), of how many, and how
/// many of those stops the rule cannot vouch for (`heun_stop_vouched`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    pub stopped: usize,
    pub total: usize,
    pub doubtful: usize,
}

/// A rule for "this replica stopped coarsening" and the names of its rows.
pub(super) struct Rule {
    pub fraction: &'static str,
    pub boundary: &'static str,
    /// What the fraction counts, for the rows' method.
    what: &'static str,
    /// The past participle the notes use ("3 of 4 arrested").
    verb: &'static str,
}

/// The engine's arrest (quasistatic replicas).
pub(super) const ARREST: Rule = Rule {
    fraction: quantity::ARREST_FRACTION,
    boundary: quantity::ARREST_BOUNDARY,
    what: "replicas with end_reason arrested (gas exchange stopped)",
    verb: "arrested",
};

/// Coarsening stopped by the record (every mode; `stopped`).
pub(super) const STOPPED: Rule = Rule {
    fraction: quantity::STOPPED_FRACTION,
    boundary: quantity::STOPPED_BOUNDARY,
    what: "replicas whose coarsening stopped (ended at t_end or arrested, exchange per bubble below 1e-3 Rbar^2 per t* at the last record)",
    verb: "stopped",
};

/// The exchange per bubble, in R̄² per unit t*, below which the record says that coarsening
/// has stopped: the quasistatic mode's arrest threshold (docs/quasistatic.md), which
/// separates jammed packings (0.1–0.6) from arrested ones (about 1e-5).
pub const STOPPED_EXCHANGE: f64 = 1e-3;

/// Whether a replica's coarsening stopped within its run, from its record alone: it ran to
/// t_end (or arrested), not to n_min or the box limit, and at its last record the gas
/// exchange per bubble, (film + continuous) / (N R̄²), was below `STOPPED_EXCHANGE`. The
/// overdamped mode never reaches exact force balance and so never arrests by the engine's
/// rule; at κ = 0 a packing that has lost its backbone keeps only the films its finite
/// relaxation has not yet opened, and this reads whether they still exchange.
/// `exchange` is Σ|dV/dt*| over films and the continuous phase, in length² per t*.
pub fn stopped(end_reason: &str, exchange: f64, n: f64, mean_radius: f64) -> bool {
    matches!(end_reason, "t_end" | "arrested") && exchange / (n * mean_radius * mean_radius) < STOPPED_EXCHANGE
}

/// Heun's tolerance at and below which its stops are vouched for. Why: Heun's error is
/// absolute, and a contact whose overlap lies far below `tol` does not show in it, so its
/// steps may grow past the stability limit 2/λ_max once the backbone is lost; the Euler
/// predictor then pushes such a pair apart, the corrector keeps it apart, and the
/// packing's last films open. An accurate integration keeps those films, which exchange
/// slowly on. Measured (docs/performance.md, "Why the smoke grid fails at φ = 0.86,
/// κ = 0"): at tol 1e-6 Heun stops where RKC2 at 1e-6 … 1e-8 and Heun at 1e-8 do
/// not; at 1e-7 it is between.
pub const HEUN_VOUCHED_TOL: f64 = 1e-8;

/// Whether a stop of a replica integrated by Heun at `tol` is the dynamics' rather than
/// possibly the integrator's (None: not a Heun replica, nothing to doubt).
pub fn heun_stop_vouched(tol: Option<f64>) -> bool {
    tol.is_none_or(|t| t <= HEUN_VOUCHED_TOL)
}

/// The exact (Clopper–Pearson) 95% interval of a binomial fraction.
pub fn clopper_pearson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let (k, nf) = (k as f64, n as f64);
    let lo = if k == 0.0 {
        0.0
    } else {
        Beta::new(k, nf - k + 1.0).map_or(f64::NAN, |b| b.inverse_cdf(0.025))
    };
    let hi = if k == nf {
        1.0
    } else {
        Beta::new(k + 1.0, nf - k).map_or(f64::NAN, |b| b.inverse_cdf(0.975))
    };
    (lo, hi)
}

/// The per-point row.
pub(super) fn fraction_row(rule: &Rule, key: &GridKey, t: Tally) -> FitRow {
    let method = format!("fraction of {}; Clopper-Pearson 95% interval", rule.what);
    let mut r = row(rule.fraction, key, "", t.stopped as f64 / t.total as f64, &method);
    (r.ci_low, r.ci_high) = clopper_pearson(t.stopped, t.total);
    r.n_replicas = t.total as u64;
    r.note = format!("{} of {} {}", t.stopped, t.total, rule.verb);
    if t.doubtful > 0 {
        r.note += &doubt(t.doubtful);
    }
    r
}

/// The note on stops the rule cannot vouch for.
fn doubt(k: usize) -> String {
    format!(
        "; {k} of these by Heun at tol above {HEUN_VOUCHED_TOL:e}, which can stop coarsening that an accurate integration continues (rerun with integrator = \"rkc\")"
    )
}

/// Binomial log-likelihood of the logistic law at (φ_a, w).
fn log_likelihood(points: &[(f64, Tally)], phi_a: f64, w: f64) -> f64 {
    points
        .iter()
        .map(|(phi, t)| {
            let x = (phi - phi_a) / w;
            // ln p = −ln(1 + e^x), ln(1 − p) = x − ln(1 + e^x), written without overflow
            let softplus = if x > 0.0 {
                x + (-x).exp().ln_1p()
            } else {
                x.exp().ln_1p()
            };
            let (k, n) = (t.stopped as f64, t.total as f64);
            -k * softplus + (n - k) * (x - softplus)
        })
        .sum()
}

/// ℓ at φ_a, maximised over w > 0 (golden section in ln w over 1e-6 … 1).
fn profile(points: &[(f64, Tally)], phi_a: f64) -> f64 {
    let f = |lw: f64| log_likelihood(points, phi_a, lw.exp());
    let (mut a, mut b) = ((1e-6f64).ln(), 0.0f64);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..80 {
        if fc > fd {
            b = d;
            (d, fd) = (c, fc);
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    // the ends too: a step (w → 0) is the maximum when the replicas separate
    [fc, fd, f((1e-6f64).ln()), f(0.0)]
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Where the fraction falls through one half, or why there is no such φ.
#[derive(Clone, Debug, PartialEq)]
pub enum Boundary {
    Fitted {
        phi_a: f64,
        ci: (f64, f64),
        /// The interval reaches the end of the profile's range (open there).
        open_low: bool,
        open_high: bool,
    },
    /// Every replica stopped (`all`), or none did: the boundary lies beyond the scan.
    Beyond { all: bool },
    /// Some stopped, but at one gas fraction only: the fraction's fall through ½ is not
    /// located (the likelihood is flat in φ_a on both sides).
    OneGasFraction,
}

/// Profile resolution in φ.
const PROFILE_STEP: f64 = 1e-4;

/// The logistic boundary of `points` (φ, tally), φ ascending.
pub fn boundary(points: &[(f64, Tally)]) -> Boundary {
    let k: usize = points.iter().map(|p| p.1.stopped).sum();
    let n: usize = points.iter().map(|p| p.1.total).sum();
    if k == 0 || k == n {
        return Boundary::Beyond { all: k == n };
    }
    if points.len() < 2 {
        return Boundary::OneGasFraction;
    }
    let lo = points.first().map_or(0.0, |p| p.0) - 0.02;
    let hi = points.last().map_or(0.0, |p| p.0) + 0.02;
    let steps = ((hi - lo) / PROFILE_STEP).ceil() as usize;
    let grid: Vec<(f64, f64)> = (0..=steps)
        .map(|i| {
            let phi = lo + i as f64 * PROFILE_STEP;
            (phi, profile(points, phi))
        })
        .collect();
    let best = grid.iter().map(|g| g.1).fold(f64::NEG_INFINITY, f64::max);
    // the maximum (the middle of a flat top, as under complete separation)
    let top: Vec<f64> = grid.iter().filter(|g| best - g.1 <= 1e-9).map(|g| g.0).collect();
    let phi_a = 0.5 * (top[0] + top[top.len() - 1]);
    let inside: Vec<f64> = grid
        .iter()
        .filter(|g| 2.0 * (best - g.1) <= CHI2_95)
        .map(|g| g.0)
        .collect();
    let (a, b) = (inside[0], inside[inside.len() - 1]);
    Boundary::Fitted {
        phi_a,
        ci: (a, b),
        open_low: a <= lo,
        open_high: b >= hi,
    }
}

/// The family's boundary row (`family`: the family's key, κ set).
pub(super) fn boundary_row(rule: &Rule, family: &GridKey, points: &[(f64, Tally)]) -> FitRow {
    let method = format!(
        "phi where the {} falls through 1/2: logistic law 1/(1+exp((phi-phi_a)/w)), binomial maximum likelihood with w profiled out, 95% profile-likelihood interval",
        rule.fraction.replace('_', " ")
    );
    let total: usize = points.iter().map(|p| p.1.total).sum();
    let mut r = row(rule.boundary, family, "", f64::NAN, &method);
    r.n_replicas = total as u64;
    match boundary(points) {
        // no value, and the one side the scan bounds: (open, smallest φ] or [largest φ, open)
        Boundary::Beyond { all: false } => {
            r.ci_high = points.first().map_or(f64::NAN, |p| p.0);
            r.note = format!("no replica {}: the boundary lies below the smallest phi", rule.verb)
        }
        Boundary::OneGasFraction => {
            r.note = "one gas fraction: where the fraction falls through 1/2 is not located".into()
        }
        Boundary::Beyond { all: true } => {
            r.ci_low = points.last().map_or(f64::NAN, |p| p.0);
            r.note = format!("every replica {}: the boundary lies above the largest phi", rule.verb)
        }
        Boundary::Fitted {
            phi_a,
            ci,
            open_low,
            open_high,
        } => {
            r.value = phi_a;
            (r.ci_low, r.ci_high) = ci;
            let mut notes = vec![format!("{} gas fractions, {total} replicas", points.len())];
            // an end at the edge of the profiled range is not a bound the data set
            if open_low {
                r.ci_low = f64::NAN;
            }
            if open_high {
                r.ci_high = f64::NAN;
            }
            if open_low || open_high {
                notes.push("the interval reaches the edge of the profiled range: open there (null)".into());
            }
            r.note = notes.join("; ");
        }
    }
    let doubtful: usize = points.iter().map(|p| p.1.doubtful).sum();
    if doubtful > 0 {
        r.note += &doubt(doubtful);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(stopped: usize, total: usize) -> Tally {
        Tally {
            stopped,
            total,
            doubtful: 0,
        }
    }

    #[test]
    fn clopper_pearson_matches_the_closed_forms() {
        // k = 0: upper end 1 − 0.025^(1/n); k = n: lower end 0.025^(1/n)
        for n in [1usize, 4, 10] {
            let (lo, hi) = clopper_pearson(0, n);
            assert_eq!(lo, 0.0);
            assert!(
                (hi - (1.0 - 0.025f64.powf(1.0 / n as f64))).abs() < 1e-9,
                "n = {n}: {hi}"
            );
            let (lo, hi) = clopper_pearson(n, n);
            assert_eq!(hi, 1.0);
            assert!((lo - 0.025f64.powf(1.0 / n as f64)).abs() < 1e-9, "n = {n}: {lo}");
        }
        // a tabulated value: k = 2 of n = 4 gives [0.0676, 0.9324]
        let (lo, hi) = clopper_pearson(2, 4);
        assert!((lo - 0.0676).abs() < 1e-4 && (hi - 0.9324).abs() < 1e-4, "{lo} {hi}");
    }

    #[test]
    fn the_boundary_of_a_known_logistic_law_is_recovered_and_covered() {
        use rand::{RngExt, SeedableRng};
        let (phi_a, w) = (0.915, 0.006);
        let phis: Vec<f64> = (0..9).map(|i| 0.88 + 0.01 * i as f64).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let (mut covered, trials) = (0, 100);
        for _ in 0..trials {
            let points: Vec<(f64, Tally)> = phis
                .iter()
                .map(|&phi| {
                    let p = 1.0 / (1.0 + ((phi - phi_a) / w).exp());
                    let k = (0..12).filter(|_| rng.random::<f64>() < p).count();
                    (phi, t(k, 12))
                })
                .collect();
            if let Boundary::Fitted { ci, .. } = boundary(&points)
                && ci.0 <= phi_a
                && phi_a <= ci.1
            {
                covered += 1;
            }
        }
        // a 95% interval, grid-limited: at least 88 of 100
        assert!(covered >= 88, "covered {covered}/{trials}");
    }

    #[test]
    fn complete_separation_gives_the_gap_between_the_grid_points() {
        let points = [(0.90, t(4, 4)), (0.91, t(4, 4)), (0.92, t(0, 4)), (0.93, t(0, 4))];
        let Boundary::Fitted { phi_a, ci, .. } = boundary(&points) else {
            panic!("no fit")
        };
        assert!((phi_a - 0.915).abs() < 2e-4, "{phi_a}");
        // the interval holds the whole gap and claims nothing beyond the next grid points
        assert!(ci.0 <= 0.9101 && ci.1 >= 0.9199, "{ci:?}");
        assert!(ci.0 > 0.90 && ci.1 < 0.93, "{ci:?}");
    }

    /// Two grid points, the lower one split: nothing below it bounds the boundary, so the
    /// row's low end is open (null), not the edge of the profiled range.
    #[test]
    fn an_interval_at_the_edge_of_the_profile_is_open_in_the_row() {
        let points = [(0.91, t(2, 4)), (0.92, t(0, 4))];
        let Boundary::Fitted { open_low, .. } = boundary(&points) else {
            panic!("no fit")
        };
        assert!(open_low);
        let r = boundary_row(&ARREST, &GridKey::none(), &points);
        assert!(
            r.ci_low.is_nan() && r.ci_high.is_finite() && r.value.is_finite(),
            "{r:?}"
        );
        assert!(r.note.contains("open there"), "{}", r.note);
    }

    /// The record's rule: only a replica that ran to t_end (or arrested) can have stopped,
    /// and only with its exchange per bubble, in units of R̄², below the threshold.
    #[test]
    fn stopped_reads_the_exchange_per_bubble_in_units_of_rbar() {
        let (n, rbar) = (400.0, 0.006);
        let at = |per_bubble: f64| per_bubble * n * rbar * rbar;
        assert!(stopped("t_end", at(1e-5), n, rbar));
        assert!(stopped("arrested", at(0.0), n, rbar));
        assert!(!stopped("t_end", at(1.01e-3), n, rbar));
        // a jammed packing exchanges 0.1–0.6 R̄² per bubble and per t*
        assert!(!stopped("t_end", at(0.1), n, rbar));
        for end in ["n_min", "box_limit", "failed"] {
            assert!(!stopped(end, 0.0, n, rbar), "{end}");
        }
        // a table without R̄ (NaN) says nothing stopped
        assert!(!stopped("t_end", 0.0, n, f64::NAN));
        // the threshold is the engine's arrest threshold, so both rules agree on arrest
        assert_eq!(STOPPED_EXCHANGE, crate::engine::quasistatic::ARREST_EXCHANGE);
    }

    #[test]
    fn the_notes_name_the_rule() {
        let r = boundary_row(&STOPPED, &GridKey::none(), &[(0.9, t(0, 3)), (0.91, t(0, 2))]);
        assert_eq!(r.quantity, quantity::STOPPED_BOUNDARY);
        // no value; the interval is the side the scan bounds
        assert!(r.value.is_nan() && r.ci_low.is_nan() && r.ci_high == 0.9, "{r:?}");
        assert_eq!(r.note, "no replica stopped: the boundary lies below the smallest phi");
        let r = boundary_row(&ARREST, &GridKey::none(), &[(0.9, t(3, 3)), (0.92, t(2, 2))]);
        assert!(r.value.is_nan() && r.ci_low == 0.92 && r.ci_high.is_nan(), "{r:?}");
        assert_eq!(
            r.note,
            "every replica arrested: the boundary lies above the largest phi"
        );
        let r = fraction_row(&STOPPED, &GridKey::none(), t(1, 4));
        assert_eq!((r.value, r.note.as_str()), (0.25, "1 of 4 stopped"));
    }

    /// Stops of Heun replicas integrated at a tolerance that cannot vouch for them are
    /// named on the point's row and on the boundary; RKC2's, quasistatic replicas' and
    /// Heun's at 1e-8 are not.
    #[test]
    fn heun_stops_above_the_vouched_tolerance_are_named() {
        assert!(!heun_stop_vouched(Some(1e-6)) && !heun_stop_vouched(Some(1e-7)));
        assert!(!heun_stop_vouched(Some(f64::NAN)));
        assert!(heun_stop_vouched(Some(1e-8)) && heun_stop_vouched(None));
        let doubtful = Tally { doubtful: 3, ..t(3, 4) };
        let r = fraction_row(&STOPPED, &GridKey::none(), doubtful);
        assert!(
            r.note
                .starts_with("3 of 4 stopped; 3 of these by Heun at tol above 1e-8"),
            "{}",
            r.note
        );
        assert_eq!(r.value, 0.75);
        let r = boundary_row(&STOPPED, &GridKey::none(), &[(0.88, doubtful), (0.9, t(0, 4))]);
        assert!(r.note.contains("; 3 of these by Heun"), "{}", r.note);
        assert!(!fraction_row(&STOPPED, &GridKey::none(), t(3, 4)).note.contains("Heun"));
    }

    /// A split at a single gas fraction locates nothing: no value, no interval (it was
    /// written as that φ with both sides open).
    #[test]
    fn one_gas_fraction_locates_no_boundary() {
        assert_eq!(boundary(&[(0.875, t(2, 4))]), Boundary::OneGasFraction);
        let r = boundary_row(&STOPPED, &GridKey::none(), &[(0.875, t(2, 4))]);
        assert!(r.value.is_nan() && r.ci_low.is_nan() && r.ci_high.is_nan(), "{r:?}");
        assert!(r.note.starts_with("one gas fraction"), "{}", r.note);
    }

    #[test]
    fn all_or_none_arrested_has_no_boundary() {
        assert!(matches!(
            boundary(&[(0.9, t(3, 3)), (0.91, t(2, 2))]),
            Boundary::Beyond { .. }
        ));
        assert!(matches!(
            boundary(&[(0.9, t(0, 3)), (0.91, t(0, 2))]),
            Boundary::Beyond { .. }
        ));
    }
}
