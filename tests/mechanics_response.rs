//! Linear response of a frozen packing (docs/model.md, "Linear response") against independent references:
//! finite differences, a finite-strain measurement, the dense mode sums, a pseudo-inverse,
//! and the affine triangular crystal.

use faer::c64;
use wetfoam::engine::params::{ModelParams, Relax};
use wetfoam::engine::prepare::prepare;
use wetfoam::mechanics::backbone::Backbone;
use wetfoam::mechanics::matrices::{Blocks, Damping, damping, stiffness};
use wetfoam::mechanics::modes::Modes;
use wetfoam::mechanics::modulus::{affine_modulus, complex_modulus, contact_high_frequency, log_grid, static_modulus};

const R: f64 = 0.006;

fn packing(n: usize, phi: f64, seed: u64) -> Backbone {
    let p = ModelParams {
        n,
        phi,
        seed,
        relax: Relax::Fire,
        compress_time: 20.0,
        ..ModelParams::default()
    };
    let (foam, _) = prepare(&p).unwrap();
    Backbone::of(&foam, R, 0.3 * R, 1e-9, 1e-12).unwrap().0
}

/// ∂U/∂q at displacement q = (u, γ) for the backbone contacts (docs/model.md, "Linear response").
fn gradient(bb: &Backbone, q: &[f64]) -> Vec<f64> {
    let n = 2 * bb.len();
    let mut g = vec![0.0; n + 1];
    let gam = q[n];
    for c in &bb.contacts {
        let rx = c.rij[0] + q[2 * c.j] - q[2 * c.i] + gam * c.rij[1];
        let ry = c.rij[1] + q[2 * c.j + 1] - q[2 * c.i + 1];
        let r = (rx * rx + ry * ry).sqrt();
        let f = bb.f0 / c.sum_r * (c.sum_r - r);
        if f <= 0.0 {
            continue;
        }
        let (nx, ny) = (rx / r, ry / r);
        // ∂U/∂r_ij = −f n
        g[2 * c.j] -= f * nx;
        g[2 * c.j + 1] -= f * ny;
        g[2 * c.i] += f * nx;
        g[2 * c.i + 1] += f * ny;
        g[n] -= f * nx * c.rij[1];
    }
    g
}

#[test]
fn stiffness_is_the_finite_difference_hessian_and_rows_sum_to_zero() {
    let bb = packing(60, 0.9, 1);
    let k = stiffness(&bb).dense();
    let dim = k.nrows();
    let h = 1e-9 * R;
    let scale = k.abs().max();
    let mut worst = 0.0f64;
    for col in 0..dim {
        let mut qp = vec![0.0; dim];
        let mut qm = vec![0.0; dim];
        qp[col] = h;
        qm[col] = -h;
        let (gp, gm) = (gradient(&bb, &qp), gradient(&bb, &qm));
        for row in 0..dim {
            worst = worst.max(((gp[row] - gm[row]) / (2.0 * h) - k[(row, col)]).abs());
        }
    }
    assert!(worst < 1e-6 * scale, "max |K − FD| = {worst:e} (scale {scale:e})");
    for m in [k, damping(&bb, Damping::contact(1.0)).dense()] {
        let n = dim - 1;
        for col in 0..=n {
            let sx: f64 = (0..n).step_by(2).map(|r| m[(r, col)]).sum();
            let sy: f64 = (1..n).step_by(2).map(|r| m[(r, col)]).sum();
            assert!(
                sx.abs() < 1e-12 * m.abs().max() && sy.abs() < 1e-12 * m.abs().max(),
                "column {col}: {sx:e} {sy:e}"
            );
        }
    }
}

/// Minimise U(u; γ) over u at fixed γ (FIRE on the analytic gradient) and return σ_xy.
fn sheared_stress(bb: &Backbone, gam: f64) -> f64 {
    let n = 2 * bb.len();
    let mut q = vec![0.0; n + 1];
    q[n] = gam;
    let mut v = vec![0.0; n];
    let (mut dt, mut alpha, mut npos) = (0.05f64, 0.1f64, 0usize);
    for _ in 0..200_000 {
        let g = gradient(bb, &q);
        let fmax = g[..n].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        if fmax < 1e-17 {
            break;
        }
        let p: f64 = (0..n).map(|k| -g[k] * v[k]).sum();
        if p > 0.0 {
            npos += 1;
            if npos > 5 {
                dt = (dt * 1.1).min(0.5);
                alpha *= 0.99;
            }
        } else {
            npos = 0;
            dt *= 0.5;
            alpha = 0.1;
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        let vn = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let fnorm = g[..n].iter().map(|x| x * x).sum::<f64>().sqrt();
        for k in 0..n {
            v[k] += -dt * g[k];
            v[k] = (1.0 - alpha) * v[k] + alpha * vn * (-g[k]) / fnorm;
            q[k] += dt * v[k];
        }
    }
    gradient(bb, &q)[n] / bb.volume
}

#[test]
fn low_frequency_limit_is_the_static_modulus_measured_by_finite_strain() {
    let bb = packing(60, 0.9, 2);
    let k = stiffness(&bb);
    let g_static = static_modulus(&k, bb.volume).unwrap();
    // independent: shear by ±Δγ, minimise, Δσ_xy/Δγ
    let dg = 1e-7;
    let g_fs = (sheared_stress(&bb, dg) - sheared_stress(&bb, -dg)) / (2.0 * dg);
    assert!(
        ((g_fs - g_static) / g_static).abs() < 1e-6,
        "finite strain {g_fs:e} vs Maloney–Lemaître {g_static:e}"
    );
    for d in [Damping::contact(1.0), Damping::MeanField { b: 1.0 }] {
        let b = damping(&bb, d);
        let g = complex_modulus(&k, &b, d, bb.volume, &[1e-9]).unwrap()[0];
        assert!(
            ((g.re - g_static) / g_static).abs() < 1e-6,
            "{d:?}: G'(0) = {:e} vs {g_static:e}",
            g.re
        );
        assert!(g.im > 0.0 && g.im < 1e-6 * g_static, "{d:?}: G''(ω→0) = {:e}", g.im);
    }
}

#[test]
fn high_frequency_limits() {
    let bb = packing(60, 0.9, 3);
    let k = stiffness(&bb);
    let w = 1e9;
    let mf = Damping::MeanField { b: 1.0 };
    let g = complex_modulus(&k, &damping(&bb, mf), mf, bb.volume, &[w]).unwrap()[0];
    let g_aff = affine_modulus(&k, bb.volume);
    assert!(
        ((g.re - g_aff) / g_aff).abs() < 1e-6 && g.im.abs() < 1e-6 * g_aff,
        "MF: G*(∞) = {g:?}, G_aff = {g_aff:e}"
    );
    let cd = Damping::contact(1.0);
    let b = damping(&bb, cd);
    let (g_inf, eta_inf) = contact_high_frequency(&k, &b, bb.volume).unwrap();
    let g = complex_modulus(&k, &b, cd, bb.volume, &[w]).unwrap()[0];
    assert!(
        ((g.re - g_inf) / g_inf).abs() < 1e-5,
        "CD: G'(∞) = {:e} vs ψ_BᵀKψ_B/V = {g_inf:e}",
        g.re
    );
    assert!(
        ((g.im / w - eta_inf) / eta_inf).abs() < 1e-6,
        "CD: G''/ω = {:e} vs η_∞ = {eta_inf:e}",
        g.im / w
    );
    // the dissipation-minimising field is not affine in a disordered packing
    assert!((g_inf - g_aff).abs() > 1e-3 * g_aff);
}

fn close(a: c64, b: c64, tol: f64) -> bool {
    (a - b).norm() <= tol * b.norm()
}

#[test]
fn mode_sums_agree_with_the_sparse_solve() {
    let bb = packing(50, 0.88, 4);
    let k = stiffness(&bb);
    let omegas = log_grid(1e-6, 1e3, 40);
    for d in [Damping::contact(1.0), Damping::MeanField { b: 1.0 }] {
        let b = damping(&bb, d);
        let direct = complex_modulus(&k, &b, d, bb.volume, &omegas).unwrap();
        let modes = Modes::new(&k, &b, d, bb.volume).unwrap();
        for (w, g) in omegas.iter().zip(&direct) {
            let m = modes.modulus(*w);
            assert!(close(m, *g, 1e-7), "{d:?} ω = {w:e}: modes {m:?} vs direct {g:?}");
        }
    }
}

fn full_dense_z(k: &Blocks, b: &Blocks, w: f64) -> nalgebra::DMatrix<nalgebra::Complex<f64>> {
    let (kd, bd) = (k.dense(), b.dense());
    nalgebra::DMatrix::from_fn(kd.nrows(), kd.ncols(), |r, c| {
        nalgebra::Complex::new(kd[(r, c)], w * bd[(r, c)])
    })
}

#[test]
fn pinning_equals_the_pseudo_inverse_under_contact_damping() {
    let bb = packing(40, 0.9, 5);
    let k = stiffness(&bb);
    let d = Damping::contact(1.0);
    let b = damping(&bb, d);
    for w in [1e-3, 1.0, 1e2] {
        let pinned = complex_modulus(&k, &b, d, bb.volume, &[w]).unwrap()[0];
        let z = full_dense_z(&k, &b, w);
        let g = z.nrows() - 1;
        let eps = 1e-10 * z.norm();
        let pinv = z.pseudo_inverse(eps).unwrap();
        let via = c64::new(1.0, 0.0) / (c64::new(pinv[(g, g)].re, pinv[(g, g)].im) * bb.volume);
        assert!(
            close(via, pinned, 1e-7),
            "ω = {w}: pseudo-inverse {via:?} vs pinned {pinned:?}"
        );
    }
}

#[test]
fn triangular_crystal_deforms_affinely() {
    let (nx, ny) = (8usize, 8usize);
    let foam = wetfoam::engine::prepare::triangular_lattice(nx, ny, 2.0 * R * 0.98, R);
    let (bb, _) = Backbone::of(&foam, R, 0.3 * R, 1e-9, 1e-12).unwrap();
    assert_eq!(bb.len(), nx * ny);
    assert!((bb.z() - 6.0).abs() < 1e-12);
    let k = stiffness(&bb);
    let d = Damping::contact(1.0);
    let b = damping(&bb, d);
    let omegas = log_grid(1e-4, 1e4, 17);
    let g = complex_modulus(&k, &b, d, bb.volume, &omegas).unwrap();
    let (g_aff, eta) = (affine_modulus(&k, bb.volume), b.gg / bb.volume);
    for (w, x) in omegas.iter().zip(&g) {
        assert!(
            ((x.re - g_aff) / g_aff).abs() < 1e-10,
            "ω = {w}: G' = {:e} vs {g_aff:e}",
            x.re
        );
        assert!(
            ((x.im - eta * w) / (eta * w)).abs() < 1e-10,
            "ω = {w}: G'' = {:e} vs η ω = {:e}",
            x.im,
            eta * w
        );
    }
}

/// The smallest eigenvalue of the pinned particle block of K, from the dense matrix.
fn smallest_eigenvalue(k: &Blocks) -> f64 {
    let full = k.dense();
    let n = k.n;
    let keep: Vec<usize> = (2..n).collect();
    let m = nalgebra::DMatrix::from_fn(keep.len(), keep.len(), |a, b| full[(keep[a], keep[b])]);
    m.symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

/// The stability flag (a sparse Cholesky) against the dense spectrum: a compressed
/// triangular crystal and relaxed random packings are stable minima; a compressed square
/// lattice is a force-balanced saddle (its bonds' transverse stiffness −f/d is negative and
/// nothing else holds a row sideways).
#[test]
fn the_stability_flag_agrees_with_the_dense_spectrum() {
    use wetfoam::mechanics::modulus::is_stable_minimum;
    let tri = wetfoam::engine::prepare::triangular_lattice(6, 6, 2.0 * R * 0.98, R);
    let (n, a) = (6usize, 2.0 * R * 0.98);
    let pos: Vec<[f64; 2]> = (0..n * n).map(|k| [(k % n) as f64 * a, (k / n) as f64 * a]).collect();
    let bx = wetfoam::engine::space::PeriodicBox::square(n as f64 * a);
    let square = wetfoam::engine::foam::Foam::new(bx, pos, vec![R; n * n]);
    let mut cases = vec![];
    for (name, foam) in [("triangular", tri), ("square", square)] {
        let (bb, _) = Backbone::of(&foam, R, 0.3 * R, 1e-9, 1e-12).unwrap();
        cases.push((name, bb));
    }
    cases.push(("random 0.90", packing(60, 0.90, 3)));
    cases.push(("random 0.86", packing(60, 0.86, 5)));
    for (name, bb) in &cases {
        let k = stiffness(bb);
        let lambda = smallest_eigenvalue(&k);
        let scale = k.pp.iter().map(|t| t.2.abs()).fold(0.0, f64::max);
        let stable = is_stable_minimum(&k).unwrap();
        assert_eq!(
            stable,
            lambda > 1e-9 * scale,
            "{name}: λ_min = {lambda:e} (scale {scale:e})"
        );
        match *name {
            "triangular" => assert!(stable),
            "square" => assert!(!stable && lambda < -1e-6 * scale, "{name}: λ_min = {lambda:e}"),
            _ => {}
        }
    }
}
