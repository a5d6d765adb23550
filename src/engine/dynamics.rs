//! The equations of motion of the coarsening foam: overdamped mechanics (MODEL.md §2) and
//! gas exchange (§3) evaluated in one pass over the listed pairs.

use super::chord::chord_with_inverse;
use super::energy::Overlap;
use super::gas::{ContinuousPhase, film_flux, free_perimeter};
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
        let need_cover = self.continuous.form == MeanField::FreePerimeter && self.continuous.kappa > 0.0;
        // Pack what the pair loop reads, (x, y, R, 1/R), and what it writes,
        // (v_x, v_y, dV/dt, Σ_j A_ij), one cache line per bubble.
        scratch.inv_r.clear();
        scratch.inv_r.extend(radius.iter().map(|r| 1.0 / r));
        scratch.state.clear();
        scratch.state.extend(
            pos.iter()
                .zip(radius)
                .zip(&scratch.inv_r)
                .map(|((p, &r), &ir)| [p[0], p[1], r, ir]),
        );
        scratch.acc.clear();
        scratch.acc.resize(radius.len(), [0.0; 4]);
        let (st, acc) = (&scratch.state[..], &mut scratch.acc[..]);
        match (self.mobile, self.films, need_cover) {
            (false, false, false) => {}
            (true, false, false) => self.pair_loop::<true, false, false>(st, bx, pairs, acc),
            (false, true, false) => self.pair_loop::<false, true, false>(st, bx, pairs, acc),
            (true, true, false) => self.pair_loop::<true, true, false>(st, bx, pairs, acc),
            (false, false, true) => self.pair_loop::<false, false, true>(st, bx, pairs, acc),
            (true, false, true) => self.pair_loop::<true, false, true>(st, bx, pairs, acc),
            (false, true, true) => self.pair_loop::<false, true, true>(st, bx, pairs, acc),
            (true, true, true) => self.pair_loop::<true, true, true>(st, bx, pairs, acc),
        }
        let free = &mut scratch.free_perimeter;
        free.clear();
        if need_cover {
            // F_i = max(0, 2π R_i − Σ_j A_ij)
            free.extend(acc.iter().zip(radius).map(|(a, &r)| free_perimeter(r, a[3])));
        }
        for ((v, dv), a) in vel.iter_mut().zip(dvol.iter_mut()).zip(acc.iter()) {
            *v = [a[0], a[1]];
            *dv = a[2];
        }
        let phi = super::foam::Foam::phi_of(radius, bx);
        self.continuous.add(radius, &scratch.inv_r, phi, free, dvol);
    }

    /// The pair loop, specialised on what it computes: the mechanics (`M`), the thin-film
    /// term (`F`) and the covered perimeter (`C`).
    #[inline]
    fn pair_loop<const M: bool, const F: bool, const C: bool>(
        &self,
        st: &[[f64; 4]],
        bx: &PeriodicBox,
        pairs: &[Pair],
        acc: &mut [[f64; 4]],
    ) {
        let (f0, k) = (self.f0, self.continuous.k);
        for p in pairs {
            let (i, j) = (p.i as usize, p.j as usize);
            let (a, b) = (st[i], st[j]);
            let dx = a[0] - b[0] + p.sx as f64 * bx.lx;
            let dy = a[1] - b[1] + p.sy as f64 * bx.ly;
            let (ri, rj) = (a[2], b[2]);
            let Some(ct) = Overlap::of(dx, dy, ri + rj) else {
                continue;
            };
            let (mut fx, mut fy, mut q, mut chord) = (0.0, 0.0, 0.0, 0.0);
            if M {
                // F0 ε n (MODEL.md §2)
                let c = ct.force_over_d(f0);
                fx = c * dx;
                fy = c * dy;
            }
            if F || C {
                chord = chord_with_inverse(ct.d2, ct.inv_d, ri, rj);
                if F {
                    // thin-film term, once per pair (antisymmetric)
                    q = film_flux(k, chord, a[3], b[3]);
                }
            }
            let ai = &mut acc[i];
            ai[0] += fx;
            ai[1] += fy;
            ai[2] += q;
            ai[3] += chord;
            let aj = &mut acc[j];
            aj[0] -= fx;
            aj[1] -= fy;
            aj[2] -= q;
            aj[3] += chord;
        }
    }
}

/// Per-bubble scratch of `Dynamics::rates` (reused; no allocation once sized).
#[derive(Clone, Debug, Default)]
pub struct RatesScratch {
    state: Vec<[f64; 4]>,
    acc: Vec<[f64; 4]>,
    inv_r: Vec<f64>,
    free_perimeter: Vec<f64>,
}
