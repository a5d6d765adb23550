//! The equations of motion of the coarsening foam: overdamped mechanics (MODEL.md §2) and
//! gas exchange (§3) evaluated in one pass over the listed pairs.

use super::chord::chord_with_inverse;
use super::energy::ContactSums;
use super::gas::{ContinuousPhase, film_flux, free_perimeter_in_place};
use super::params::{MeanField, ModelParams};
use super::partition::Pair;
use super::space::PeriodicBox;

/// Constants of the equations of motion, derived once from the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics {
    /// Force scale F0 = R̄ (with μ0 = 1 the velocity is F0 Σ ε n).
    pub f0: f64,
    pub films: bool,
    pub mobile: bool,
    pub continuous: ContinuousPhase,
}

impl Dynamics {
    pub fn from_params(p: &ModelParams) -> Self {
        Dynamics {
            f0: p.mean_radius,
            films: p.films,
            mobile: !p.frozen_positions,
            continuous: ContinuousPhase {
                form: p.mean_field,
                k: p.k_gas(),
                kappa: p.kappa,
                mean_radius: p.mean_radius,
            },
        }
    }

    /// Velocities dr/dt and volume rates dV/dt at this configuration.
    #[allow(clippy::too_many_arguments)]
    pub fn rates(
        &self,
        pos: &[[f64; 2]],
        radius: &[f64],
        bx: &PeriodicBox,
        pairs: &[Pair],
        vel: &mut [[f64; 2]],
        dvol: &mut [f64],
        scratch: &mut RatesScratch,
    ) {
        let n = radius.len();
        vel.iter_mut().for_each(|v| *v = [0.0, 0.0]);
        dvol.iter_mut().for_each(|v| *v = 0.0);
        let need_cover = self.continuous.form == MeanField::FreePerimeter && self.continuous.kappa > 0.0;
        scratch.covered.clear();
        scratch.covered.resize(n, 0.0);
        scratch.inv_r.clear();
        scratch.inv_r.extend(radius.iter().map(|r| 1.0 / r));
        let (covered, inv_r) = (&mut scratch.covered, &scratch.inv_r);
        let (f0, k) = (self.f0, self.continuous.k);
        if self.mobile || self.films || need_cover {
            for p in pairs {
                let (i, j) = (p.i as usize, p.j as usize);
                let dx = pos[i][0] - pos[j][0] + p.sx as f64 * bx.lx;
                let dy = pos[i][1] - pos[j][1] + p.sy as f64 * bx.ly;
                let (ri, rj) = (radius[i], radius[j]);
                let sum_r = ri + rj;
                let d2 = dx * dx + dy * dy;
                if d2 >= sum_r * sum_r {
                    continue;
                }
                let d = d2.sqrt();
                let inv_d = 1.0 / d;
                if self.mobile {
                    let c = f0 * (1.0 - d / sum_r) * inv_d;
                    vel[i][0] += c * dx;
                    vel[i][1] += c * dy;
                    vel[j][0] -= c * dx;
                    vel[j][1] -= c * dy;
                }
                if self.films || need_cover {
                    let a = chord_with_inverse(d2, inv_d, ri, rj);
                    if self.films {
                        // thin-film term, once per pair (antisymmetric)
                        let q = film_flux(k, a, inv_r[i], inv_r[j]);
                        dvol[i] += q;
                        dvol[j] -= q;
                    }
                    if need_cover {
                        covered[i] += a;
                        covered[j] += a;
                    }
                }
            }
        }
        if need_cover {
            free_perimeter_in_place(radius, covered);
        }
        let phi = super::foam::Foam::phi_of(radius, bx);
        self.continuous.add(radius, inv_r, phi, covered, dvol);
    }
}

/// Per-bubble scratch of `Dynamics::rates` (reused; no allocation once sized).
#[derive(Clone, Debug, Default)]
pub struct RatesScratch {
    covered: Vec<f64>,
    inv_r: Vec<f64>,
}

impl super::foam::Foam {
    /// φ from radii (the volumes are π R²).
    pub fn phi_of(radius: &[f64], bx: &PeriodicBox) -> f64 {
        radius.iter().map(|&r| super::foam::volume_of(r)).sum::<f64>() / bx.area()
    }
}

/// Mechanical sums (energy, pressure, stress) and the largest residual force at a configuration.
pub fn mechanical_state(
    f0: f64,
    pos: &[[f64; 2]],
    radius: &[f64],
    bx: &PeriodicBox,
    pairs: &[Pair],
    force: &mut [[f64; 2]],
) -> (ContactSums, f64) {
    let s = super::energy::forces::<true>(pos, radius, bx, pairs, f0, force);
    let fmax = force
        .iter()
        .map(|f| (f[0] * f[0] + f[1] * f[1]).sqrt())
        .fold(0.0, f64::max);
    (s, fmax)
}
