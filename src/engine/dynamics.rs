//! The equations of motion of the coarsening foam: overdamped mechanics (docs/model.md, "Repulsion") and
//! gas exchange (docs/model.md, "Gas exchange") evaluated in one pass over the listed pairs (the pass itself, on one
//! thread or several: `gather::rates`; the thin-film term: `gas::film_flux`).

use super::gas::{ContinuousPhase, free_perimeter};
use super::gather::{self, RateTerms};
use super::params::{MeanField, ModelParams};
use super::partition::NeighbourList;
use super::simd::Exec;
use super::space::PeriodicBox;

/// Constants of the equations of motion, derived once from the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics {
    /// Force scale F0 = R̄ (with μ0 = 1 the velocity is F0 Σ ε n).
    pub f0: f64,
    pub films: bool,
    pub mobile: bool,
    pub continuous: ContinuousPhase,
    /// How the pair sums run (instruction set, threads); never what they give.
    pub exec: Exec,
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
            exec: Exec::with_threads(p.threads),
        }
    }

    /// Velocities dr/dt and volume rates dV/dt at this configuration.
    #[allow(clippy::too_many_arguments)]
    pub fn rates(
        &self,
        pos: &[[f64; 2]],
        radius: &[f64],
        bx: &PeriodicBox,
        list: &NeighbourList,
        vel: &mut [[f64; 2]],
        dvol: &mut [f64],
        scratch: &mut RatesScratch,
    ) {
        let need_cover = self.continuous.form == MeanField::FreePerimeter && self.continuous.kappa > 0.0;
        // Pack what the pair loop reads, (x, y, R, 1/R), and what it writes,
        // (v_x, v_y, dV/dt, Σ_j A_ij), one cache line per bubble.
        let n = radius.len();
        let pos = &pos[..n];
        scratch.inv_r.resize(n, 0.0);
        scratch.state.resize(n, [0.0; 4]);
        self.exec.each2(&mut scratch.inv_r, &mut scratch.state, |k, ir, st| {
            *ir = 1.0 / radius[k];
            *st = [pos[k][0], pos[k][1], radius[k], *ir];
            true
        });
        scratch.acc.resize(n, [0.0; 4]);
        let terms = RateTerms {
            f0: self.f0,
            k: self.continuous.k,
            mobile: self.mobile,
            films: self.films,
            cover: need_cover,
        };
        let acc = &mut scratch.acc[..];
        let (g, pairs) = (list.gathered(), &list.pairs[..]);
        gather::rates(g, self.exec, &scratch.state, bx, pairs, terms, acc);
        let free = &mut scratch.free_perimeter;
        free.clear();
        let acc = &scratch.acc[..n];
        if need_cover {
            // F_i = max(0, 2π R_i − Σ_j A_ij)
            free.resize(n, 0.0);
            self.exec.each(free, |k, f| {
                *f = free_perimeter(radius[k], acc[k][3]);
                true
            });
        }
        self.exec.each2(&mut vel[..n], &mut dvol[..n], |k, v, dv| {
            *v = [acc[k][0], acc[k][1]];
            *dv = acc[k][2];
            true
        });
        self.continuous.add(self.exec, radius, bx, &scratch.inv_r, free, dvol);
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
