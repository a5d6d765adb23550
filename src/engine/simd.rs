//! How the pair sums run: the instruction set of the vectorised kernels and the threads
//! that share them. Neither changes a result (the kernels in `gather` give the same bits on
//! every path and thread count); the binary chooses, the engine is told.
//!
//! The same threads share the step's per-bubble passes (`Exec::each`, `Exec::each2`,
//! `Exec::max_of`): each element is computed alone, and a maximum does not depend on the
//! order it is taken in, so these too give the same bits however they are split.

use rayon::prelude::*;

/// The path every `Exec` takes unless told otherwise.
static DEFAULT: std::sync::OnceLock<SimdPath> = std::sync::OnceLock::new();

/// Which instruction set the gathered kernels run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdPath {
    Scalar,
    Avx2,
    Avx512,
}

impl SimdPath {
    /// Every path this machine can run (the tests compare them all).
    pub fn available() -> Vec<SimdPath> {
        let mut v = vec![SimdPath::Scalar];
        #[cfg(target_arch = "x86_64")]
        {
            if pulp::x86::V3::try_new().is_some() {
                v.push(SimdPath::Avx2);
            }
            if pulp::x86::V4::try_new().is_some() {
                v.push(SimdPath::Avx512);
            }
        }
        v
    }

    /// The path the binary chose (`set_default`), else the widest available.
    pub fn chosen() -> SimdPath {
        *DEFAULT.get_or_init(|| *SimdPath::available().last().expect("scalar is always available"))
    }

    /// The path of this name (`scalar`, `avx2`, `avx512`), if this machine runs it.
    pub fn named(name: &str) -> Result<SimdPath, String> {
        let avail = SimdPath::available();
        avail.iter().copied().find(|p| p.name() == name).ok_or_else(|| {
            format!(
                "`{name}` is not an instruction-set path this machine runs (available: {})",
                avail.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
            )
        })
    }

    /// Make `self` the path of every `Exec` built after this, for the whole process; the
    /// first choice holds. The binary calls it once (from `WETFOAM_SIMD`), before any run.
    pub fn set_default(self) -> SimdPath {
        *DEFAULT.get_or_init(|| self)
    }

    /// The name the binary's `WETFOAM_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Scalar => "scalar",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    #[inline(always)]
    pub(super) fn run<Op: pulp::WithSimd>(self, op: Op) -> Op::Output {
        use pulp::Simd;
        match self {
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => Simd::vectorize(pulp::x86::V4::try_new().expect("AVX-512 path checked"), op),
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => Simd::vectorize(pulp::x86::V3::try_new().expect("AVX2 path checked"), op),
            _ => Simd::vectorize(pulp::Scalar::new(), op),
        }
    }
}

/// How the gathered kernels run: the instruction set, and the pool whose threads share the
/// work (none: the calling thread alone). Results are the same either way.
#[derive(Clone, Copy, Debug)]
pub struct Exec {
    /// Each bubble gathers over the neighbour table, eight bubbles to a vector; otherwise
    /// the fused serial loop over the half list (faster on one thread: docs/performance.md).
    pub vectorised: bool,
    pub path: SimdPath,
    pub pool: Option<&'static rayon::ThreadPool>,
}

impl PartialEq for Exec {
    fn eq(&self, other: &Exec) -> bool {
        self.vectorised == other.vectorised && self.path == other.path && self.threads() == other.threads()
    }
}

impl Default for Exec {
    /// The calling thread alone, on the chosen path.
    fn default() -> Exec {
        Exec::with_threads(1)
    }
}

impl Exec {
    /// The chosen path on `threads` threads: the calling thread alone for 1, else a pool of
    /// that size kept for the process (replicas of one size share it; a sweep's jobs are
    /// the way to run replicas side by side).
    pub fn with_threads(threads: usize) -> Exec {
        Exec {
            vectorised: threads > 1,
            path: SimdPath::chosen(),
            pool: (threads > 1).then(|| pool_of(threads)),
        }
    }

    /// Threads the kernels use.
    pub fn threads(&self) -> usize {
        self.pool.map_or(1, |p| p.current_num_threads())
    }
}

/// Fewest elements per task of a per-bubble pass on the pool: below it the hand-over to
/// the other threads costs more than the work it shares.
const MIN_PASS: usize = 2048;

impl Exec {
    /// The pool, when there is one and a pass over `n` elements is worth sharing.
    fn pool_for(&self, n: usize) -> Option<&'static rayon::ThreadPool> {
        self.pool.filter(|_| n >= 2 * MIN_PASS)
    }

    /// `body(k, &mut a[k])` for every k, on the pool's threads when it is worth it; true
    /// when every call returned true (every call is made either way).
    #[inline(always)]
    pub fn each<A: Send>(&self, a: &mut [A], body: impl Fn(usize, &mut A) -> bool + Sync + Send) -> bool {
        match self.pool_for(a.len()) {
            Some(pool) => pool.install(|| {
                a.par_iter_mut()
                    .enumerate()
                    .with_min_len(MIN_PASS)
                    .map(|(k, x)| body(k, x))
                    .reduce(|| true, |p, q| p & q)
            }),
            None => {
                let mut all = true;
                for (k, x) in a.iter_mut().enumerate() {
                    all &= body(k, x);
                }
                all
            }
        }
    }

    /// `body(k, &mut a[k], &mut b[k])` for every k (slices of equal length), as `each`.
    #[inline(always)]
    pub fn each2<A: Send, B: Send>(
        &self,
        a: &mut [A],
        b: &mut [B],
        body: impl Fn(usize, &mut A, &mut B) -> bool + Sync + Send,
    ) -> bool {
        assert_eq!(a.len(), b.len(), "each2 takes slices of one length");
        match self.pool_for(a.len()) {
            Some(pool) => pool.install(|| {
                a.par_iter_mut()
                    .zip(b.par_iter_mut())
                    .enumerate()
                    .with_min_len(MIN_PASS)
                    .map(|(k, (x, y))| body(k, x, y))
                    .reduce(|| true, |p, q| p & q)
            }),
            None => {
                let mut all = true;
                for (k, (x, y)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
                    all &= body(k, x, y);
                }
                all
            }
        }
    }

    /// `fill(range, part)` over consecutive ranges of 0..n, one per task and part, into
    /// `parts` (reused), on the pool when there is one and `work` elements make it worth
    /// it. False, with nothing filled, otherwise: the caller then runs 0..n itself.
    pub fn bands<T: Send>(
        &self,
        n: usize,
        work: usize,
        parts: &mut Vec<Vec<T>>,
        fill: impl Fn(std::ops::Range<usize>, &mut Vec<T>) + Sync + Send,
    ) -> bool {
        let Some(pool) = self.pool_for(work) else { return false };
        let tasks = (pool.current_num_threads() * 4).min(n);
        if tasks < 2 {
            return false;
        }
        parts.resize_with(tasks, Vec::new);
        let per = n.div_ceil(tasks);
        pool.install(|| {
            parts.par_iter_mut().enumerate().for_each(|(t, part)| {
                part.clear();
                fill((t * per).min(n)..((t + 1) * per).min(n), part)
            })
        });
        true
    }

    /// The componentwise maximum of `f(k)` over 0..n, from `[0.0; M]`: the same bits in any
    /// order. A NaN is passed over (it is never greater), and a zero stays +0.0.
    #[inline(always)]
    pub fn max_of<const M: usize>(&self, n: usize, f: impl Fn(usize) -> [f64; M] + Sync + Send) -> [f64; M] {
        // plain comparisons, the cheapest maximum; from +0.0 no NaN or −0.0 ever enters
        let join = |mut p: [f64; M], q: [f64; M]| {
            for m in 0..M {
                p[m] = if q[m] > p[m] { q[m] } else { p[m] };
            }
            p
        };
        match self.pool_for(n) {
            Some(pool) => pool.install(|| {
                (0..n)
                    .into_par_iter()
                    .with_min_len(MIN_PASS)
                    .map(&f)
                    .reduce(|| [0.0; M], join)
            }),
            None => {
                let mut p = [0.0; M];
                for k in 0..n {
                    p = join(p, f(k));
                }
                p
            }
        }
    }
}

/// One pool per thread count, built on first use and kept (pools are not cheap to start).
fn pool_of(threads: usize) -> &'static rayon::ThreadPool {
    static POOLS: std::sync::Mutex<Vec<(usize, &'static rayon::ThreadPool)>> = std::sync::Mutex::new(Vec::new());
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(&(_, p)) = pools.iter().find(|(t, _)| *t == threads) {
        return p;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|k| format!("wetfoam-pairs-{k}"))
        .build()
        .expect("a thread pool of the requested size");
    let pool: &'static rayon::ThreadPool = Box::leak(Box::new(pool));
    pools.push((threads, pool));
    pool
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-bubble passes on pools of 2 and 3 threads give the serial bits, across the
    /// size where they start to be shared, and make every call even when one fails.
    #[test]
    fn passes_on_threads_give_the_serial_bits() {
        let f = |k: usize| ((k as f64) * 0.37).sin() * 1e3 + 1.0 / (k as f64 + 0.5);
        for n in [1usize, 100, 2 * MIN_PASS - 1, 2 * MIN_PASS, 3 * MIN_PASS + 17, 50_000] {
            let run = |exec: Exec| {
                let mut a = vec![0.0f64; n];
                let mut b = vec![[0.0f64; 2]; n];
                let ok1 = exec.each(&mut a, |k, x| {
                    *x = f(k).sqrt();
                    k != n / 2
                });
                let ok2 = exec.each2(&mut a, &mut b, |k, x, y| {
                    *y = [*x * 3.0, f(k + 1)];
                    true
                });
                let max = exec.max_of(n, |k| [f(k), -f(k), if k == n / 3 { f64::NAN } else { 0.0 }]);
                let mut parts = vec![];
                let banded = exec.bands(n, n, &mut parts, |r, out: &mut Vec<usize>| out.extend(r));
                let joined: Vec<usize> = if banded { parts.concat() } else { (0..n).collect() };
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                (
                    ok1,
                    ok2,
                    bits(&a),
                    b.iter().map(|y| [y[0].to_bits(), y[1].to_bits()]).collect::<Vec<_>>(),
                    max.map(f64::to_bits),
                    joined,
                )
            };
            let serial = run(Exec::with_threads(1));
            assert!(!serial.0 && serial.1, "n = {n}: one call failed, all ran");
            assert_eq!(serial.5, (0..n).collect::<Vec<_>>());
            for threads in [2, 3] {
                assert_eq!(run(Exec::with_threads(threads)), serial, "n = {n} on {threads} threads");
            }
        }
    }
}
