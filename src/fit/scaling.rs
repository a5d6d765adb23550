//! The scaling-state test: in a self-similar coarsening state the distribution of R/⟨R⟩
//! stops changing. Its distance between successive distribution times is the two-sample
//! Kolmogorov–Smirnov statistic D = sup |F₁ − F₂| of the pooled samples.

/// D = sup_x |F_a(x) − F_b(x)| of two samples (NaN values are ignored); NaN when either
/// is empty.
pub fn ks_distance(a: &[f64], b: &[f64]) -> f64 {
    let sorted = |v: &[f64]| {
        let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        s.sort_by(f64::total_cmp);
        s
    };
    let (a, b) = (sorted(a), sorted(b));
    if a.is_empty() || b.is_empty() {
        return f64::NAN;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (mut i, mut j, mut d) = (0, 0, 0.0f64);
    while i < a.len() && j < b.len() {
        let x = a[i].min(b[j]);
        // step past every copy of x in both samples before comparing
        while i < a.len() && a[i] == x {
            i += 1;
        }
        while j < b.len() && b[j] == x {
            j += 1;
        }
        d = d.max((i as f64 / na - j as f64 / nb).abs());
    }
    d
}

/// The asymptotic p-value of D for samples of sizes `na`, `nb` (Kolmogorov's distribution
/// with Stephens' small-sample correction). It assumes independent draws: bubbles of one
/// replica at two times are not, so read it as a guide.
pub fn ks_p_value(d: f64, na: usize, nb: usize) -> f64 {
    if !d.is_finite() || na == 0 || nb == 0 {
        return f64::NAN;
    }
    let ne = (na * nb) as f64 / (na + nb) as f64;
    let lambda = (ne.sqrt() + 0.12 + 0.11 / ne.sqrt()) * d;
    if lambda < 0.2 {
        return 1.0;
    }
    let mut sum = 0.0;
    for k in 1..=100 {
        let k = k as f64;
        let term = (-2.0 * k * k * lambda * lambda).exp();
        sum += if k as i64 % 2 == 1 { term } else { -term };
        if term < 1e-12 {
            break;
        }
    }
    (2.0 * sum).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn distance_of_shifted_uniforms_is_the_shift() {
        let a: Vec<f64> = (0..2000).map(|i| (i as f64 + 0.5) / 2000.0).collect();
        let b: Vec<f64> = a.iter().map(|x| x + 0.1).collect();
        assert!((ks_distance(&a, &b) - 0.1).abs() < 1e-3);
        assert_eq!(ks_distance(&a, &a), 0.0);
        assert!(ks_distance(&a, &[]).is_nan());
    }

    /// Under the null (both samples from one distribution) the p-value is about uniform:
    /// about 5% of trials fall below 0.05.
    #[test]
    fn p_values_are_calibrated_under_the_null() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let trials = 2000;
        let mut below = 0;
        for _ in 0..trials {
            let a: Vec<f64> = (0..150).map(|_| rng.random::<f64>()).collect();
            let b: Vec<f64> = (0..200).map(|_| rng.random::<f64>()).collect();
            if ks_p_value(ks_distance(&a, &b), a.len(), b.len()) < 0.05 {
                below += 1;
            }
        }
        let frac = below as f64 / trials as f64;
        assert!((0.03..0.07).contains(&frac), "{frac}");
        // and a real difference is found
        let a: Vec<f64> = (0..300).map(|_| rng.random::<f64>()).collect();
        let b: Vec<f64> = (0..300).map(|_| rng.random::<f64>().powf(1.5)).collect();
        assert!(ks_p_value(ks_distance(&a, &b), 300, 300) < 1e-3);
    }
}
