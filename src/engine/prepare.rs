//! The preparation protocol (docs/model.md, "Preparation"): random placement at φ = 0.45, compression at
//! constant velocity with radii fixed, relaxation to mechanical equilibrium.

use super::foam::{Foam, volume_of};
use super::minimize::{Fire, RelaxReport, Relaxation, overdamped_step, relax_paper};
use super::params::{ModelParams, Relax};
use super::partition::{BoxTooSmall, NeighbourList};
use super::simd::Exec;
use super::space::PeriodicBox;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Radii Gaussian with mean R̄ and sd `polydispersity` · R̄, non-positive draws redrawn.
pub fn draw_radii(rng: &mut ChaCha8Rng, n: usize, mean: f64, polydispersity: f64) -> Vec<f64> {
    let normal = Normal::new(mean, polydispersity * mean).expect("validated parameters");
    (0..n)
        .map(|_| {
            loop {
                let r: f64 = normal.sample(rng);
                if r > 0.0 {
                    break r;
                }
            }
        })
        .collect()
}

/// Bubbles placed uniformly at random in a square box sized for gas fraction `phi`.
pub fn random_foam(rng: &mut ChaCha8Rng, radius: Vec<f64>, phi: f64) -> Foam {
    let total: f64 = radius.iter().map(|&r| volume_of(r)).sum();
    let l = (total / phi).sqrt();
    let bx = PeriodicBox::square(l);
    let mut pos: Vec<[f64; 2]> = (0..radius.len())
        .map(|_| [rng.random_range(0.0..l), rng.random_range(0.0..l)])
        .collect();
    // the points in Morton order: bubbles close in space are close in memory for the whole
    // run (a jammed foam hardly rearranges), which keeps the pair loops in cache at large N.
    // The radii are iid draws, so which point takes which radius changes no distribution.
    pos.sort_by_key(|&p| bx.morton_key(p));
    Foam::new(bx, pos, radius)
}

/// Shrink the box from its size to the one of gas fraction `phi` at constant velocity over
/// `duration` (mechanical time), rescaling positions affinely and taking overdamped steps
/// of `dt` with fixed radii. Returns the number of steps.
pub fn compress(
    f0: f64,
    foam: &mut Foam,
    list: &mut NeighbourList,
    phi: f64,
    duration: f64,
    dt: f64,
    exec: Exec,
) -> Result<usize, BoxTooSmall> {
    let steps = compress_until(f0, foam, list, phi, duration, dt, exec, &mut || false)?;
    Ok(steps.expect("a compression never asked to stop"))
}

/// How often (steps or iterations) the preparation asks whether to stop.
const STOP_CHECK_EVERY: usize = 64;

/// `compress`, asking `stop` every `STOP_CHECK_EVERY` steps: None when it said stop.
#[allow(clippy::too_many_arguments)]
fn compress_until(
    f0: f64,
    foam: &mut Foam,
    list: &mut NeighbourList,
    phi: f64,
    duration: f64,
    dt: f64,
    exec: Exec,
    stop: &mut dyn FnMut() -> bool,
) -> Result<Option<usize>, BoxTooSmall> {
    let l0 = foam.bx.lx;
    let l1 = (foam.total_volume() / phi).sqrt();
    let steps = (duration / dt).ceil() as usize;
    let rescale = |foam: &mut Foam, l: f64| {
        let s = l / foam.bx.lx;
        foam.pos.iter_mut().for_each(|p| *p = [p[0] * s, p[1] * s]);
        foam.bx = PeriodicBox::square(l);
    };
    if steps == 0 {
        rescale(foam, l1);
        return Ok(Some(0));
    }
    let mut force = Vec::new();
    for k in 1..=steps {
        if k % STOP_CHECK_EVERY == 0 && stop() {
            return Ok(None);
        }
        rescale(foam, l0 + (l1 - l0) * (k as f64 / steps as f64));
        overdamped_step::<false>(f0, foam, list, &mut force, dt, exec)?;
    }
    Ok(Some(steps))
}

/// A monodisperse triangular crystal of `nx` × `ny` bubbles (ny even) with nearest-neighbour
/// spacing `a`, filling its periodic box exactly: the ordered reference packing.
pub fn triangular_lattice(nx: usize, ny: usize, a: f64, radius: f64) -> Foam {
    let h = a * 3f64.sqrt() / 2.0;
    let bx = PeriodicBox {
        lx: nx as f64 * a,
        ly: ny as f64 * h,
    };
    let pos = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| [(i as f64 + 0.5 * (j % 2) as f64) * a, j as f64 * h]))
        .collect();
    Foam::new(bx, pos, vec![radius; nx * ny])
}

/// What the preparation did.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Preparation {
    pub compress_steps: usize,
    pub relax: RelaxReport,
}

/// Why a preparation did not give a packing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrepareError {
    #[error("neighbour list: {0}")]
    Box(#[from] BoxTooSmall),
    #[error("wall-time budget of {limit} s exhausted while preparing the packing (compression and relaxation)")]
    WallTime { limit: f64 },
    /// The caller asked it to stop (a signal); nothing is kept, a rerun prepares again.
    #[error("stopped while preparing the packing")]
    Stopped,
}

/// Run the whole protocol for these parameters (its own ChaCha8 stream from `seed`),
/// within `wall_time_limit` (when set).
pub fn prepare(p: &ModelParams) -> Result<(Foam, Preparation), PrepareError> {
    prepare_until(p, &|| false)
}

/// `prepare`, asking `stopped` every few steps of the compression and the relaxation; a
/// preparation that has run past `wall_time_limit` (when set) ends the same way, so that
/// neither a signal nor the budget waits for a preparation of hours.
pub fn prepare_until(p: &ModelParams, stopped: &dyn Fn() -> bool) -> Result<(Foam, Preparation), PrepareError> {
    let started = std::time::Instant::now();
    let over_budget = || p.wall_time_limit > 0.0 && started.elapsed().as_secs_f64() > p.wall_time_limit;
    let why = || {
        if stopped() {
            PrepareError::Stopped
        } else {
            PrepareError::WallTime {
                limit: p.wall_time_limit,
            }
        }
    };
    let mut stop = || stopped() || over_budget();
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let radius = draw_radii(&mut rng, p.n, p.mean_radius, p.polydispersity);
    let mut foam = random_foam(&mut rng, radius, p.phi_initial);
    let mut list = NeighbourList::new(p.skin_length());
    let f0 = p.mean_radius;
    let exec = Exec::with_threads(p.threads);
    list.set_exec(exec);
    let Some(compress_steps) = compress_until(
        f0,
        &mut foam,
        &mut list,
        p.phi,
        p.compress_time,
        p.relax_dt,
        exec,
        &mut stop,
    )?
    else {
        return Err(why());
    };
    let relax = match p.relax {
        Relax::Paper => relax_paper(
            f0,
            &mut foam,
            &mut list,
            p.relax_dt,
            1e-6,
            1000,
            p.relax_max_iter,
            exec,
            |_| !stop(),
        )?,
        // FIRE stops at max|F| ≤ 1e-10 · mean contact force here: tighter targets approach
        // round-off for large packings (the tests drive it to 1e-12 on small ones).
        Relax::Fire => Fire {
            max_iter: p.relax_max_iter,
            ftol: super::minimize::FIRE_FTOL,
            ..Fire::default()
        }
        .minimize_until(f0, &mut foam, &mut list, &mut |_| stop())?,
    };
    if !relax.converged && stop() {
        return Err(why());
    }
    Ok((foam, Preparation { compress_steps, relax }))
}
