//! Energy: Durian's harmonic pair repulsion (MODEL.md §2) and the stress it carries
//! (MECHANICS.md §6).
//!
//! ε_ij = 1 − d_ij/(R_i + R_j), F_ij = F0 ε_ij n_ij (on i, away from j),
//! U = Σ (F0/2)(R_i + R_j) ε_ij², so that F = −∂U/∂r.

use super::partition::Pair;
use super::space::PeriodicBox;

/// Dimensionless overlap ε = 1 − d/(R_i + R_j) (positive for overlapping pairs).
#[inline]
pub fn overlap(d: f64, ri: f64, rj: f64) -> f64 {
    1.0 - d / (ri + rj)
}

/// Pair energy (F0/2)(R_i + R_j) ε² of an overlapping pair.
#[inline]
pub fn pair_energy(f0: f64, d: f64, ri: f64, rj: f64) -> f64 {
    let e = overlap(d, ri, rj);
    0.5 * f0 * (ri + rj) * e * e
}

/// The 2×2 stiffness block ∂²U/∂r_i∂r_i of one overlapping pair at separation r_ij =
/// r_i − r_j: k n nᵀ − (f/r) t tᵀ with k = F0/(R_i + R_j), f = k (R_i + R_j − r) the
/// repulsive force and t ⊥ n (MECHANICS.md §2). The off-diagonal blocks are its negative.
#[inline]
pub fn pair_stiffness(f0: f64, rij: [f64; 2], sum_r: f64) -> [[f64; 2]; 2] {
    let r = (rij[0] * rij[0] + rij[1] * rij[1]).sqrt();
    let n = [rij[0] / r, rij[1] / r];
    let t = [-n[1], n[0]];
    let k = f0 / sum_r;
    let f_over_r = k * (sum_r - r) / r;
    let m = |a: usize, b: usize| k * (n[a] * n[b]) - f_over_r * (t[a] * t[b]);
    [[m(0, 0), m(0, 1)], [m(1, 0), m(1, 1)]]
}

/// Sums over contacts that come with a force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactSums {
    /// Total energy U.
    pub energy: f64,
    /// Σ f r over contacts (virial): pressure p = virial / (2 V).
    pub virial: f64,
    /// Σ f r n_x n_y: shear stress σ_xy = −this / V.
    pub shear: f64,
    /// Σ |f| over contacts.
    pub force_sum: f64,
    /// Number of overlapping pairs.
    pub contacts: usize,
}

impl ContactSums {
    /// Mean contact force magnitude (NaN without contacts): the scale of force residuals.
    pub fn mean_contact_force(&self) -> f64 {
        if self.contacts > 0 {
            self.force_sum / self.contacts as f64
        } else {
            f64::NAN
        }
    }
}

/// max_i |F_i|: the largest residual force.
pub fn max_force(force: &[[f64; 2]]) -> f64 {
    force
        .iter()
        .map(|f| (f[0] * f[0] + f[1] * f[1]).sqrt())
        .fold(0.0, f64::max)
}

/// Forces on every bubble from the listed pairs; `force` is overwritten.
/// With `SUMS` the energy and stress sums are accumulated as well.
#[inline]
pub fn forces<const SUMS: bool>(
    pos: &[[f64; 2]],
    radius: &[f64],
    bx: &PeriodicBox,
    pairs: &[Pair],
    f0: f64,
    force: &mut [[f64; 2]],
) -> ContactSums {
    force.iter_mut().for_each(|f| *f = [0.0, 0.0]);
    let mut s = ContactSums::default();
    for p in pairs {
        let (i, j) = (p.i as usize, p.j as usize);
        let dx = pos[i][0] - pos[j][0] + p.sx as f64 * bx.lx;
        let dy = pos[i][1] - pos[j][1] + p.sy as f64 * bx.ly;
        let sum_r = radius[i] + radius[j];
        let d2 = dx * dx + dy * dy;
        if d2 >= sum_r * sum_r {
            continue;
        }
        let d = d2.sqrt();
        let eps = 1.0 - d / sum_r;
        // F0 ε n with n = (dx, dy)/d
        let c = f0 * eps / d;
        let (fx, fy) = (c * dx, c * dy);
        force[i][0] += fx;
        force[i][1] += fy;
        force[j][0] -= fx;
        force[j][1] -= fy;
        if SUMS {
            let fmag = f0 * eps;
            s.energy += 0.5 * f0 * sum_r * eps * eps;
            s.virial += fmag * d;
            s.shear += fmag * dx * dy / d;
            s.force_sum += fmag;
            s.contacts += 1;
        }
    }
    s
}
