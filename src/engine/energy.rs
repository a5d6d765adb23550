//! Energy: Durian's harmonic pair repulsion (docs/model.md, "Repulsion") and the stress it carries
//! (docs/model.md, "Linear response").
//!
//! ε_ij = 1 − d_ij/(R_i + R_j), F_ij = F0 ε_ij n_ij (on i, away from j),
//! U = Σ (F0/2)(R_i + R_j) ε_ij², so that F = −∂U/∂r.

use super::partition::Pair;
use super::space::PeriodicBox;

/// One pair, r_ij = r_i − r_j = (dx, dy): the pair kernel of Durian's repulsion.
/// Forces (preparation, minimisation, dynamics), energy, stress and the stiffness of linear
/// response all read it, so the model's pair law is written once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overlap {
    /// |r_ij|².
    pub d2: f64,
    /// |r_ij|.
    pub d: f64,
    /// 1/|r_ij|.
    pub inv_d: f64,
    /// R_i + R_j.
    pub sum_r: f64,
    /// ε_ij = 1 − d/(R_i + R_j) > 0.
    pub eps: f64,
}

impl Overlap {
    /// The pair at separation (dx, dy) if it overlaps (d < R_i + R_j), else `None`.
    #[inline(always)]
    pub fn of(dx: f64, dy: f64, sum_r: f64) -> Option<Overlap> {
        let d2 = dx * dx + dy * dy;
        if d2 >= sum_r * sum_r {
            return None;
        }
        Some(Overlap::from_d2(d2, sum_r))
    }

    /// The pair at separation (dx, dy) whether it overlaps or not (ε ≤ 0 if not).
    #[inline]
    pub fn at(dx: f64, dy: f64, sum_r: f64) -> Overlap {
        Overlap::from_d2(dx * dx + dy * dy, sum_r)
    }

    #[inline(always)]
    fn from_d2(d2: f64, sum_r: f64) -> Overlap {
        let d = d2.sqrt();
        Overlap {
            d2,
            d,
            inv_d: 1.0 / d,
            sum_r,
            eps: 1.0 - d / sum_r,
        }
    }

    /// |F_ij| = F0 ε_ij.
    #[inline(always)]
    pub fn force(&self, f0: f64) -> f64 {
        f0 * self.eps
    }

    /// F0 ε_ij / d: the force on i is this times (dx, dy), on j minus that.
    #[inline(always)]
    pub fn force_over_d(&self, f0: f64) -> f64 {
        f0 * self.eps * self.inv_d
    }

    /// U_ij = (F0/2)(R_i + R_j) ε_ij², so that F = −∂U/∂r.
    #[inline(always)]
    pub fn energy(&self, f0: f64) -> f64 {
        0.5 * f0 * self.sum_r * self.eps * self.eps
    }

    /// The 2×2 stiffness block ∂²U/∂r_i∂r_i at r_ij = (dx, dy): k n nᵀ − (f/d) t tᵀ with
    /// k = F0/(R_i + R_j), f = F0 ε the repulsive force and t ⊥ n (docs/model.md, "Linear response"). The
    /// off-diagonal blocks are its negative.
    #[inline]
    pub fn stiffness(&self, f0: f64, dx: f64, dy: f64) -> [[f64; 2]; 2] {
        let n = [dx * self.inv_d, dy * self.inv_d];
        let t = [-n[1], n[0]];
        let k = f0 / self.sum_r;
        let f_over_d = self.force_over_d(f0);
        let m = |a: usize, b: usize| k * (n[a] * n[b]) - f_over_d * (t[a] * t[b]);
        [[m(0, 0), m(0, 1)], [m(1, 0), m(1, 1)]]
    }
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
        let Some(ct) = Overlap::of(dx, dy, radius[i] + radius[j]) else {
            continue;
        };
        let c = ct.force_over_d(f0);
        let (fx, fy) = (c * dx, c * dy);
        force[i][0] += fx;
        force[i][1] += fy;
        force[j][0] -= fx;
        force[j][1] -= fy;
        if SUMS {
            let fmag = ct.force(f0);
            s.energy += ct.energy(f0);
            s.virial += fmag * ct.d;
            s.shear += fmag * dx * dy * ct.inv_d;
            s.force_sum += fmag;
            s.contacts += 1;
        }
    }
    s
}

/// The largest eigenvalue of the Hessian ∂²U/∂r∂r of the listed pairs, by power iteration
/// with matrix-free products (one pass over pairs each), from a fixed start vector. With
/// μ0 = 1 the linearised overdamped dynamics is dr/dt = −H r, so an explicit method whose
/// real stability interval is [−s, 0] is stable for steps dt ≤ s / λ_max (Heun: s = 2).
/// Also returns the iterations used (at most `max_iter`; stops when the Rayleigh quotient
/// changes by less than `rel_tol`, relative).
pub fn largest_curvature(
    pos: &[[f64; 2]],
    radius: &[f64],
    bx: &PeriodicBox,
    pairs: &[Pair],
    f0: f64,
    max_iter: usize,
    rel_tol: f64,
) -> (f64, usize) {
    let n = pos.len();
    // a deterministic start with components along every mode
    let mut v: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let a = (k as f64 * 0.618_033_988_749_895).fract() * std::f64::consts::TAU;
            [a.cos(), (1.7 * a).sin()]
        })
        .collect();
    let norm = |v: &[[f64; 2]]| v.iter().map(|x| x[0] * x[0] + x[1] * x[1]).sum::<f64>().sqrt();
    let mut hv = vec![[0.0; 2]; n];
    let (mut lambda, mut it) = (0.0, 0);
    while it < max_iter {
        it += 1;
        let s = norm(&v);
        v.iter_mut().for_each(|x| *x = [x[0] / s, x[1] / s]);
        hv.iter_mut().for_each(|x| *x = [0.0, 0.0]);
        for p in pairs {
            let (i, j) = (p.i as usize, p.j as usize);
            let [dx, dy] = p.separation(pos, bx);
            let Some(o) = Overlap::of(dx, dy, radius[i] + radius[j]) else {
                continue;
            };
            let m = o.stiffness(f0, dx, dy);
            let d = [v[i][0] - v[j][0], v[i][1] - v[j][1]];
            let f = [m[0][0] * d[0] + m[0][1] * d[1], m[1][0] * d[0] + m[1][1] * d[1]];
            hv[i] = [hv[i][0] + f[0], hv[i][1] + f[1]];
            hv[j] = [hv[j][0] - f[0], hv[j][1] - f[1]];
        }
        let rq: f64 = v.iter().zip(&hv).map(|(a, b)| a[0] * b[0] + a[1] * b[1]).sum();
        std::mem::swap(&mut v, &mut hv);
        let converged = (rq - lambda).abs() <= rel_tol * rq.abs();
        lambda = rq;
        if converged {
            break;
        }
    }
    (lambda, it)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two overlapping bubbles: the stiffest mode is their relative motion along the line of
    /// centres, with curvature 2 F0/(R_i + R_j); the transverse mode has −2 f/d < 0.
    #[test]
    fn largest_curvature_of_a_pair_is_twice_its_stiffness() {
        let bx = PeriodicBox::square(10.0);
        let (ri, rj) = (1.0, 0.7);
        let pos = [[2.0, 2.0], [2.0 + 1.5, 2.3]];
        let pairs = [Pair {
            i: 0,
            j: 1,
            sx: 0.0,
            sy: 0.0,
        }];
        let f0 = 0.37;
        let (l, it) = largest_curvature(&pos, &[ri, rj], &bx, &pairs, f0, 10_000, 1e-9);
        let expect = 2.0 * f0 / (ri + rj);
        assert!(
            (l - expect).abs() < 1e-5 * expect,
            "{l} vs {expect} after {it} iterations"
        );
    }
}
