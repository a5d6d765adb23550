//! Ordinary least squares of a straight line, with standard errors and t-based intervals.

use nalgebra::{DMatrix, DVector};
use statrs::distribution::{ContinuousCDF, StudentsT};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineFit {
    pub slope: f64,
    pub intercept: f64,
    pub se_slope: f64,
    pub se_intercept: f64,
    /// Coefficient of determination.
    pub r2: f64,
    pub points: usize,
    /// Residual sum of squares.
    pub ssr: f64,
}

/// Two-sided 95% quantile of Student's t with `dof` degrees of freedom.
pub fn t95(dof: usize) -> f64 {
    if dof == 0 {
        return f64::INFINITY;
    }
    StudentsT::new(0.0, 1.0, dof as f64)
        .expect("dof > 0")
        .inverse_cdf(0.975)
}

/// Fit y = intercept + slope · x; needs ≥ 3 points with distinct x.
pub fn line(x: &[f64], y: &[f64]) -> Result<LineFit, String> {
    let n = x.len();
    if n != y.len() {
        return Err("x and y differ in length".into());
    }
    if n < 3 {
        return Err(format!("{n} points, a line fit with an error needs at least 3"));
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return Err("non-finite values".into());
    }
    let a = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { x[i] });
    let b = DVector::from_column_slice(y);
    let svd = a.clone().svd(true, true);
    if svd.singular_values.min() <= 1e-12 * svd.singular_values.max() {
        return Err("all x values are equal".into());
    }
    let beta = svd.solve(&b, 0.0).map_err(|e| e.to_string())?;
    let resid = &b - &a * &beta;
    let ssr = resid.norm_squared();
    let mean_y = y.iter().sum::<f64>() / n as f64;
    let sst: f64 = y.iter().map(|v| (v - mean_y).powi(2)).sum();
    let s2 = ssr / (n - 2) as f64;
    // covariance σ² (AᵀA)⁻¹ = σ² V Σ⁻² Vᵀ
    let v = svd.v_t.as_ref().expect("computed").transpose();
    let inv_s2 = svd.singular_values.map(|s| 1.0 / (s * s));
    let cov = &v * DMatrix::from_diagonal(&inv_s2) * v.transpose() * s2;
    Ok(LineFit {
        slope: beta[1],
        intercept: beta[0],
        se_slope: cov[(1, 1)].sqrt(),
        se_intercept: cov[(0, 0)].sqrt(),
        r2: if sst > 0.0 { 1.0 - ssr / sst } else { 1.0 },
        points: n,
        ssr,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_and_textbook_errors() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [2.1, 3.9, 6.2, 7.8, 10.1];
        let f = line(&x, &y).unwrap();
        // closed form: slope = Sxy/Sxx, se = sqrt(s²/Sxx)
        let (xm, ym) = (3.0, 6.02);
        let sxx: f64 = x.iter().map(|v| (v - xm) * (v - xm)).sum();
        let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - xm) * (b - ym)).sum();
        let slope = sxy / sxx;
        let s2 = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (b - (ym + slope * (a - xm))).powi(2))
            .sum::<f64>()
            / 3.0;
        assert!((f.slope - slope).abs() < 1e-12);
        assert!((f.se_slope - (s2 / sxx).sqrt()).abs() < 1e-12);
        assert!((t95(3) - 3.182446305284263).abs() < 1e-9);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        assert!(line(&[1.0, 2.0], &[1.0, 2.0]).is_err());
        assert!(line(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_err());
        assert!(line(&[1.0, 2.0, f64::NAN], &[1.0, 2.0, 3.0]).is_err());
    }
}
