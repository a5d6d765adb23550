//! Collapse exponent β of relaxation-time curves: find β such that (t* Δφ^β, τ_r Δφ^β),
//! Δφ = φ − φ_c, fall on one curve in log–log. Quality measure in the spirit of
//! Bhattacharjee & Seno (J. Phys. A 34, 6375 (2001)): the mean squared difference in ln y
//! between every curve and every other curve interpolated (linearly in ln x) where their
//! ranges overlap. Uncertainty: the half-width of the interval where the measure stays
//! below twice its minimum (their collapse-width estimate).

/// One curve: Δφ and the points (t*, τ_r), t* increasing, all positive.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub dphi: f64,
    pub points: Vec<(f64, f64)>,
}

fn interp(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    if xs.len() < 2 || x < xs[0] || x > xs[xs.len() - 1] {
        return None;
    }
    let k = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
    let f = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
    Some(ys[k - 1] + f * (ys[k] - ys[k - 1]))
}

/// The collapse measure S(β) and the number of overlapping points it averages.
pub fn measure(curves: &[Curve], beta: f64) -> (f64, usize) {
    let logs: Vec<(Vec<f64>, Vec<f64>)> = curves
        .iter()
        .map(|c| {
            let s = beta * c.dphi.ln();
            (
                c.points.iter().map(|p| p.0.ln() + s).collect(),
                c.points.iter().map(|p| p.1.ln() + s).collect(),
            )
        })
        .collect();
    let (mut sum, mut count) = (0.0, 0usize);
    for (p, (xp, yp)) in logs.iter().enumerate() {
        for (q, (xq, yq)) in logs.iter().enumerate() {
            if p == q {
                continue;
            }
            for (x, y) in xp.iter().zip(yp) {
                if let Some(yi) = interp(xq, yq, *x) {
                    sum += (y - yi).powi(2);
                    count += 1;
                }
            }
        }
    }
    if count == 0 {
        (f64::INFINITY, 0)
    } else {
        (sum / count as f64, count)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Collapse {
    pub beta: f64,
    pub measure: f64,
    /// Half-width of {β : S(β) ≤ 2 S_min}.
    pub width: f64,
    pub overlaps: usize,
}

/// Minimise S(β) over [lo, hi] (grid, then golden section).
pub fn collapse(curves: &[Curve], lo: f64, hi: f64) -> Result<Collapse, String> {
    let usable: Vec<Curve> = curves
        .iter()
        .filter(|c| {
            c.dphi > 0.0 && c.points.len() >= 2 && c.points.iter().all(|p| p.0 > 0.0 && p.1 > 0.0 && p.1.is_finite())
        })
        .cloned()
        .collect();
    if usable.len() < 2 {
        return Err(format!(
            "{} usable curves (positive Δφ, ≥ 2 positive points); a collapse needs at least 2",
            usable.len()
        ));
    }
    let s = |b: f64| measure(&usable, b).0;
    let grid: Vec<f64> = (0..=200).map(|k| lo + (hi - lo) * k as f64 / 200.0).collect();
    let (k, _) = grid
        .iter()
        .enumerate()
        .map(|(k, &b)| (k, s(b)))
        .fold((0, f64::INFINITY), |a, (k, v)| if v < a.1 { (k, v) } else { a });
    let (mut a, mut b) = (grid[k.saturating_sub(1)], grid[(k + 1).min(200)]);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if s(c) < s(d) { b = d } else { a = c }
    }
    let beta = 0.5 * (a + b);
    let (smin, overlaps) = measure(&usable, beta);
    if !smin.is_finite() {
        return Err("the curves never overlap for any β in range".into());
    }
    // half-width where S ≤ 2 S_min, by bisection on each side
    let edge = |dir: f64| {
        let (mut inside, mut outside) = (0.0, (hi - lo).max(1e-6));
        if s(beta + dir * outside) <= 2.0 * smin {
            return outside;
        }
        for _ in 0..60 {
            let m = 0.5 * (inside + outside);
            if s(beta + dir * m) <= 2.0 * smin {
                inside = m
            } else {
                outside = m
            }
        }
        0.5 * (inside + outside)
    };
    Ok(Collapse {
        beta,
        measure: smin,
        width: 0.5 * (edge(1.0) + edge(-1.0)),
        overlaps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planted(beta: f64, noise: &mut impl FnMut() -> f64) -> Vec<Curve> {
        let phi_c = 0.873;
        [0.875, 0.878, 0.88, 0.885, 0.89]
            .iter()
            .map(|&phi: &f64| {
                let d: f64 = phi - phi_c;
                let points = (0..30)
                    .map(|k| {
                        let t = 10f64.powf(-1.0 + 4.0 * k as f64 / 29.0);
                        let u = t * d.powf(beta);
                        // scaling function F(u) = 1 + u^0.6
                        (t, d.powf(-beta) * (1.0 + u.powf(0.6)) * noise().exp())
                    })
                    .collect();
                Curve { dphi: d, points }
            })
            .collect()
    }

    #[test]
    fn recovers_a_planted_exponent() {
        let c = collapse(&planted(1.3, &mut || 0.0), 0.2, 3.0).unwrap();
        assert!((c.beta - 1.3).abs() < 1e-4, "{c:?}");
        assert!(c.measure < 1e-6);
    }

    #[test]
    fn noisy_curves_recover_it_within_the_width() {
        let mut state = 12345u64;
        let mut noise = || {
            // a small deterministic pseudo-noise (xorshift), ±2%
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            0.02 * ((state % 2001) as f64 / 1000.0 - 1.0)
        };
        let c = collapse(&planted(0.8, &mut noise), 0.2, 3.0).unwrap();
        assert!((c.beta - 0.8).abs() <= c.width, "{c:?}");
        assert!(c.width < 0.2, "{c:?}");
    }

    #[test]
    fn too_few_curves_is_an_error() {
        let one = vec![Curve {
            dphi: 0.01,
            points: vec![(1.0, 1.0), (2.0, 2.0)],
        }];
        assert!(collapse(&one, 0.1, 2.0).unwrap_err().contains("at least 2"));
    }
}
