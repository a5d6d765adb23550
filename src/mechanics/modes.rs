//! Dense mode sums (docs/model.md, "Linear response") for small systems: one generalized eigenproblem, then
//! G*(ω) at any ω for the cost of a sum. The independent second method behind the sparse
//! solve.

use super::matrices::{Blocks, Damping};
use faer::c64;
use nalgebra::{DMatrix, SymmetricEigen};

/// Remove the first bubble's two dofs (rows and columns 0 and 1) of a full q matrix.
fn pinned(m: &DMatrix<f64>) -> DMatrix<f64> {
    m.clone().remove_rows(0, 2).remove_columns(0, 2)
}

/// Modes of a damping model, ready to evaluate G*(ω).
pub enum Modes {
    /// CD: K ψ = s B ψ with ψᵀ B ψ = I; 1/G* = V Σ (ψ_n^γ)² / (s_n + iω).
    Contact { s: Vec<f64>, psi_g2: Vec<f64>, volume: f64 },
    /// MF: H φ = λ φ; G* = G_aff − (1/V) Σ (φ·K_pγ)² / (λ + iω b).
    MeanField {
        lambda: Vec<f64>,
        proj2: Vec<f64>,
        g_aff: f64,
        b: f64,
        volume: f64,
    },
}

impl Modes {
    pub fn new(k: &Blocks, b: &Blocks, damping: Damping, volume: f64) -> Result<Modes, String> {
        match damping {
            Damping::Contact { .. } => {
                let (kd, bd) = (pinned(&k.dense()), pinned(&b.dense()));
                let chol = bd.cholesky().ok_or("B is not positive definite after pinning")?;
                let l = chol.l();
                let linv = l.clone().try_inverse().ok_or("singular Cholesky factor")?;
                let c = &linv * &kd * linv.transpose();
                let c = (&c + c.transpose()) * 0.5;
                let eig = SymmetricEigen::new(c);
                let psi = linv.transpose() * &eig.eigenvectors;
                let g = psi.nrows() - 1;
                let psi_g2 = (0..psi.ncols()).map(|n| psi[(g, n)] * psi[(g, n)]).collect();
                Ok(Modes::Contact {
                    s: eig.eigenvalues.iter().copied().collect(),
                    psi_g2,
                    volume,
                })
            }
            Damping::MeanField { b: bb } => {
                let kd = k.dense();
                let n = k.n;
                let h = kd.view((0, 0), (n, n)).into_owned();
                let eig = SymmetricEigen::new(h);
                let xi = nalgebra::DVector::from_column_slice(&k.pg);
                let proj2 = (0..n).map(|p| eig.eigenvectors.column(p).dot(&xi).powi(2)).collect();
                Ok(Modes::MeanField {
                    lambda: eig.eigenvalues.iter().copied().collect(),
                    proj2,
                    g_aff: k.gg / volume,
                    b: bb,
                    volume,
                })
            }
        }
    }

    pub fn modulus(&self, w: f64) -> c64 {
        match self {
            Modes::Contact { s, psi_g2, volume } => {
                let inv: c64 = s
                    .iter()
                    .zip(psi_g2)
                    .map(|(&s, &p)| c64::new(p, 0.0) / c64::new(s, w))
                    .sum();
                c64::new(1.0, 0.0) / (inv * *volume)
            }
            Modes::MeanField {
                lambda,
                proj2,
                g_aff,
                b,
                volume,
            } => {
                let scale = lambda.iter().fold(0.0f64, |a, l| a.max(l.abs()));
                let mut g = c64::new(*g_aff, 0.0);
                for (&l, &p) in lambda.iter().zip(proj2) {
                    // translations: λ = 0 and no projection on the strain border
                    if l.abs() <= 1e-12 * scale && w == 0.0 {
                        continue;
                    }
                    g -= c64::new(p / volume, 0.0) / c64::new(l, w * b);
                }
                g
            }
        }
    }
}
