//! Stiffness K and damping B in the coordinates q = (u_1x, u_1y, …, u_Nx, u_Ny, γ)
//! (docs/model.md, "Linear response"), kept as blocks: the sparse particle block, the dense strain border
//! and the corner, so that the border never enters a sparse factorisation.

use super::backbone::Backbone;

/// A symmetric matrix in q coordinates, by blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct Blocks {
    /// Dimension of the particle block, 2 N_backbone.
    pub n: usize,
    /// Particle block as (row, col, value) triplets; duplicates add up.
    pub pp: Vec<(usize, usize, f64)>,
    /// Border column K_pγ.
    pub pg: Vec<f64>,
    /// Corner K_γγ.
    pub gg: f64,
}

impl Blocks {
    fn new(n: usize) -> Self {
        Blocks {
            n,
            pp: vec![],
            pg: vec![0.0; n],
            gg: 0.0,
        }
    }

    /// Add one contact's 2×2 block M between bubbles i and j with strain lever y_ij.
    fn add_pair(&mut self, i: usize, j: usize, m: [[f64; 2]; 2], y_ij: f64) {
        for (a, row) in m.iter().enumerate() {
            for (b, &v) in row.iter().enumerate() {
                self.pp.push((2 * i + a, 2 * i + b, v));
                self.pp.push((2 * j + a, 2 * j + b, v));
                self.pp.push((2 * i + a, 2 * j + b, -v));
                self.pp.push((2 * j + a, 2 * i + b, -v));
            }
        }
        // c = y_ij M e_x; K_jγ += c, K_iγ −= c
        for (a, row) in m.iter().enumerate() {
            let c = y_ij * row[0];
            self.pg[2 * j + a] += c;
            self.pg[2 * i + a] -= c;
        }
        self.gg += y_ij * y_ij * m[0][0];
    }

    /// The full matrix, dense (small systems and tests).
    pub fn dense(&self) -> nalgebra::DMatrix<f64> {
        let mut m = nalgebra::DMatrix::zeros(self.n + 1, self.n + 1);
        for &(r, c, v) in &self.pp {
            m[(r, c)] += v;
        }
        for k in 0..self.n {
            m[(k, self.n)] = self.pg[k];
            m[(self.n, k)] = self.pg[k];
        }
        m[(self.n, self.n)] = self.gg;
        m
    }
}

fn outer(a: [f64; 2], b: [f64; 2]) -> [[f64; 2]; 2] {
    [[a[0] * b[0], a[0] * b[1]], [a[1] * b[0], a[1] * b[1]]]
}

/// Stiffness: per contact M = k n nᵀ − (f/r) t tᵀ, k = F0/(R_i+R_j), f = F0 ε
/// (`energy::Overlap::stiffness`).
pub fn stiffness(bb: &Backbone) -> Blocks {
    let mut k = Blocks::new(2 * bb.len());
    for c in &bb.contacts {
        let m = c.overlap().stiffness(bb.f0, c.rij[0], c.rij[1]);
        k.add_pair(c.i, c.j, m, c.rij[1]);
    }
    k
}

/// The damping model (docs/model.md, "Linear response").
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Damping {
    /// Contact damping with normal and tangential coefficients (b_n = b_t = b: b I).
    Contact { b_n: f64, b_t: f64 },
    /// Drag against the affine background flow, b · diag(I_2N, 0).
    MeanField { b: f64 },
}

impl Damping {
    pub fn contact(b: f64) -> Self {
        Damping::Contact { b_n: b, b_t: b }
    }
}

/// Damping matrix B.
pub fn damping(bb: &Backbone, model: Damping) -> Blocks {
    let mut out = Blocks::new(2 * bb.len());
    match model {
        Damping::Contact { b_n, b_t } => {
            for c in &bb.contacts {
                let r = (c.rij[0] * c.rij[0] + c.rij[1] * c.rij[1]).sqrt();
                let n = [c.rij[0] / r, c.rij[1] / r];
                let t = [-n[1], n[0]];
                let (nn, tt) = (outer(n, n), outer(t, t));
                let m = [
                    [b_n * nn[0][0] + b_t * tt[0][0], b_n * nn[0][1] + b_t * tt[0][1]],
                    [b_n * nn[1][0] + b_t * tt[1][0], b_n * nn[1][1] + b_t * tt[1][1]],
                ];
                out.add_pair(c.i, c.j, m, c.rij[1]);
            }
        }
        Damping::MeanField { b } => {
            for k in 0..out.n {
                out.pp.push((k, k, b));
            }
        }
    }
    out
}
