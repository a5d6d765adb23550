//! The film contact "area" A_ij: in 2D the chord of the overlap lens (docs/model.md, "Gas exchange").

/// Chord length of two overlapping disks at centre distance d.
///
/// A = sqrt[(d² − (R_i − R_j)²)((R_i + R_j)² − d²)] / d, the common chord of the two circles.
/// *Ours:* for d² ≤ |R_i² − R_j²| (the chord would shrink again at deeper overlap, and is
/// undefined once a disk's centre passes inside the other) use the maximum 2 min(R_i, R_j),
/// so that A grows monotonically with overlap and is never NaN. Zero when not overlapping.
#[inline]
pub fn chord(d: f64, ri: f64, rj: f64) -> f64 {
    let s = ri + rj;
    if d >= s {
        return 0.0;
    }
    let d2 = d * d;
    if d2 <= (ri * ri - rj * rj).abs() {
        return 2.0 * ri.min(rj);
    }
    let diff = ri - rj;
    let prod = (d2 - diff * diff) * (s * s - d2);
    prod.max(0.0).sqrt() / d
}

/// `chord` from d², 1/d (already at hand in the pair loop) and the radii, for overlapping
/// pairs (d < R_i + R_j); the same formula and cap.
#[inline]
pub fn chord_with_inverse(d2: f64, inv_d: f64, ri: f64, rj: f64) -> f64 {
    if d2 <= (ri * ri - rj * rj).abs() {
        return 2.0 * ri.min(rj);
    }
    let (s, diff) = (ri + rj, ri - rj);
    ((d2 - diff * diff) * (s * s - d2)).max(0.0).sqrt() * inv_d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent lens computation: bisect for the angle θ on circle i at which a point of
    /// circle i lies on circle j; the chord is 2 R_i sin θ.
    fn lens_chord_by_bisection(d: f64, ri: f64, rj: f64) -> f64 {
        // distance from (ri cosθ, ri sinθ) to (d, 0), decreasing in θ→0 ... increasing in θ
        let g = |t: f64| {
            let (x, y) = (ri * t.cos() - d, ri * t.sin());
            (x * x + y * y).sqrt() - rj
        };
        let (mut lo, mut hi) = (0.0f64, std::f64::consts::PI);
        // g(0) = |ri − d| − rj < 0 for overlapping, non-nested disks; g(π) = ri + d − rj > 0
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g(mid) < 0.0 { lo = mid } else { hi = mid }
        }
        let t = 0.5 * (lo + hi);
        // The chord lies at x = ri cos t; its half length is ri sin t.
        2.0 * ri * t.sin()
    }

    #[test]
    fn symmetric_and_zero_at_touching() {
        for &(ri, rj) in &[(1.0, 1.0), (1.0, 0.6), (0.3, 0.9)] {
            assert_eq!(chord(ri + rj, ri, rj), 0.0);
            for k in 1..50 {
                let d = (ri + rj) * (1.0 - k as f64 / 50.0);
                assert_eq!(chord(d, ri, rj), chord(d, rj, ri));
            }
        }
    }

    #[test]
    fn small_overlap_asymptote() {
        let (ri, rj) = (1.0, 0.7);
        for &delta in &[1e-4, 1e-6, 1e-8] {
            let d = ri + rj - delta;
            let a = chord(d, ri, rj);
            let asym = 2.0 * (2.0 * delta * ri * rj / (ri + rj)).sqrt();
            // relative correction is O(δ/R)
            assert!(((a - asym) / asym).abs() < 10.0 * delta, "δ={delta}: {a} vs {asym}");
        }
    }

    #[test]
    fn continuous_at_cap_and_monotone() {
        let (ri, rj): (f64, f64) = (1.0, 0.6);
        let dc = (ri * ri - rj * rj).sqrt();
        let below = chord(dc * (1.0 - 1e-9), ri, rj);
        let above = chord(dc * (1.0 + 1e-9), ri, rj);
        assert!((below - 2.0 * rj).abs() < 1e-12);
        assert!((above - 2.0 * rj).abs() < 1e-4, "{above}");
        let mut prev = 0.0;
        for k in (0..=1000).rev() {
            let d = (ri + rj) * k as f64 / 1000.0;
            let a = chord(d, ri, rj);
            assert!(a.is_finite() && a >= prev - 1e-15, "d={d}");
            prev = a;
        }
        assert_eq!(chord(0.0, 1.0, 1.0), 2.0);
    }

    #[test]
    fn equals_numerical_lens() {
        for &(ri, rj) in &[(1.0f64, 1.0f64), (1.0, 0.6), (0.5, 1.3)] {
            let dc = (ri * ri - rj * rj).abs().sqrt();
            for k in 1..40 {
                let d = dc + (ri + rj - dc) * k as f64 / 40.0;
                let a = chord(d, ri, rj);
                let b = lens_chord_by_bisection(d, ri, rj);
                assert!((a - b).abs() < 1e-10, "d={d} ri={ri} rj={rj}: {a} vs {b}");
                let c = chord_with_inverse(d * d, 1.0 / d, ri, rj);
                assert!((a - c).abs() <= 1e-15 * a, "{a} vs {c}");
            }
        }
    }
}
