//! How the pair sums run: the instruction set of the vectorised kernels and the threads
//! that share them. Neither changes a result (the kernels in `gather` give the same bits on
//! every path and thread count); the binary chooses, the engine is told.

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
