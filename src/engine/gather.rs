//! The pair sums of the hot loops (Euler forces, the coarsening rates), on one thread or
//! several, with the same bits.
//!
//! *On one thread* the fused loop over the half pair list runs (`fused`): each pair once,
//! its terms added to i and subtracted from j. It skips non-overlapping pairs before any
//! square root and is bound by square roots and divisions (docs/performance.md). Which
//! instruction set and threads the kernels below take is `simd`'s `Exec`.
//!
//! *On several threads (`threads` > 1)* that loop, a scatter, cannot be split without an
//! order that depends on the machine. Instead every bubble *gathers*: bubbles are taken
//! [`LANES`] at a time (one SIMD lane each, consecutive in the spatially sorted order) and
//! lane ℓ visits its neighbours slot after slot (a "sliced ELLPACK" table, padded to the
//! longest list of the group), evaluating the pair law itself. Each pair is evaluated from
//! both sides, twice the arithmetic of the half list, but nothing is written except each
//! bubble's own sums, so groups run in any order on any number of threads in one pass.
//!
//! *Why the bits do not change.* Each bubble's neighbours are visited in the order of the
//! half list's pairs; seen from j the separation is the exact negation of the one seen from
//! i (IEEE subtraction and the shift ±L are symmetric), the overlap, force magnitude and
//! chord are symmetric in (R_i, R_j) and the thin-film flux is antisymmetric, so each term
//! is the negation the scatter subtracts (x − y and x + (−y) are the same IEEE sum). A
//! padding slot or a listed pair that does not overlap adds +0.0, which changes no sum that
//! starts at +0.0. The lanes use the same operations in the same order on every instruction
//! set (Rust never fuses a multiply and an add unasked), so the scalar, AVX2 and AVX-512
//! paths agree bit for bit with each other and with the fused loop; the tests compare them.

use super::fused::fused_rates;
use super::partition::{Gathered, LANES, Pair};
use super::simd::Exec;
use super::space::PeriodicBox;
use rayon::prelude::*;

/// Tasks per thread of the pool (a few, so that a thread slowed by the machine's other work
/// is balanced by the others).
const TASKS_PER_THREAD: usize = 3;

/// The smallest task, in bubbles: below this the hand-over costs more than it saves.
const MIN_TASK: usize = 2048;

/// The pair law seen from one bubble of each lane, `T` sums per bubble.
trait Law<const T: usize>: Sync {
    /// Bubble b's own data (position, radius, …), gathered for its lane.
    type Own: Copy;
    fn own(&self, b: usize) -> Self::Own;
    /// Add the terms of slot row `s` (one neighbour per lane) to the lanes' sums.
    fn add<S: pulp::Simd>(
        &self,
        simd: S,
        g: &Gathered,
        s: usize,
        own: &[Self::Own; LANES],
        acc: &mut [[f64; LANES]; T],
    );
}

/// Run `law` over every group of the table, in tasks on the pool when there is one.
fn gather_sums<L: Law<T>, const T: usize>(g: &Gathered, exec: Exec, law: &L, out: &mut [[f64; T]]) {
    let groups = g.groups();
    let split = exec.pool.and_then(|pool| {
        let tasks = pool.current_num_threads() * TASKS_PER_THREAD;
        (tasks > TASKS_PER_THREAD && out.len() >= 2 * MIN_TASK)
            .then(|| (pool, out.len().div_ceil(tasks).max(MIN_TASK).div_ceil(LANES) * LANES))
    });
    let Some((pool, per)) = split else {
        exec.path.run(GroupPass {
            g,
            law,
            groups: 0..groups,
            out,
        });
        return;
    };
    let per_groups = per / LANES;
    pool.install(|| {
        out.par_chunks_mut(per).enumerate().for_each(|(c, out)| {
            let first = c * per_groups;
            exec.path.run(GroupPass {
                g,
                law,
                groups: first..(first + per_groups).min(groups),
                out,
            })
        })
    });
}

struct GroupPass<'a, L, const T: usize> {
    g: &'a Gathered,
    law: &'a L,
    groups: std::ops::Range<usize>,
    /// The outputs of `groups`, from the first group's first bubble.
    out: &'a mut [[f64; T]],
}

impl<L: Law<T>, const T: usize> pulp::WithSimd for GroupPass<'_, L, T> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let GroupPass { g, law, groups, out } = self;
        let last = g.bubbles - 1;
        let first_bubble = groups.start * LANES;
        for grp in groups {
            let own: [L::Own; LANES] = std::array::from_fn(|l| law.own((grp * LANES + l).min(last)));
            let mut acc = [[0.0f64; LANES]; T];
            for s in (g.start[grp] as usize..g.start[grp + 1] as usize).step_by(LANES) {
                law.add(simd, g, s, &own, &mut acc);
            }
            let at = grp * LANES - first_bubble;
            for (l, o) in out.iter_mut().skip(at).take(LANES).enumerate() {
                *o = std::array::from_fn(|t| acc[t][l]);
            }
        }
    }
}

/// One slot row's neighbours, one per lane: index and image shift.
#[inline(always)]
fn row(g: &Gathered, s: usize) -> (&[u32; LANES], &[f32; LANES], &[f32; LANES]) {
    (
        g.nbr[s..s + LANES].try_into().expect("whole slot rows"),
        g.sx[s..s + LANES].try_into().expect("whole slot rows"),
        g.sy[s..s + LANES].try_into().expect("whole slot rows"),
    )
}

/// Harmonic forces F_i = Σ_j F0 ε_ij n_ij (docs/model.md, "Repulsion") on every bubble; `force` is
/// overwritten. Bit-identical to `energy::forces::<false>` on the same list.
#[allow(clippy::too_many_arguments)]
pub fn forces(
    g: &Gathered,
    exec: Exec,
    pos: &[[f64; 2]],
    radius: &[f64],
    bx: &PeriodicBox,
    pairs: &[Pair],
    f0: f64,
    force: &mut [[f64; 2]],
) {
    let n = pos.len();
    assert!(radius.len() == n && force.len() == n, "one radius and force per bubble");
    if n == 0 {
        return;
    }
    if !exec.vectorised {
        crate::engine::energy::forces::<false>(pos, radius, bx, pairs, f0, force);
        return;
    }
    assert!(
        g.bubbles == n && g.pairs == pairs.len(),
        "the neighbour list keeps no gathered table for these bubbles (NeighbourList::set_gathered)"
    );
    let law = ForceLaw {
        pos,
        radius,
        lx: bx.lx,
        ly: bx.ly,
        f0,
    };
    gather_sums(g, exec, &law, force);
}

struct ForceLaw<'a> {
    pos: &'a [[f64; 2]],
    radius: &'a [f64],
    lx: f64,
    ly: f64,
    f0: f64,
}

impl Law<2> for ForceLaw<'_> {
    type Own = [f64; 3];

    #[inline(always)]
    fn own(&self, b: usize) -> [f64; 3] {
        [self.pos[b][0], self.pos[b][1], self.radius[b]]
    }

    /// Gathered into arrays, then evaluated `S::F64_LANES` lanes at a time with the
    /// operations of `energy::Overlap`, in its order.
    #[inline(always)]
    fn add<S: pulp::Simd>(
        &self,
        simd: S,
        g: &Gathered,
        s: usize,
        own: &[[f64; 3]; LANES],
        acc: &mut [[f64; LANES]; 2],
    ) {
        let n = self.pos.len();
        let last = n - 1;
        let (pos, radius) = (&self.pos[..n], &self.radius[..n]);
        let (nb, sx, sy) = row(g, s);
        let (mut dx, mut dy, mut sr) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
        for l in 0..LANES {
            let j = (nb[l] as usize).min(last);
            dx[l] = own[l][0] - pos[j][0] + sx[l] as f64 * self.lx;
            dy[l] = own[l][1] - pos[j][1] + sy[l] as f64 * self.ly;
            sr[l] = own[l][2] + radius[j];
        }
        let [ax, ay] = acc;
        let (ax, _) = S::as_mut_simd_f64s(ax);
        let (ay, _) = S::as_mut_simd_f64s(ay);
        let (vx, vy, vs) = (S::as_simd_f64s(&dx).0, S::as_simd_f64s(&dy).0, S::as_simd_f64s(&sr).0);
        let (f0, zero) = (simd.splat_f64s(self.f0), simd.splat_f64s(0.0));
        for k in 0..vx.len() {
            let v = VOverlap::at(simd, vx[k], vy[k], vs[k]);
            let c = simd.select_f64s(v.on, v.force_over_d(simd, f0), zero);
            ax[k] = simd.add_f64s(ax[k], simd.mul_f64s(c, vx[k]));
            ay[k] = simd.add_f64s(ay[k], simd.mul_f64s(c, vy[k]));
        }
    }
}

/// `energy::Overlap` on a vector of pairs: the same operations in the same order, so every
/// lane gives the scalar kernel's bits.
struct VOverlap<S: pulp::Simd> {
    d2: S::f64s,
    inv_d: S::f64s,
    eps: S::f64s,
    on: S::m64s,
}

impl<S: pulp::Simd> VOverlap<S> {
    #[inline(always)]
    fn at(simd: S, dx: S::f64s, dy: S::f64s, sum_r: S::f64s) -> Self {
        let one = simd.splat_f64s(1.0);
        let d2 = simd.add_f64s(simd.mul_f64s(dx, dx), simd.mul_f64s(dy, dy));
        let d = simd.sqrt_f64s(d2);
        VOverlap {
            d2,
            inv_d: simd.div_f64s(one, d),
            eps: simd.sub_f64s(one, simd.div_f64s(d, sum_r)),
            on: simd.less_than_f64s(d2, simd.mul_f64s(sum_r, sum_r)),
        }
    }

    /// F0 ε / d, as `Overlap::force_over_d`.
    #[inline(always)]
    fn force_over_d(&self, simd: S, f0: S::f64s) -> S::f64s {
        simd.mul_f64s(simd.mul_f64s(f0, self.eps), self.inv_d)
    }

    /// The chord, as `chord::chord_with_inverse` (capped at 2 min(R_i, R_j)).
    #[inline(always)]
    fn chord(&self, simd: S, ri: S::f64s, rj: S::f64s) -> S::f64s {
        let d2 = self.d2;
        let cap = simd.less_than_or_equal_f64s(
            d2,
            simd.abs_f64s(simd.sub_f64s(simd.mul_f64s(ri, ri), simd.mul_f64s(rj, rj))),
        );
        let capped = simd.mul_f64s(simd.splat_f64s(2.0), simd.min_f64s(ri, rj));
        let (s, diff) = (simd.add_f64s(ri, rj), simd.sub_f64s(ri, rj));
        let prod = simd.mul_f64s(
            simd.sub_f64s(d2, simd.mul_f64s(diff, diff)),
            simd.sub_f64s(simd.mul_f64s(s, s), d2),
        );
        let lens = simd.mul_f64s(simd.sqrt_f64s(simd.max_f64s(prod, simd.splat_f64s(0.0))), self.inv_d);
        simd.select_f64s(cap, capped, lens)
    }
}

/// What `rates` sums per bubble.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateTerms {
    /// F0 (force scale of the mechanics).
    pub f0: f64,
    /// K (thin-film exchange constant).
    pub k: f64,
    /// Sum forces (the mechanics).
    pub mobile: bool,
    /// Sum the thin-film term.
    pub films: bool,
    /// Sum chords (the covered perimeter).
    pub cover: bool,
}

/// Per bubble, from the packed state (x, y, R, 1/R): (Σ F0 ε n, Σ thin-film flux, Σ chord),
/// as `[v_x, v_y, dV/dt, Σ A_ij]` (docs/model.md, "Repulsion" and "Gas exchange"); `acc` is overwritten. Bit-identical to
/// the fused loop over the half list.
#[allow(clippy::too_many_arguments)]
pub fn rates(
    g: &Gathered,
    exec: Exec,
    st: &[[f64; 4]],
    bx: &PeriodicBox,
    pairs: &[Pair],
    t: RateTerms,
    acc: &mut [[f64; 4]],
) {
    let n = st.len();
    assert!(acc.len() == n, "one output per bubble");
    if n == 0 {
        return;
    }
    assert!(
        !exec.vectorised || (g.bubbles == n && g.pairs == pairs.len()),
        "the neighbour list keeps no gathered table for these bubbles (NeighbourList::set_gathered)"
    );
    type Fused = fn(&[[f64; 4]], &PeriodicBox, &[Pair], f64, f64, &mut [[f64; 4]]);
    macro_rules! go {
        ($m:literal, $f:literal, $c:literal) => {{
            if !exec.vectorised {
                let fused: Fused = fused_rates::<$m, $f, $c>;
                fused(st, bx, pairs, t.f0, t.k, acc);
            } else {
                let law = RateLaw::<$m, $f, $c> {
                    st,
                    lx: bx.lx,
                    ly: bx.ly,
                    f0: t.f0,
                    k: t.k,
                };
                gather_sums(g, exec, &law, acc);
            }
        }};
    }
    match (t.mobile, t.films, t.cover) {
        (false, false, false) => acc.iter_mut().for_each(|a| *a = [0.0; 4]),
        (true, false, false) => go!(true, false, false),
        (false, true, false) => go!(false, true, false),
        (true, true, false) => go!(true, true, false),
        (false, false, true) => go!(false, false, true),
        (true, false, true) => go!(true, false, true),
        (false, true, true) => go!(false, true, true),
        (true, true, true) => go!(true, true, true),
    }
}

struct RateLaw<'a, const M: bool, const F: bool, const C: bool> {
    st: &'a [[f64; 4]],
    lx: f64,
    ly: f64,
    f0: f64,
    k: f64,
}

impl<const M: bool, const F: bool, const C: bool> Law<4> for RateLaw<'_, M, F, C> {
    type Own = [f64; 4];

    #[inline(always)]
    fn own(&self, b: usize) -> [f64; 4] {
        self.st[b]
    }

    #[inline(always)]
    fn add<S: pulp::Simd>(
        &self,
        simd: S,
        g: &Gathered,
        s: usize,
        own: &[[f64; 4]; LANES],
        acc: &mut [[f64; LANES]; 4],
    ) {
        let n = self.st.len();
        let last = n - 1;
        let st = &self.st[..n];
        let (nb, sx, sy) = row(g, s);
        let (mut dx, mut dy) = ([0.0f64; LANES], [0.0f64; LANES]);
        let (mut ri, mut rj) = ([0.0f64; LANES], [0.0f64; LANES]);
        let (mut ii, mut ij) = ([0.0f64; LANES], [0.0f64; LANES]);
        for l in 0..LANES {
            let (a, b) = (own[l], st[(nb[l] as usize).min(last)]);
            dx[l] = a[0] - b[0] + sx[l] as f64 * self.lx;
            dy[l] = a[1] - b[1] + sy[l] as f64 * self.ly;
            (ri[l], rj[l], ii[l], ij[l]) = (a[2], b[2], a[3], b[3]);
        }
        let [a0, a1, a2, a3] = acc;
        let (w0, _) = S::as_mut_simd_f64s(a0);
        let (w1, _) = S::as_mut_simd_f64s(a1);
        let (w2, _) = S::as_mut_simd_f64s(a2);
        let (w3, _) = S::as_mut_simd_f64s(a3);
        let (vx, vy) = (S::as_simd_f64s(&dx).0, S::as_simd_f64s(&dy).0);
        let (vri, vrj) = (S::as_simd_f64s(&ri).0, S::as_simd_f64s(&rj).0);
        let (vii, vij) = (S::as_simd_f64s(&ii).0, S::as_simd_f64s(&ij).0);
        let (f0, k, zero) = (simd.splat_f64s(self.f0), simd.splat_f64s(self.k), simd.splat_f64s(0.0));
        for e in 0..vx.len() {
            let o = VOverlap::at(simd, vx[e], vy[e], simd.add_f64s(vri[e], vrj[e]));
            let (mut fx, mut fy, mut q, mut chord) = (zero, zero, zero, zero);
            if M {
                // F0 ε n (docs/model.md, "Repulsion")
                let c = o.force_over_d(simd, f0);
                fx = simd.mul_f64s(c, vx[e]);
                fy = simd.mul_f64s(c, vy[e]);
            }
            if F || C {
                chord = o.chord(simd, vri[e], vrj[e]);
                if F {
                    // thin-film term K A (1/R_j − 1/R_i), as gas::film_flux (docs/model.md, "Gas exchange")
                    q = simd.mul_f64s(simd.mul_f64s(k, chord), simd.sub_f64s(vij[e], vii[e]));
                }
            }
            w0[e] = simd.add_f64s(w0[e], simd.select_f64s(o.on, fx, zero));
            w1[e] = simd.add_f64s(w1[e], simd.select_f64s(o.on, fy, zero));
            w2[e] = simd.add_f64s(w2[e], simd.select_f64s(o.on, q, zero));
            w3[e] = simd.add_f64s(w3[e], simd.select_f64s(o.on, chord, zero));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::energy::forces as scatter_forces;
    use crate::engine::partition::{NeighbourList, PAD_SHIFT};
    use crate::engine::prepare::{draw_radii, random_foam};
    use crate::engine::simd::SimdPath;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Random placements (deep overlaps, capped chords, bubbles without contacts) of sizes
    /// that are and are not multiples of the lane count, with their lists.
    type Case = (Vec<[f64; 2]>, Vec<f64>, PeriodicBox, NeighbourList);

    fn cases() -> Vec<Case> {
        [(13usize, 0.3), (37, 0.85), (800, 0.9), (2003, 0.7), (4096, 0.95)]
            .into_iter()
            .enumerate()
            .map(|(s, (n, phi))| {
                let mut rng = ChaCha8Rng::seed_from_u64(s as u64 + 7);
                let radius = draw_radii(&mut rng, n, 1.0, 0.3);
                let foam = random_foam(&mut rng, radius, phi);
                let mut list = NeighbourList::new(0.3);
                list.set_gathered(true);
                list.build(&foam.pos, &foam.radius, &foam.bx).expect("box large enough");
                (foam.pos, foam.radius, foam.bx, list)
            })
            .collect()
    }

    fn bits<const T: usize>(v: &[[f64; T]]) -> Vec<[u64; T]> {
        v.iter().map(|a| a.map(f64::to_bits)).collect()
    }

    /// Every way of running the kernel: each instruction set, serial and on pools of 2 and 3
    /// threads (with tasks small enough to be split at these sizes).
    fn execs() -> Vec<(Exec, usize)> {
        let mut v = vec![];
        for path in SimdPath::available() {
            for threads in [1, 2, 3] {
                v.push((
                    Exec {
                        vectorised: true,
                        path,
                        ..Exec::with_threads(threads)
                    },
                    threads,
                ));
            }
        }
        v
    }

    #[test]
    fn forces_equal_the_scatter_bit_for_bit_on_every_path_and_thread_count() {
        assert!(!SimdPath::available().is_empty());
        for (pos, radius, bx, list) in cases() {
            let n = pos.len();
            let mut reference = vec![[0.0; 2]; n];
            scatter_forces::<false>(&pos, &radius, &bx, &list.pairs, 0.7, &mut reference);
            for (exec, threads) in execs() {
                assert_eq!(exec.threads(), threads);
                let mut got = vec![[f64::NAN; 2]; n];
                forces(list.gathered(), exec, &pos, &radius, &bx, &list.pairs, 0.7, &mut got);
                assert_eq!(bits(&got), bits(&reference), "n = {n}, {exec:?} on {threads} threads");
            }
        }
    }

    #[test]
    fn rates_equal_the_scatter_bit_for_bit_on_every_path_and_thread_count() {
        for (pos, radius, bx, list) in cases() {
            let n = pos.len();
            let st: Vec<[f64; 4]> = pos
                .iter()
                .zip(&radius)
                .map(|(p, &r)| [p[0], p[1], r, 1.0 / r])
                .collect();
            let (f0, k) = (0.6, 0.013);
            type Reference = fn(&[[f64; 4]], &PeriodicBox, &[Pair], f64, f64, &mut [[f64; 4]]);
            let variants: [((bool, bool, bool), Reference); 7] = [
                ((true, false, false), fused_rates::<true, false, false>),
                ((false, true, false), fused_rates::<false, true, false>),
                ((true, true, false), fused_rates::<true, true, false>),
                ((false, false, true), fused_rates::<false, false, true>),
                ((true, false, true), fused_rates::<true, false, true>),
                ((false, true, true), fused_rates::<false, true, true>),
                ((true, true, true), fused_rates::<true, true, true>),
            ];
            for ((mobile, films, cover), reference) in variants {
                let mut want = vec![[0.0; 4]; n];
                reference(&st, &bx, &list.pairs, f0, k, &mut want);
                let terms = RateTerms {
                    f0,
                    k,
                    mobile,
                    films,
                    cover,
                };
                for (exec, threads) in execs() {
                    let mut got = vec![[f64::NAN; 4]; n];
                    rates(list.gathered(), exec, &st, &bx, &list.pairs, terms, &mut got);
                    assert_eq!(
                        bits(&got),
                        bits(&want),
                        "n = {n}, terms {terms:?}, {exec:?} on {threads} threads"
                    );
                }
            }
        }
    }

    /// The gathered table lists each pair once from each side, in pair order, with the
    /// shift negated on the j side, and pads with far images of the bubble itself.
    #[test]
    fn the_table_holds_every_pair_from_both_sides_in_order() {
        for (pos, _, _, list) in cases() {
            let (g, pairs) = (list.gathered(), &list.pairs);
            let n = pos.len();
            let mut seen = vec![0u32; pairs.len()];
            for grp in 0..g.groups() {
                for lane in 0..LANES {
                    let b = grp * LANES + lane;
                    let mut from = 0;
                    for s in (g.start[grp] as usize + lane..g.start[grp + 1] as usize).step_by(LANES) {
                        let (nb, sx, sy) = (g.nbr[s] as usize, g.sx[s], g.sy[s]);
                        if (sx, sy) == (PAD_SHIFT, PAD_SHIFT) {
                            assert_eq!(nb, b.min(n - 1), "padding names its own bubble");
                            continue;
                        }
                        // the next pair of b in list order
                        let k = (from..pairs.len())
                            .find(|&k| pairs[k].i as usize == b || pairs[k].j as usize == b)
                            .expect("a pair of this bubble");
                        let p = pairs[k];
                        let want = if p.i as usize == b {
                            (p.j, p.sx, p.sy)
                        } else {
                            (p.i, -p.sx, -p.sy)
                        };
                        assert_eq!((nb as u32, sx, sy), want, "slot {s} of bubble {b}");
                        seen[k] += 1;
                        from = k + 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 2), "n = {n}: every pair seen from both sides");
        }
    }
}
