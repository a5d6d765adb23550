//! The complex shear modulus G*(ω) by the Schur complement of the strain coordinate
//! (docs/model.md, "Linear response"): factor the particle block Z_pp = K_pp + iω B_pp only (sparse LU, one
//! symbolic ordering for every ω), solve Z_pp x = Z_pγ, G* = (Z_γγ − Z_γp x) / V.
//! Under contact damping one backbone bubble is pinned (an exact gauge fix of the global
//! translations); under mean-field drag nothing is pinned.

use super::matrices::{Blocks, Damping};
use faer::c64;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Col, Par};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModulusError {
    #[error("sparse matrix assembly failed: {0}")]
    Assembly(String),
    #[error("the particle block is singular at ω = {omega}: {msg} (floppy backbone?)")]
    Singular { omega: f64, msg: String },
    #[error("non-finite modulus at ω = {0}")]
    NonFinite(f64),
}

/// Degrees of freedom kept after pinning: the map old → new (usize::MAX when pinned).
fn kept(n: usize, pin: bool) -> (Vec<usize>, usize) {
    let mut map = vec![usize::MAX; n];
    let mut m = 0;
    for (k, slot) in map.iter_mut().enumerate() {
        if pin && k < 2 {
            continue;
        }
        *slot = m;
        m += 1;
    }
    (map, m)
}

fn pins(d: Damping) -> bool {
    matches!(d, Damping::Contact { .. })
}

/// A real particle-block solve A_pp x = rhs_p with the pinned dofs removed (their x = 0).
/// The real particle block with the pinned dofs removed, the map old → new dof and the
/// number of dofs kept.
type Pinned = (SparseColMat<usize, f64>, Vec<usize>, usize);

fn pinned_block(a: &Blocks, pin: bool) -> Result<Pinned, ModulusError> {
    let (map, m) = kept(a.n, pin);
    let trip: Vec<Triplet<usize, usize, f64>> =
        a.pp.iter()
            .filter(|(r, c, _)| map[*r] != usize::MAX && map[*c] != usize::MAX)
            .map(|&(r, c, v)| Triplet::new(map[r], map[c], v))
            .collect();
    let mat = SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &trip)
        .map_err(|e| ModulusError::Assembly(format!("{e:?}")))?;
    Ok((mat, map, m))
}

fn solve_real(a: &Blocks, rhs: &[f64], pin: bool) -> Result<Vec<f64>, ModulusError> {
    let (mat, map, m) = pinned_block(a, pin)?;
    let lu = mat.sp_lu().map_err(|e| ModulusError::Singular {
        omega: 0.0,
        msg: e.to_string(),
    })?;
    let b = Col::<f64>::from_fn(m, |k| rhs[map.iter().position(|&x| x == k).expect("kept dof")]);
    let x = lu.solve(&b);
    let mut out = vec![0.0; a.n];
    for (old, &new) in map.iter().enumerate() {
        if new != usize::MAX {
            out[old] = x[new];
        }
    }
    if out.iter().any(|v| !v.is_finite()) {
        return Err(ModulusError::Singular {
            omega: 0.0,
            msg: "non-finite solution".into(),
        });
    }
    Ok(out)
}

/// Whether the frozen state is a stable minimum: the particle block of the stiffness with
/// the global translations pinned is positive definite, i.e. its sparse Cholesky
/// factorisation exists (no negative or zero non-trivial eigenvalue). A saddle, which a
/// force balance can also reach, fails it.
pub fn is_stable_minimum(k: &Blocks) -> Result<bool, ModulusError> {
    let (mat, _, _) = pinned_block(k, true)?;
    Ok(mat.sp_cholesky(faer::Side::Lower).is_ok())
}

/// y = A_pp x from the triplets.
pub fn mat_vec(a: &Blocks, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.n];
    for &(r, c, v) in &a.pp {
        y[r] += v * x[c];
    }
    y
}

/// Static (Maloney–Lemaître) modulus G = (K_γγ − Ξᵀ H⁺ Ξ)/V with Ξ = K_pγ, H = K_pp; the
/// pseudo-inverse is taken by pinning one bubble (Ξ has no component along translations).
pub fn static_modulus(k: &Blocks, volume: f64) -> Result<f64, ModulusError> {
    let x = solve_real(k, &k.pg, true)?;
    Ok((k.gg - k.pg.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>()) / volume)
}

/// Affine (Born) modulus K_γγ / V.
pub fn affine_modulus(k: &Blocks, volume: f64) -> f64 {
    k.gg / volume
}

/// Contact damping's high-frequency limits: G'(∞) = ψ_Bᵀ K ψ_B / V with
/// ψ_B = (−B_pp⁻¹ B_pγ, 1), and η_∞ = (B_γγ − B_γp B_pp⁻¹ B_pγ)/V.
pub fn contact_high_frequency(k: &Blocks, b: &Blocks, volume: f64) -> Result<(f64, f64), ModulusError> {
    let y = solve_real(b, &b.pg, true)?;
    let eta = (b.gg - b.pg.iter().zip(&y).map(|(a, c)| a * c).sum::<f64>()) / volume;
    let xp: Vec<f64> = y.iter().map(|v| -v).collect();
    let kx = mat_vec(k, &xp);
    let quad = xp.iter().zip(&kx).map(|(a, c)| a * c).sum::<f64>()
        + 2.0 * xp.iter().zip(&k.pg).map(|(a, c)| a * c).sum::<f64>()
        + k.gg;
    Ok((quad / volume, eta))
}

/// G*(ω) at every ω by the sparse Schur complement.
pub fn complex_modulus(
    k: &Blocks,
    b: &Blocks,
    damping: Damping,
    volume: f64,
    omegas: &[f64],
) -> Result<Vec<c64>, ModulusError> {
    // replicas run in parallel; each factorisation stays sequential (and deterministic)
    faer::set_global_parallelism(Par::Seq);
    let pin = pins(damping);
    let (map, m) = kept(k.n, pin);
    let keep = |r: usize, c: usize| map[r] != usize::MAX && map[c] != usize::MAX;
    // one pattern for every ω: K entries then B entries (duplicates are summed)
    let pattern: Vec<(usize, usize, f64, f64)> =
        k.pp.iter()
            .filter(|(r, c, _)| keep(*r, *c))
            .map(|&(r, c, v)| (map[r], map[c], v, 0.0))
            .chain(
                b.pp.iter()
                    .filter(|(r, c, _)| keep(*r, *c))
                    .map(|&(r, c, v)| (map[r], map[c], 0.0, v)),
            )
            .collect();
    let build = |w: f64| -> Result<SparseColMat<usize, c64>, ModulusError> {
        let trip: Vec<Triplet<usize, usize, c64>> = pattern
            .iter()
            .map(|&(r, c, kv, bv)| Triplet::new(r, c, c64::new(kv, w * bv)))
            .collect();
        SparseColMat::<usize, c64>::try_new_from_triplets(m, m, &trip)
            .map_err(|e| ModulusError::Assembly(format!("{e:?}")))
    };
    let first = build(omegas.first().copied().unwrap_or(1.0))?;
    let symbolic = SymbolicLu::try_new(first.symbolic()).map_err(|e| ModulusError::Assembly(format!("{e:?}")))?;
    let mut out = Vec::with_capacity(omegas.len());
    for &w in omegas {
        let z = build(w)?;
        let lu = Lu::try_new_with_symbolic(symbolic.clone(), z.as_ref()).map_err(|e| ModulusError::Singular {
            omega: w,
            msg: e.to_string(),
        })?;
        let mut rhs = Col::<c64>::zeros(m);
        for (old, &new) in map.iter().enumerate() {
            if new != usize::MAX {
                rhs[new] = c64::new(k.pg[old], w * b.pg[old]);
            }
        }
        let x = lu.solve(&rhs);
        let mut s = c64::new(k.gg, w * b.gg);
        for (old, &new) in map.iter().enumerate() {
            if new != usize::MAX {
                s -= c64::new(k.pg[old], w * b.pg[old]) * x[new];
            }
        }
        let g = s / volume;
        if !(g.re.is_finite() && g.im.is_finite()) {
            return Err(ModulusError::NonFinite(w));
        }
        out.push(g);
    }
    Ok(out)
}

/// τ_r = 1/ω at the first crossing of G' and G'' (G' above below it), interpolated in
/// ln ω; `None` when the curves do not cross on the grid.
pub fn relaxation_time(omegas: &[f64], g: &[c64]) -> Option<f64> {
    for k in 0..omegas.len().saturating_sub(1) {
        let (d0, d1) = (g[k].re - g[k].im, g[k + 1].re - g[k + 1].im);
        if d0 > 0.0 && d1 <= 0.0 {
            let f = d0 / (d0 - d1);
            let lw = omegas[k].ln() + f * (omegas[k + 1].ln() - omegas[k].ln());
            return Some(1.0 / lw.exp());
        }
    }
    None
}

/// Log-spaced frequencies.
pub fn log_grid(from: f64, to: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![from];
    }
    (0..n)
        .map(|k| (from.ln() + (to.ln() - from.ln()) * k as f64 / (n - 1) as f64).exp())
        .collect()
}
