//! The serial fused loop over the half pair list: each pair once, its terms added to i
//! and subtracted from j. The engine's rates on one thread, and the reference the gathered
//! kernels (`gather`) are held to bit for bit.

use super::chord::chord_with_inverse;
use super::energy::Overlap;
use super::gas::film_flux;
use super::partition::Pair;
use super::space::PeriodicBox;

/// The rate terms summed in one serial pass over the half list, each pair added to i and
/// subtracted from j (the engine's loop before the vectorised kernel, and the reference the
/// tests hold it to).
pub(super) fn fused_rates<const M: bool, const F: bool, const C: bool>(
    st: &[[f64; 4]],
    bx: &PeriodicBox,
    pairs: &[Pair],
    f0: f64,
    k: f64,
    acc: &mut [[f64; 4]],
) {
    acc.iter_mut().for_each(|a| *a = [0.0; 4]);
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
            // F0 ε n (docs/model.md, "Repulsion")
            let c = ct.force_over_d(f0);
            fx = c * dx;
            fy = c * dy;
        }
        if F || C {
            chord = chord_with_inverse(ct.d2, ct.inv_d, ri, rj);
            if F {
                // thin-film term, once per pair (antisymmetric, docs/model.md, "Gas exchange")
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
