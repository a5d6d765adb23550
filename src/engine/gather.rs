//! Gathered pair sums: the pair kernel of the hot loops (Euler forces, the coarsening rates)
//! evaluated per bubble over all its listed neighbours, vectorised across bubbles.
//!
//! *Why two passes.* The half pair list (each pair once, its force added to i and
//! subtracted from j) is a scatter, which neither vectorises nor parallelises without an
//! order that depends on the machine. Here the pair law is evaluated once per pair, eight
//! pairs to a vector, into per-pair arrays (square roots and divisions bound this pass, so
//! each pair is computed once, not once from each side); then every bubble *gathers* its
//! pairs' terms: bubbles are taken [`LANES`] at a time (one lane each, consecutive in the
//! spatially sorted order) and lane ℓ visits its pairs slot after slot (a "sliced ELLPACK"
//! table, padded to the longest list of the group). Each pass writes only its own entries,
//! so chunks run in any order, on any number of threads.
//!
//! *Why the bits do not change.* Each bubble's pairs are visited in the order of the half
//! list, the j side adds the negated term (x − y and x + (−y) are the same IEEE sum), and a
//! padding slot or a listed pair that does not overlap adds +0.0, which changes no sum that
//! starts at +0.0: each sum is, term by term, the sum the scatter makes. The lanes use the
//! same operations in the same order on every instruction set (Rust never fuses a multiply
//! and an add unasked), so the scalar, AVX2 and AVX-512 paths agree bit for bit; the tests
//! compare each with the scatter.

use super::partition::Pair;
use super::space::PeriodicBox;
use rayon::prelude::*;

/// Bubbles per group: one lane each. Fixed whatever the machine (AVX2 runs it as two halves),
/// so that the table, and with it every result, is the same everywhere.
pub const LANES: usize = 8;

/// Tasks per thread of the current pool when a replica runs on several threads (a few, so
/// that a thread slowed by the machine's other work is balanced by the others).
const TASKS_PER_THREAD: usize = 3;

/// The smallest task, in pairs or bubbles: below this the hand-over costs more than it saves.
const MIN_TASK: usize = 2048;

/// Items per task for `len` items in units of `unit`, or `None` to run serially.
fn task_size(len: usize, unit: usize) -> Option<usize> {
    let tasks = rayon::current_num_threads() * TASKS_PER_THREAD;
    if tasks <= TASKS_PER_THREAD || len < 2 * MIN_TASK {
        return None;
    }
    let per = len.div_ceil(tasks).max(MIN_TASK);
    Some(per.div_ceil(unit) * unit)
}

/// The gathered incidence table of a half pair list (rebuilt with the list).
#[derive(Clone, Debug, Default)]
pub struct Gathered {
    bubbles: usize,
    pairs: usize,
    /// Slots of group g are `start[g]..start[g + 1]`, k-major: slot `start[g] + k LANES + ℓ`
    /// is the k-th pair of bubble `g LANES + ℓ`.
    start: Vec<u32>,
    /// The entry of `PairTerms` the slot reads: k for pair k seen from its i, P + k seen
    /// from its j (P pairs); a padding slot names the zero entry 2P.
    slot: Vec<u32>,
    degree: Vec<u32>,
}

impl Gathered {
    /// Bubbles the table was built for.
    pub fn bubbles(&self) -> usize {
        self.bubbles
    }

    /// Slots including padding (twice the listed pairs without padding).
    pub fn slots(&self) -> usize {
        self.slot.len()
    }

    /// Build from a half pair list over `n` bubbles; each bubble's pairs keep the order of
    /// `pairs`.
    pub fn build(&mut self, n: usize, pairs: &[Pair]) {
        assert!(2 * pairs.len() < u32::MAX as usize, "term entries fit in 32 bits");
        self.bubbles = n;
        self.pairs = pairs.len();
        let groups = n.div_ceil(LANES);
        self.degree.clear();
        self.degree.resize(groups * LANES, 0);
        for p in pairs {
            self.degree[p.i as usize] += 1;
            self.degree[p.j as usize] += 1;
        }
        self.start.clear();
        self.start.push(0);
        let mut total = 0u32;
        for g in 0..groups {
            let longest = self.degree[g * LANES..(g + 1) * LANES]
                .iter()
                .copied()
                .max()
                .unwrap_or(0);
            total += longest * LANES as u32;
            self.start.push(total);
        }
        self.slot.clear();
        let np = pairs.len() as u32;
        self.slot.resize(total as usize, 2 * np);
        // the degree array becomes each bubble's fill cursor
        self.degree.iter_mut().for_each(|d| *d = 0);
        for (k, p) in pairs.iter().enumerate() {
            self.place(p.i as usize, k as u32);
            self.place(p.j as usize, np + k as u32);
        }
    }

    #[inline]
    fn place(&mut self, b: usize, entry: u32) {
        let k = self.degree[b] as usize;
        self.degree[b] += 1;
        self.slot[self.start[b / LANES] as usize + k * LANES + b % LANES] = entry;
    }

    fn groups(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
}

/// Which instruction set the gathered kernels run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    Scalar,
    Avx2,
    Avx512,
}

impl Path {
    /// Every path this machine can run (the tests compare them all).
    pub fn available() -> Vec<Path> {
        let mut v = vec![Path::Scalar];
        #[cfg(target_arch = "x86_64")]
        {
            if pulp::x86::V3::try_new().is_some() {
                v.push(Path::Avx2);
            }
            if pulp::x86::V4::try_new().is_some() {
                v.push(Path::Avx512);
            }
        }
        v
    }

    /// The widest available path, or the one `WETFOAM_SIMD` (scalar | avx2 | avx512) names,
    /// so that a whole run can be repeated on each path. Read once per process.
    pub fn chosen() -> Path {
        static CHOSEN: std::sync::OnceLock<Path> = std::sync::OnceLock::new();
        *CHOSEN.get_or_init(|| {
            let avail = Path::available();
            let forced = std::env::var("WETFOAM_SIMD").ok().and_then(|s| match s.as_str() {
                "scalar" => Some(Path::Scalar),
                "avx2" => Some(Path::Avx2),
                "avx512" => Some(Path::Avx512),
                _ => None,
            });
            match forced {
                Some(p) if avail.contains(&p) => p,
                _ => *avail.last().expect("scalar is always available"),
            }
        })
    }

    /// The name `WETFOAM_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            Path::Scalar => "scalar",
            Path::Avx2 => "avx2",
            Path::Avx512 => "avx512",
        }
    }

    #[inline(always)]
    fn run<Op: pulp::WithSimd>(self, op: Op) -> Op::Output {
        use pulp::Simd;
        match self {
            #[cfg(target_arch = "x86_64")]
            Path::Avx512 => Simd::vectorize(pulp::x86::V4::try_new().expect("AVX-512 path checked"), op),
            #[cfg(target_arch = "x86_64")]
            Path::Avx2 => Simd::vectorize(pulp::x86::V3::try_new().expect("AVX2 path checked"), op),
            _ => Simd::vectorize(pulp::Scalar::new(), op),
        }
    }
}

/// How the gathered kernels run: the instruction set and whether groups are spread over
/// the current rayon pool (results are the same either way).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Exec {
    pub path: Path,
    pub parallel: bool,
}

impl Exec {
    /// The chosen path, on one thread (`threads` = 1) or on the current pool.
    pub fn with_threads(threads: usize) -> Exec {
        Exec {
            path: Path::chosen(),
            parallel: threads > 1,
        }
    }
}

/// Per-pair terms of one evaluation, one array per term (structure of arrays): entry k is
/// pair k's term as bubble i sees it, entry P + k (P pairs) as bubble j sees it (negated for
/// the antisymmetric terms), and entry 2P stays zero, the target of padding slots. Scratch,
/// reused.
#[derive(Clone, Debug, Default)]
pub struct PairTerms {
    t: [Vec<f64>; 4],
}

/// The pair law on eight pairs, `T` terms each.
trait EightPairs<const T: usize>: Sync {
    /// Whether term t changes sign from bubble i's side to bubble j's.
    const ANTISYMMETRIC: [bool; T];
    fn eval<S: pulp::Simd>(&self, simd: S, chunk: &[Pair; LANES]) -> [[f64; LANES]; T];
}

/// Evaluate `law` on every pair (eight at a time; a short last chunk is padded with copies
/// of its first pair whose extra terms are not stored) and store both sides' terms.
fn pair_pass<L: EightPairs<T>, const T: usize>(exec: Exec, pairs: &[Pair], law: &L, terms: &mut PairTerms) {
    let np = pairs.len();
    let mut plus: Vec<&mut [f64]> = Vec::with_capacity(T);
    let mut minus: Vec<&mut [f64]> = Vec::with_capacity(T);
    for v in &mut terms.t[..T] {
        // every entry but the last is written below
        v.resize(2 * np + 1, 0.0);
        v[2 * np] = 0.0;
        let (p, m) = v.split_at_mut(np);
        plus.push(p);
        minus.push(&mut m[..np]);
    }
    let plus: [&mut [f64]; T] = plus.try_into().unwrap_or_else(|_| unreachable!("T arrays"));
    let minus: [&mut [f64]; T] = minus.try_into().unwrap_or_else(|_| unreachable!("T arrays"));
    let per = match task_size(np, LANES) {
        Some(per) if exec.parallel => per,
        _ => {
            exec.path.run(PairPass {
                law,
                pairs,
                plus,
                minus,
            });
            return;
        }
    };
    // the same chunks of pairs and of every term array, one task each
    fn chunked<const T: usize>(a: [&mut [f64]; T], np: usize, per: usize) -> Vec<[&mut [f64]; T]> {
        let mut it: Vec<_> = a.into_iter().map(|v| v.chunks_mut(per)).collect();
        (0..np.div_ceil(per))
            .map(|_| {
                let row: Vec<&mut [f64]> = it.iter_mut().map(|c| c.next().expect("equal chunks")).collect();
                row.try_into().unwrap_or_else(|_| unreachable!("T arrays"))
            })
            .collect()
    }
    let (pc, mc) = (chunked(plus, np, per), chunked(minus, np, per));
    pairs
        .par_chunks(per)
        .zip(pc)
        .zip(mc)
        .for_each(|((pairs, plus), minus)| {
            exec.path.run(PairPass {
                law,
                pairs,
                plus,
                minus,
            })
        });
}

struct PairPass<'a, L, const T: usize> {
    law: &'a L,
    pairs: &'a [Pair],
    plus: [&'a mut [f64]; T],
    minus: [&'a mut [f64]; T],
}

impl<L: EightPairs<T>, const T: usize> pulp::WithSimd for PairPass<'_, L, T> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let PairPass {
            law,
            pairs,
            plus,
            minus,
        } = self;
        let whole = pairs.len() / LANES * LANES;
        for (c, chunk) in pairs[..whole].chunks_exact(LANES).enumerate() {
            let v = law.eval(simd, chunk.try_into().expect("eight pairs"));
            let at = c * LANES..(c + 1) * LANES;
            for t in 0..T {
                let p: &mut [f64; LANES] = (&mut plus[t][at.clone()]).try_into().expect("eight");
                *p = v[t];
                let m: &mut [f64; LANES] = (&mut minus[t][at.clone()]).try_into().expect("eight");
                // exact negation: x + (−y) is the IEEE x − y the scatter computes
                *m = if L::ANTISYMMETRIC[t] { v[t].map(|x| -x) } else { v[t] };
            }
        }
        let rest = &pairs[whole..];
        if let Some(&first) = rest.first() {
            let mut pad = [first; LANES];
            pad[..rest.len()].copy_from_slice(rest);
            let v = law.eval(simd, &pad);
            for t in 0..T {
                for (l, x) in v[t][..rest.len()].iter().enumerate() {
                    plus[t][whole + l] = *x;
                    minus[t][whole + l] = if L::ANTISYMMETRIC[t] { -x } else { *x };
                }
            }
        }
    }
}

/// Run the gather pass: each bubble sums its slots' terms, in pair order.
fn sum_pass<const T: usize>(g: &Gathered, exec: Exec, terms: &PairTerms, out: &mut [[f64; T]]) {
    let terms: [&[f64]; T] = std::array::from_fn(|t| &terms.t[t][..2 * g.pairs + 1]);
    let groups = g.groups();
    let per = match task_size(out.len(), LANES) {
        Some(per) if exec.parallel => per,
        _ => {
            exec.path.run(SumGroups {
                g,
                terms,
                groups: 0..groups,
                out,
            });
            return;
        }
    };
    let per_groups = per / LANES;
    out.par_chunks_mut(per).enumerate().for_each(|(c, out)| {
        let first = c * per_groups;
        exec.path.run(SumGroups {
            g,
            terms,
            groups: first..(first + per_groups).min(groups),
            out,
        })
    });
}

/// Per bubble, the sum over its slots of the pair terms: the scatter's sums, term by term
/// in pair order.
struct SumGroups<'a, const T: usize> {
    g: &'a Gathered,
    terms: [&'a [f64]; T],
    groups: std::ops::Range<usize>,
    /// The outputs of `groups`, from the first group's first bubble.
    out: &'a mut [[f64; T]],
}

impl<const T: usize> pulp::WithSimd for SumGroups<'_, T> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let SumGroups { g, terms, groups, out } = self;
        let zero_entry = 2 * g.pairs;
        let first_bubble = groups.start * LANES;
        for grp in groups {
            let mut acc = [[0.0f64; LANES]; T];
            let (s0, s1) = (g.start[grp] as usize, g.start[grp + 1] as usize);
            for s in (s0..s1).step_by(LANES) {
                let sl: &[u32; LANES] = g.slot[s..s + LANES].try_into().expect("whole slots");
                for t in 0..T {
                    let mut v = [0.0f64; LANES];
                    for l in 0..LANES {
                        v[l] = terms[t][(sl[l] as usize).min(zero_entry)];
                    }
                    let (a, _) = S::as_mut_simd_f64s(&mut acc[t]);
                    let (x, _) = S::as_simd_f64s(&v);
                    for e in 0..a.len() {
                        a[e] = simd.add_f64s(a[e], x[e]);
                    }
                }
            }
            let own = grp * LANES - first_bubble;
            for (l, o) in out.iter_mut().skip(own).take(LANES).enumerate() {
                *o = std::array::from_fn(|t| acc[t][l]);
            }
        }
    }
}

/// Harmonic forces F_i = Σ_j F0 ε_ij n_ij (MODEL.md §2) on every bubble; `force` is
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
    terms: &mut PairTerms,
    force: &mut [[f64; 2]],
) {
    let n = pos.len();
    assert!(
        g.bubbles == n && g.pairs == pairs.len() && radius.len() == n && force.len() == n,
        "table built for these bubbles and pairs"
    );
    if n == 0 {
        return;
    }
    let law = ForceLaw {
        pos,
        radius,
        lx: bx.lx,
        ly: bx.ly,
        f0,
    };
    pair_pass(exec, pairs, &law, terms);
    sums(g, exec, pairs, terms, force);
}

/// Each bubble's sums of the pair terms: gathered per bubble on several threads, scattered
/// pair by pair on one (the same bits; the scatter is the faster of the two serially).
fn sums<const T: usize>(g: &Gathered, exec: Exec, pairs: &[Pair], terms: &PairTerms, out: &mut [[f64; T]]) {
    if exec.parallel && rayon::current_num_threads() > 1 {
        sum_pass(g, exec, terms, out);
    } else {
        scatter(pairs, terms, out);
    }
}

/// The serial sums: pair after pair, i's term then j's, as the half-list loop adds them.
fn scatter<const T: usize>(pairs: &[Pair], terms: &PairTerms, out: &mut [[f64; T]]) {
    let np = pairs.len();
    out.iter_mut().for_each(|o| *o = [0.0; T]);
    let t: [(&[f64], &[f64]); T] = std::array::from_fn(|t| (&terms.t[t][..np], &terms.t[t][np..2 * np]));
    for (k, p) in pairs.iter().enumerate() {
        let (i, j) = (p.i as usize, p.j as usize);
        for (m, (plus, minus)) in t.iter().enumerate() {
            out[i][m] += plus[k];
            out[j][m] += minus[k];
        }
    }
}

struct ForceLaw<'a> {
    pos: &'a [[f64; 2]],
    radius: &'a [f64],
    lx: f64,
    ly: f64,
    f0: f64,
}

impl EightPairs<2> for ForceLaw<'_> {
    const ANTISYMMETRIC: [bool; 2] = [true, true];

    /// Gathered into arrays, then evaluated `S::F64_LANES` lanes at a time with the
    /// operations of `energy::Overlap`, in its order.
    #[inline(always)]
    fn eval<S: pulp::Simd>(&self, simd: S, chunk: &[Pair; LANES]) -> [[f64; LANES]; 2] {
        let n = self.pos.len();
        let last = n - 1;
        let (pos, radius) = (&self.pos[..n], &self.radius[..n]);
        let (mut dx, mut dy, mut sr) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
        for l in 0..LANES {
            let p = chunk[l];
            let (i, j) = ((p.i as usize).min(last), (p.j as usize).min(last));
            dx[l] = pos[i][0] - pos[j][0] + p.sx as f64 * self.lx;
            dy[l] = pos[i][1] - pos[j][1] + p.sy as f64 * self.ly;
            sr[l] = radius[i] + radius[j];
        }
        let mut out = [[0.0f64; LANES]; 2];
        let [ox, oy] = &mut out;
        let (wx, _) = S::as_mut_simd_f64s(ox);
        let (wy, _) = S::as_mut_simd_f64s(oy);
        let (vx, vy, vs) = (S::as_simd_f64s(&dx).0, S::as_simd_f64s(&dy).0, S::as_simd_f64s(&sr).0);
        let (f0, zero) = (simd.splat_f64s(self.f0), simd.splat_f64s(0.0));
        for k in 0..vx.len() {
            let v = VOverlap::at(simd, vx[k], vy[k], vs[k]);
            let c = simd.select_f64s(v.on, v.force_over_d(simd, f0), zero);
            wx[k] = simd.mul_f64s(c, vx[k]);
            wy[k] = simd.mul_f64s(c, vy[k]);
        }
        out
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
/// as `[v_x, v_y, dV/dt, Σ A_ij]` (MODEL.md §2–3); `acc` is overwritten. Bit-identical to
/// the scatter of the same terms over the half list.
#[allow(clippy::too_many_arguments)]
pub fn rates(
    g: &Gathered,
    exec: Exec,
    st: &[[f64; 4]],
    bx: &PeriodicBox,
    pairs: &[Pair],
    t: RateTerms,
    terms: &mut PairTerms,
    acc: &mut [[f64; 4]],
) {
    let n = st.len();
    assert!(
        g.bubbles == n && g.pairs == pairs.len() && acc.len() == n,
        "table built for these bubbles and pairs"
    );
    if n == 0 {
        return;
    }
    macro_rules! go {
        ($m:literal, $f:literal, $c:literal) => {
            pair_pass(
                exec,
                pairs,
                &RateLaw::<$m, $f, $c> {
                    st,
                    lx: bx.lx,
                    ly: bx.ly,
                    f0: t.f0,
                    k: t.k,
                },
                terms,
            )
        };
    }
    match (t.mobile, t.films, t.cover) {
        (false, false, false) => {
            acc.iter_mut().for_each(|a| *a = [0.0; 4]);
            return;
        }
        (true, false, false) => go!(true, false, false),
        (false, true, false) => go!(false, true, false),
        (true, true, false) => go!(true, true, false),
        (false, false, true) => go!(false, false, true),
        (true, false, true) => go!(true, false, true),
        (false, true, true) => go!(false, true, true),
        (true, true, true) => go!(true, true, true),
    }
    sums(g, exec, pairs, terms, acc);
}

struct RateLaw<'a, const M: bool, const F: bool, const C: bool> {
    st: &'a [[f64; 4]],
    lx: f64,
    ly: f64,
    f0: f64,
    k: f64,
}

impl<const M: bool, const F: bool, const C: bool> EightPairs<4> for RateLaw<'_, M, F, C> {
    /// Force and thin-film flux change sign with the side; the chord does not.
    const ANTISYMMETRIC: [bool; 4] = [true, true, true, false];

    #[inline(always)]
    fn eval<S: pulp::Simd>(&self, simd: S, chunk: &[Pair; LANES]) -> [[f64; LANES]; 4] {
        let n = self.st.len();
        let last = n - 1;
        let st = &self.st[..n];
        let (mut dx, mut dy) = ([0.0f64; LANES], [0.0f64; LANES]);
        let (mut ri, mut rj) = ([0.0f64; LANES], [0.0f64; LANES]);
        let (mut ii, mut ij) = ([0.0f64; LANES], [0.0f64; LANES]);
        for l in 0..LANES {
            let p = chunk[l];
            let (a, b) = (st[(p.i as usize).min(last)], st[(p.j as usize).min(last)]);
            dx[l] = a[0] - b[0] + p.sx as f64 * self.lx;
            dy[l] = a[1] - b[1] + p.sy as f64 * self.ly;
            (ri[l], rj[l], ii[l], ij[l]) = (a[2], b[2], a[3], b[3]);
        }
        let mut out = [[0.0f64; LANES]; 4];
        let [o0, o1, o2, o3] = &mut out;
        let (w0, _) = S::as_mut_simd_f64s(o0);
        let (w1, _) = S::as_mut_simd_f64s(o1);
        let (w2, _) = S::as_mut_simd_f64s(o2);
        let (w3, _) = S::as_mut_simd_f64s(o3);
        let (vx, vy) = (S::as_simd_f64s(&dx).0, S::as_simd_f64s(&dy).0);
        let (vri, vrj) = (S::as_simd_f64s(&ri).0, S::as_simd_f64s(&rj).0);
        let (vii, vij) = (S::as_simd_f64s(&ii).0, S::as_simd_f64s(&ij).0);
        let (f0, k, zero) = (simd.splat_f64s(self.f0), simd.splat_f64s(self.k), simd.splat_f64s(0.0));
        for e in 0..vx.len() {
            let o = VOverlap::at(simd, vx[e], vy[e], simd.add_f64s(vri[e], vrj[e]));
            let (mut fx, mut fy, mut q, mut chord) = (zero, zero, zero, zero);
            if M {
                // F0 ε n (MODEL.md §2)
                let c = o.force_over_d(simd, f0);
                fx = simd.mul_f64s(c, vx[e]);
                fy = simd.mul_f64s(c, vy[e]);
            }
            if F || C {
                chord = o.chord(simd, vri[e], vrj[e]);
                if F {
                    // thin-film term K A (1/R_j − 1/R_i), as gas::film_flux (MODEL.md §3)
                    q = simd.mul_f64s(simd.mul_f64s(k, chord), simd.sub_f64s(vij[e], vii[e]));
                }
            }
            w0[e] = simd.select_f64s(o.on, fx, zero);
            w1[e] = simd.select_f64s(o.on, fy, zero);
            w2[e] = simd.select_f64s(o.on, q, zero);
            w3[e] = simd.select_f64s(o.on, chord, zero);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::chord::chord_with_inverse;
    use crate::engine::energy::{Overlap, forces as scatter_forces};
    use crate::engine::gas::film_flux;
    use crate::engine::partition::NeighbourList;
    use crate::engine::prepare::{draw_radii, random_foam};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The half-list scatter of the rate terms: the loop the engine ran before the gathered
    /// kernel, kept as the reference the kernel must equal bit for bit.
    fn scatter_rates<const M: bool, const F: bool, const C: bool>(
        st: &[[f64; 4]],
        bx: &PeriodicBox,
        pairs: &[Pair],
        f0: f64,
        k: f64,
    ) -> Vec<[f64; 4]> {
        let mut acc = vec![[0.0f64; 4]; st.len()];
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
                let c = ct.force_over_d(f0);
                fx = c * dx;
                fy = c * dy;
            }
            if F || C {
                chord = chord_with_inverse(ct.d2, ct.inv_d, ri, rj);
                if F {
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
        acc
    }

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
        for path in Path::available() {
            v.push((Exec { path, parallel: false }, 1));
            v.push((Exec { path, parallel: true }, 2));
            v.push((Exec { path, parallel: true }, 3));
        }
        v
    }

    #[test]
    fn forces_equal_the_scatter_bit_for_bit_on_every_path_and_thread_count() {
        assert!(!Path::available().is_empty());
        for (pos, radius, bx, list) in cases() {
            let n = pos.len();
            let mut reference = vec![[0.0; 2]; n];
            scatter_forces::<false>(&pos, &radius, &bx, &list.pairs, 0.7, &mut reference);
            for (exec, threads) in execs() {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let mut got = vec![[f64::NAN; 2]; n];
                let mut terms = PairTerms::default();
                pool.install(|| {
                    // twice: the reused scratch must not leak the first evaluation
                    for _ in 0..2 {
                        forces(
                            list.gathered(),
                            exec,
                            &pos,
                            &radius,
                            &bx,
                            &list.pairs,
                            0.7,
                            &mut terms,
                            &mut got,
                        )
                    }
                });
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
            type Reference = fn(&[[f64; 4]], &PeriodicBox, &[Pair], f64, f64) -> Vec<[f64; 4]>;
            let variants: [((bool, bool, bool), Reference); 7] = [
                ((true, false, false), scatter_rates::<true, false, false>),
                ((false, true, false), scatter_rates::<false, true, false>),
                ((true, true, false), scatter_rates::<true, true, false>),
                ((false, false, true), scatter_rates::<false, false, true>),
                ((true, false, true), scatter_rates::<true, false, true>),
                ((false, true, true), scatter_rates::<false, true, true>),
                ((true, true, true), scatter_rates::<true, true, true>),
            ];
            for ((mobile, films, cover), reference) in variants {
                let want = reference(&st, &bx, &list.pairs, f0, k);
                let terms = RateTerms {
                    f0,
                    k,
                    mobile,
                    films,
                    cover,
                };
                for (exec, threads) in execs() {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                    let mut got = vec![[f64::NAN; 4]; n];
                    let mut scratch = PairTerms::default();
                    pool.install(|| {
                        rates(
                            list.gathered(),
                            exec,
                            &st,
                            &bx,
                            &list.pairs,
                            terms,
                            &mut scratch,
                            &mut got,
                        )
                    });
                    assert_eq!(
                        bits(&got),
                        bits(&want),
                        "n = {n}, terms {terms:?}, {exec:?} on {threads} threads"
                    );
                }
            }
        }
    }

    /// The gathered table lists each pair once from each side, in pair order, and pads with
    /// the zero entry only.
    #[test]
    fn the_table_holds_every_pair_from_both_sides_in_order() {
        for (pos, _, _, list) in cases() {
            let g = list.gathered();
            let np = list.pairs.len();
            let mut seen = vec![0u32; 2 * np + 1];
            for grp in 0..g.groups() {
                for lane in 0..LANES {
                    let b = grp * LANES + lane;
                    let mut last = None;
                    for s in (g.start[grp] as usize + lane..g.start[grp + 1] as usize).step_by(LANES) {
                        let e = g.slot[s] as usize;
                        seen[e] += 1;
                        if e == 2 * np {
                            continue;
                        }
                        let (k, own) = if e < np {
                            (e, list.pairs[e].i)
                        } else {
                            (e - np, list.pairs[e - np].j)
                        };
                        assert_eq!(own as usize, b, "slot of bubble {b} names pair {k} of another bubble");
                        assert!(last.is_none_or(|l| l < k), "pairs of bubble {b} out of order");
                        last = Some(k);
                    }
                }
            }
            assert!(seen[..2 * np].iter().all(|&c| c == 1), "n = {}", pos.len());
        }
    }
}
