//! `wetfoam bench`: figures for the engine's hot paths, on one core (the engine is serial).

use crate::Exit;
use anyhow::Result;
use clap::Args;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;
use wetfoam::engine::dynamics::Dynamics;
use wetfoam::engine::integrate::Heun;
use wetfoam::engine::minimize::overdamped_step;
use wetfoam::engine::params::ModelParams;
use wetfoam::engine::partition::NeighbourList;
use wetfoam::engine::prepare::{draw_radii, prepare, random_foam};
use wetfoam::engine::removal::remove_vanishing;
use wetfoam::engine::simd::Exec;
use wetfoam::engine::stepper::{OverdampedIntegrator, StepStats};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam bench\n  wetfoam bench --sizes 3000 --skip-preparation\n  wetfoam bench --sizes 100000,1000000 --only-euler --euler-steps 200"
)]
pub struct BenchArgs {
    /// Bubble counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "3000,10000")]
    pub sizes: Vec<usize>,
    /// Euler steps timed per size (after 200 warm-up steps).
    #[arg(long, default_value_t = 2000)]
    pub euler_steps: usize,
    /// Skip the (slow) standard-preparation timing.
    #[arg(long)]
    pub skip_preparation: bool,
    /// Accepted coarsening steps timed per size (after 100 warm-up steps).
    #[arg(long, default_value_t = 1000)]
    pub coarsening_steps: usize,
    /// Measure G*(ω) at 64 frequencies for prepared packings of these sizes instead.
    #[arg(long, value_delimiter = ',')]
    pub mechanics: Option<Vec<usize>>,
    /// Measure only the coarsening step (for profilers).
    #[arg(long)]
    pub only_coarsening: bool,
    /// Measure only the Euler step and the rebuild (no preparation: cheap at 10⁶ bubbles).
    #[arg(long, conflicts_with = "only_coarsening")]
    pub only_euler: bool,
    /// Instead: the cost of one unit of coarsening time t* in both dynamics modes
    /// (overdamped at the default ε_K, quasistatic) at φ = 0.90, κ = 0.1 and φ = 0.875,
    /// κ = 0, for these bubble counts, timed over `--span` after a warm-up of `--warm-up`.
    #[arg(long, value_delimiter = ',', value_name = "SIZES")]
    pub per_t_star: Option<Vec<usize>>,
    /// Coarsening time timed per mode and state with `--per-t-star`.
    #[arg(long, default_value_t = 0.2)]
    pub span: f64,
    /// Coarsening time run in each mode before `--per-t-star` starts timing. The default
    /// times the fresh packing; 10 times the stretch where real runs meet most
    /// rearrangements (docs/quasistatic.md, "Cost").
    #[arg(long, default_value_t = 0.05, value_name = "T_STAR")]
    pub warm_up: f64,
    /// Instead: the pair-force kernel alone on a fixed configuration of these sizes: the
    /// serial scatter over the half list against the gathered kernel on every instruction
    /// set this machine has, in interleaved rounds (best of 7, ratios from one run).
    #[arg(long, value_delimiter = ',', value_name = "SIZES")]
    pub kernels: Option<Vec<usize>>,
    /// Also time the Euler and coarsening steps with the replica on this many threads
    /// (the `threads` parameter; 1 = skip).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Prepare the coarsening benchmark's packing cheaply (compression over 20 time units,
    /// at most 2000 FIRE iterations): the step's cost hardly depends on how well the start
    /// is relaxed, and a full preparation of 10⁶ bubbles takes tens of minutes.
    #[arg(long)]
    pub quick_preparation: bool,
}

/// The largest packing a benchmark builds (about 1 GB of state at 10⁷ bubbles).
const MAX_BENCH_BUBBLES: usize = 10_000_000;

pub fn main(a: BenchArgs) -> Result<Exit> {
    let all = [
        Some(&a.sizes),
        a.mechanics.as_ref(),
        a.per_t_star.as_ref(),
        a.kernels.as_ref(),
    ];
    if let Some(n) = all
        .iter()
        .flatten()
        .flat_map(|v| v.iter())
        .find(|&&n| !(2..=MAX_BENCH_BUBBLES).contains(&n))
    {
        anyhow::bail!("bench size {n}: expected 2 to {MAX_BENCH_BUBBLES} bubbles");
    }
    if !(a.span.is_finite() && a.span > 0.0) {
        anyhow::bail!("--span {}: expected a finite t* > 0", a.span);
    }
    if !(a.warm_up.is_finite() && a.warm_up > 0.0) {
        anyhow::bail!("--warm-up {}: expected a finite t* > 0", a.warm_up);
    }
    if let Some(sizes) = &a.mechanics {
        return mechanics(sizes);
    }
    if let Some(sizes) = &a.per_t_star {
        return per_t_star(sizes, a.span, a.warm_up);
    }
    if let Some(sizes) = &a.kernels {
        return kernels(sizes);
    }
    wetfoam::outln!("wetfoam bench (one core; φ = 0.90)");
    for &n in &a.sizes {
        if !a.only_coarsening {
            euler(n, a.euler_steps, 1)?;
            if a.threads > 1 {
                euler(n, a.euler_steps, a.threads)?;
            }
            rebuild(n)?;
        }
        if !a.only_euler {
            let time_paper = !a.skip_preparation && !a.only_coarsening && !a.quick_preparation;
            coarsening(n, a.coarsening_steps, time_paper, a.threads, a.quick_preparation)?;
        }
        if let Some(kb) = peak_resident_kb() {
            wetfoam::outln!(
                "N = {n:>6}  peak resident memory so far:       {:>8.1} MB ({:.0} bytes per bubble of this size; sizes run in the order given)",
                kb as f64 / 1024.0,
                kb as f64 * 1024.0 / n as f64
            );
        }
    }
    Ok(Exit::Success)
}

/// The process's peak resident set (VmHWM of /proc/self/status, Linux), in kB.
fn peak_resident_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The reference workload: Gaussian radii mean 1 sd 0.21, random positions at φ = 0.90,
/// overdamped Euler steps of dt = 0.05 of the harmonic force (F0 = 1).
fn euler(n: usize, steps: usize, threads: usize) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let radius = draw_radii(&mut rng, n, 1.0, 0.21);
    let mut foam = random_foam(&mut rng, radius, 0.90);
    let mut list = NeighbourList::new(0.3);
    let mut force = Vec::new();
    let exec = Exec::with_threads(threads);
    list.set_gathered(exec.vectorised);
    for _ in 0..200 {
        overdamped_step::<false>(1.0, &mut foam, &mut list, &mut force, 0.05, exec)?;
    }
    let b0 = list.builds;
    let t = Instant::now();
    for _ in 0..steps {
        overdamped_step::<false>(1.0, &mut foam, &mut list, &mut force, 0.05, exec)?;
    }
    let s = t.elapsed().as_secs_f64();
    if threads > 1 {
        // a label without "Euler step": scripts that read the one-core line keep finding one
        wetfoam::outln!(
            "N = {n:>6}  Euler, {threads} threads (vectorised):   {:>8.1} ns/bubble-step   ({} path)",
            s * 1e9 / (steps as f64 * n as f64),
            exec.path.name()
        );
        return Ok(());
    }
    wetfoam::outln!(
        "N = {n:>6}  Euler step (harmonic, dt 0.05):   {:>8.1} ns/bubble-step   ({} rebuilds in {steps} steps, {:.1} pairs/bubble listed)",
        s * 1e9 / (steps as f64 * n as f64),
        list.builds - b0,
        list.pairs.len() as f64 / n as f64
    );
    Ok(())
}

/// The force kernels alone, interleaved so that a noisy machine slows them alike.
fn kernels(sizes: &[usize]) -> Result<Exit> {
    use wetfoam::engine::energy::forces;
    use wetfoam::engine::gather;
    use wetfoam::engine::simd::SimdPath as Path;
    wetfoam::outln!("wetfoam bench --kernels (pair forces on a fixed configuration, φ = 0.90; best of 7 rounds)");
    for &n in sizes {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let radius = draw_radii(&mut rng, n, 1.0, 0.21);
        let mut foam = random_foam(&mut rng, radius, 0.90);
        let mut list = NeighbourList::new(0.3);
        let mut force = Vec::new();
        for _ in 0..200 {
            overdamped_step::<false>(1.0, &mut foam, &mut list, &mut force, 0.05, Exec::with_threads(1))?;
        }
        list.set_gathered(true);
        list.build(&foam.pos, &foam.radius, &foam.bx)?;
        let reps = (20_000_000 / n).clamp(5, 2000);
        let mut kinds: Vec<(String, Option<Exec>)> = vec![("scatter, half list (serial reference)".into(), None)];
        for path in Path::available() {
            kinds.push((
                format!("gathered, {}", path.name()),
                Some(Exec {
                    vectorised: true,
                    path,
                    ..Exec::with_threads(1)
                }),
            ));
        }
        let best = Path::available().last().copied().unwrap_or(Path::Scalar);
        kinds.push((
            format!("gathered, {}, 2 threads", best.name()),
            Some(Exec {
                path: best,
                ..Exec::with_threads(2)
            }),
        ));
        let mut t_best = vec![f64::INFINITY; kinds.len()];
        for _ in 0..7 {
            for (k, (_, exec)) in kinds.iter().enumerate() {
                let t = Instant::now();
                {
                    for _ in 0..reps {
                        match exec {
                            None => {
                                forces::<false>(&foam.pos, &foam.radius, &foam.bx, &list.pairs, 1.0, &mut force);
                            }
                            Some(e) => gather::forces(
                                list.gathered(),
                                *e,
                                &foam.pos,
                                &foam.radius,
                                &foam.bx,
                                &list.pairs,
                                1.0,
                                &mut force,
                            ),
                        }
                    }
                }
                t_best[k] = t_best[k].min(t.elapsed().as_secs_f64());
            }
        }
        for ((name, _), t) in kinds.iter().zip(&t_best) {
            wetfoam::outln!(
                "N = {n:>7}  force kernel, {name:<40} {:>7.2} ns/bubble   ({:.2}× the scatter)",
                t * 1e9 / (reps * n) as f64,
                t_best[0] / t
            );
        }
        wetfoam::outln!(
            "N = {n:>7}  gathered table: {:.2} slots per bubble ({:.2} listed pairs; padding {:.0}%)",
            list.gathered().slots() as f64 / n as f64,
            list.pairs.len() as f64 / n as f64,
            100.0 * (1.0 - 2.0 * list.pairs.len() as f64 / list.gathered().slots() as f64)
        );
    }
    Ok(Exit::Success)
}

fn rebuild(n: usize) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(43);
    let radius = draw_radii(&mut rng, n, 1.0, 0.21);
    let foam = random_foam(&mut rng, radius, 0.90);
    let mut list = NeighbourList::new(0.3);
    let reps = 50;
    let t = Instant::now();
    for _ in 0..reps {
        list.build(&foam.pos, &foam.radius, &foam.bx)?;
    }
    let s = t.elapsed().as_secs_f64();
    wetfoam::outln!(
        "N = {n:>6}  neighbour rebuild:                 {:>8.1} ns/bubble      ({:.3} ms per build)",
        s * 1e9 / (reps * n) as f64,
        s * 1e3 / reps as f64
    );
    Ok(())
}

/// Seconds of `steps` accepted Heun steps after 100 untimed ones, with the stepper's counts
/// over the timed steps only, the final state and its list.
fn timed_heun(
    p: &ModelParams,
    dy: &Dynamics,
    mut foam: wetfoam::engine::foam::Foam,
    steps: usize,
) -> Result<(f64, StepStats, wetfoam::engine::foam::Foam, NeighbourList)> {
    let mut list = NeighbourList::new(p.skin_length());
    list.set_exec(dy.exec);
    let mut heun = Heun::new(p.relax_dt, p.tol);
    let mut map = Vec::new();
    let mut step = |foam: &mut wetfoam::engine::foam::Foam, heun: &mut Heun, list: &mut NeighbourList| -> Result<()> {
        heun.advance(dy, foam, list, f64::INFINITY)?;
        if remove_vanishing(foam, p.removal, p.removal_threshold, &mut map) > 0 {
            list.follow_removal(&map);
        }
        Ok(())
    };
    for _ in 0..100 {
        step(&mut foam, &mut heun, &mut list)?;
    }
    let a0 = heun.stats;
    let t = Instant::now();
    for _ in 0..steps {
        step(&mut foam, &mut heun, &mut list)?;
    }
    Ok((t.elapsed().as_secs_f64(), heun.stats.since(&a0), foam, list))
}

/// What a timed stretch of RKC2 steps did (counts over the timed steps only).
struct RkcRun {
    stats: StepStats,
    evaluations: u64,
    builds: u64,
    foam: wetfoam::engine::foam::Foam,
}

/// `steps` accepted RKC2 steps timed after a warm-up of a tenth of them (at least 5).
fn timed_rkc(
    p: &ModelParams,
    dy: &Dynamics,
    mut foam: wetfoam::engine::foam::Foam,
    steps: usize,
) -> Result<(f64, RkcRun)> {
    let mut list = NeighbourList::new(p.skin_length());
    list.set_exec(dy.exec);
    let mut rkc = wetfoam::engine::rkc::Rkc::new(p.relax_dt, p.tol);
    let mut map = Vec::new();
    let mut step = |foam: &mut wetfoam::engine::foam::Foam,
                    rkc: &mut wetfoam::engine::rkc::Rkc,
                    list: &mut NeighbourList|
     -> Result<()> {
        rkc.advance(dy, foam, list, f64::INFINITY)?;
        if remove_vanishing(foam, p.removal, p.removal_threshold, &mut map) > 0 {
            list.follow_removal(&map);
        }
        Ok(())
    };
    for _ in 0..(steps / 10).max(5) {
        step(&mut foam, &mut rkc, &mut list)?;
    }
    let (a0, e0, b0) = (rkc.stats, rkc.evaluations, list.builds);
    let t = Instant::now();
    for _ in 0..steps {
        step(&mut foam, &mut rkc, &mut list)?;
    }
    let s = t.elapsed().as_secs_f64();
    let run = RkcRun {
        stats: rkc.stats.since(&a0),
        evaluations: rkc.evaluations - e0,
        builds: list.builds - b0,
        foam,
    };
    Ok((s, run))
}

/// Accepted coarsening steps (films + continuous phase, Heun) on a prepared packing.
fn coarsening(n: usize, steps: usize, time_preparation: bool, threads: usize, quick: bool) -> Result<()> {
    let full = ModelParams::default();
    let p = ModelParams {
        n,
        phi: 0.90,
        kappa: 0.1,
        seed: 5,
        relax: wetfoam::engine::params::Relax::Fire,
        compress_time: if quick { 20.0 } else { full.compress_time },
        relax_max_iter: if quick { 2000 } else { full.relax_max_iter },
        ..full
    };
    let t = Instant::now();
    let (foam, prep) = prepare(&p)?;
    let fire_s = t.elapsed().as_secs_f64();
    if time_preparation {
        let q = ModelParams {
            relax: wetfoam::engine::params::Relax::Paper,
            ..p.clone()
        };
        let t = Instant::now();
        let (_, prep_paper) = prepare(&q)?;
        wetfoam::outln!(
            "N = {n:>6}  standard preparation (paper):      {:>8.2} s ({} relaxation iterations)",
            t.elapsed().as_secs_f64(),
            prep_paper.relax.iterations
        );
    }
    wetfoam::outln!(
        "N = {n:>6}  preparation with FIRE:             {:>8.2} s ({} FIRE iterations{})",
        fire_s,
        prep.relax.iterations,
        if quick { ", --quick-preparation" } else { "" }
    );
    let dy = Dynamics::from_params(&p);
    let prepared = foam.clone();
    let (s, stats, foam_1, mut list) = timed_heun(&p, &dy, prepared.clone(), steps)?;
    let rej = stats.rejected_error + stats.rejected_volume;
    let mean_dt = stats.dt_sum / steps as f64;
    wetfoam::outln!(
        "N = {n:>6}  coarsening step (Heun, films+CP):  {:>8.1} ns/bubble-step   ({rej} rejections in {steps} accepted, mean dt {mean_dt:.3})",
        s * 1e9 / (steps * n) as f64,
    );
    if threads > 1 {
        // the same steps from the same packing with the replica on several threads: the
        // same bits, so the same steps
        let dy_t = Dynamics {
            exec: Exec::with_threads(threads),
            ..dy
        };
        let (s_t, _, foam_t, _) = timed_heun(&p, &dy_t, prepared.clone(), steps)?;
        let same = foam_t.pos == foam_1.pos && foam_t.radius == foam_1.radius;
        wetfoam::outln!(
            "N = {n:>6}  coarsening, {threads} threads (vectorised): {:>8.1} ns/bubble-step   ({:.2}× one core; final state {} one core's)",
            s_t * 1e9 / (steps * n) as f64,
            s / s_t,
            if same { "bit-identical to" } else { "DIFFERENT from" }
        );
    }
    let foam = foam_1;
    // what bounds the step: Heun's real stability interval is [−2, 0] in dt·λ, so a step
    // near 2/λ_max of the stiffest mechanical mode is stability-bound, one well below it
    // accuracy-bound
    list.build(&foam.pos, &foam.radius, &foam.bx)?;
    let (lambda, it) =
        wetfoam::engine::energy::largest_curvature(&foam.pos, &foam.radius, &foam.bx, &list.pairs, dy.f0, 5000, 1e-6);
    let limit = wetfoam::engine::integrate::HEUN_REAL_STABILITY / lambda;
    wetfoam::outln!(
        "N = {n:>6}  step bound: mean dt / Heun stability limit 2/λ_max = {mean_dt:.3} / {limit:.3} = {:.2} ({}; λ_max = {lambda:.3} after {it} power iterations)",
        mean_dt / limit,
        if mean_dt > 0.5 * limit {
            "stability-bound: a stabilised method would take longer steps"
        } else {
            "accuracy-bound"
        }
    );
    wetfoam::outln!(
        "N = {n:>6}  steps per unit t*:                 {:>8.0} at ε_K = {:.3e} (seconds per unit t*: {:.3})",
        1.0 / (mean_dt * p.eps_k),
        p.eps_k,
        s / steps as f64 / (mean_dt * p.eps_k)
    );
    let heun_per_t = s / steps as f64 / (mean_dt * p.eps_k);
    // the same packing and steps by the stabilised RKC2 (`integrator = "rkc"`, the default)
    let rkc_steps = (steps / 10).max(20);
    let (s, run) = timed_rkc(&p, &dy, prepared.clone(), rkc_steps)?;
    let mean_dt = run.stats.dt_sum / rkc_steps as f64;
    let per_t = s / rkc_steps as f64 / (mean_dt * p.eps_k);
    wetfoam::outln!(
        "N = {n:>6}  coarsening step (RKC2, films+CP):  {:>8.1} ns/bubble-step   ({} rejections in {rkc_steps} accepted, mean dt {mean_dt:.3}, {:.1} rate evaluations per step, {} list rebuilds)",
        s * 1e9 / (rkc_steps * n) as f64,
        run.stats.rejected(),
        run.evaluations as f64 / rkc_steps as f64,
        run.builds
    );
    wetfoam::outln!(
        "N = {n:>6}  steps per unit t* (RKC2):          {:>8.0} at ε_K = {:.3e} (seconds per unit t*: {per_t:.3}, {:.2}× fewer than Heun)",
        1.0 / (mean_dt * p.eps_k),
        p.eps_k,
        heun_per_t / per_t
    );
    if threads > 1 {
        let dy_t = Dynamics {
            exec: Exec::with_threads(threads),
            ..dy
        };
        let (s_t, run_t) = timed_rkc(&p, &dy_t, prepared, rkc_steps)?;
        let same = run_t.foam.pos == run.foam.pos && run_t.foam.radius == run.foam.radius;
        wetfoam::outln!(
            "N = {n:>6}  RKC2, {threads} threads (vectorised):       {:>8.1} ns/bubble-step   ({:.2}× one core; final state {} one core's)",
            s_t * 1e9 / (rkc_steps * n) as f64,
            s / s_t,
            if same { "bit-identical to" } else { "DIFFERENT from" }
        );
    }
    Ok(())
}

/// Seconds, accepted steps and relaxation iterations per unit t* in both dynamics modes,
/// from one FIRE-prepared packing per state, after the same warm-up (`warm_up` in t*).
fn per_t_star(sizes: &[usize], span: f64, warm_up: f64) -> Result<Exit> {
    use wetfoam::engine::observe::Schedule;
    use wetfoam::engine::params::DynamicsMode;
    use wetfoam::engine::run::{Coarsening, Control, Outcome};
    wetfoam::outln!(
        "wetfoam bench --per-t-star (one core; FIRE-prepared packings; overdamped by Heun; warm-up t* = {warm_up}, timed over t* = {span})"
    );
    wetfoam::outln!(
        "state               N  mode                      s per t*  steps per t*  relax it. per step  ratio"
    );
    // stops at 0, at the warm-up's end and at the end: the last sample's step statistics
    // are those of the timed stretch
    let schedule = Schedule {
        n_log: 1,
        t_first: warm_up,
        distribution_times: vec![],
        snapshot_times: vec![],
        final_state: false,
        ..Schedule::default()
    };
    for &n in sizes {
        for (phi, kappa) in [(0.90, 0.1), (0.875, 0.0)] {
            let base = ModelParams {
                n,
                phi,
                kappa,
                seed: 5,
                n_min: 2,
                t_end: warm_up + span,
                relax: wetfoam::engine::params::Relax::Fire,
                // the overdamped line is Heun's: the quasistatic cost ratio of the planner
                // (and docs/quasistatic.md's figures) is measured against it
                integrator: wetfoam::engine::params::Integrator::Heun,
                ..ModelParams::default()
            };
            let (foam, _) = prepare(&base)?;
            let mut first = f64::NAN;
            for mode in [DynamicsMode::Overdamped, DynamicsMode::Quasistatic] {
                let p = ModelParams {
                    dynamics: mode,
                    ..base.clone()
                };
                let mut warm = |c: &Coarsening| {
                    if c.t_star(&p) >= warm_up {
                        Control::Suspend
                    } else {
                        Control::Continue
                    }
                };
                let c = match Coarsening::new(&p, foam.clone(), None).advance(&p, &schedule, &mut |_| {}, &mut warm) {
                    Outcome::Suspended(c) => *c,
                    Outcome::Finished(out) => anyhow::bail!("the warm-up ended the run: {:?}", out.end),
                    Outcome::Interrupted => unreachable!("a prepared foam is not prepared again"),
                };
                let t0 = c.t_star(&p);
                let started = Instant::now();
                let out = match c.advance(&p, &schedule, &mut |_| {}, &mut |_| Control::Continue) {
                    Outcome::Finished(out) => out,
                    Outcome::Suspended(_) | Outcome::Interrupted => unreachable!("a hook that never suspends"),
                };
                let secs = started.elapsed().as_secs_f64();
                let dt = out.t_star_final - t0;
                // the statistics of the whole run less those of the warm-up
                let (steps, relax) = warm_up_excluded(&out.samples, t0);
                let per = secs / dt;
                if first.is_nan() {
                    first = per;
                }
                wetfoam::outln!(
                    "φ = {phi:<5} κ = {kappa:<4} {n:>6}  {:<24} {per:>9.2}  {:>12.0}  {:>18.0}  {:>5.2}",
                    match mode {
                        DynamicsMode::Overdamped => format!("overdamped ε_K = {:.3e}", p.eps_k),
                        DynamicsMode::Quasistatic => format!("quasistatic tol {:.0e}", p.force_tol),
                    },
                    steps as f64 / dt,
                    relax as f64 / (steps.max(1)) as f64,
                    per / first
                );
            }
        }
    }
    Ok(Exit::Success)
}

/// Accepted steps and relaxation iterations recorded after t* = `t0` (each sample carries
/// the statistics since the previous one).
fn warm_up_excluded(samples: &[wetfoam::engine::observe::Sample], t0: f64) -> (u64, u64) {
    samples
        .iter()
        .filter(|s| s.t_star > t0)
        .fold((0, 0), |(a, r), s| (a + s.steps.accepted, r + s.steps.relax_iterations))
}

/// G*(ω) at 64 frequencies (contact damping, sparse Schur complement) on FIRE-prepared
/// packings at φ = 0.90, and the dense mode sums for the smallest.
fn mechanics(sizes: &[usize]) -> Result<Exit> {
    use wetfoam::mechanics::backbone::Backbone;
    use wetfoam::mechanics::matrices::{Damping, damping, stiffness};
    use wetfoam::mechanics::modes::Modes;
    use wetfoam::mechanics::modulus::{complex_modulus, log_grid};
    wetfoam::outln!("wetfoam bench --mechanics (one core; φ = 0.90, contact damping, 64 frequencies)");
    let omegas = log_grid(1e-5, 1e2, 64);
    for (k, &n) in sizes.iter().enumerate() {
        let p = ModelParams {
            n,
            phi: 0.90,
            seed: 9,
            relax: wetfoam::engine::params::Relax::Fire,
            ..ModelParams::default()
        };
        let (foam, _) = prepare(&p)?;
        let (bb, _) = Backbone::of(
            &foam,
            p.mean_radius,
            p.skin_length(),
            p.contact_tol,
            wetfoam::engine::minimize::FIRE_FTOL,
        )?;
        let t = Instant::now();
        let kk = stiffness(&bb);
        let d = Damping::contact(1.0);
        let b = damping(&bb, d);
        let t_asm = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let g = complex_modulus(&kk, &b, d, bb.volume, &omegas)?;
        let t_sparse = t.elapsed().as_secs_f64();
        wetfoam::outln!(
            "N = {n:>6} (backbone {:>6}): assembly {:.3} s, sparse G*(ω) at 64 ω {:.3} s ({:.1} ms per ω)",
            bb.len(),
            t_asm,
            t_sparse,
            t_sparse * 1e3 / 64.0
        );
        if k == 0 {
            let t = Instant::now();
            let modes = Modes::new(&kk, &b, d, bb.volume).map_err(anyhow::Error::msg)?;
            let gd: Vec<_> = omegas.iter().map(|&w| modes.modulus(w)).collect();
            let t_dense = t.elapsed().as_secs_f64();
            let dev = g
                .iter()
                .zip(&gd)
                .map(|(a, b)| (a - b).norm() / a.norm())
                .fold(0.0, f64::max);
            wetfoam::outln!(
                "               dense eigenproblem + 64 mode sums {t_dense:.3} s ({:.0}x the sparse solve; max relative difference {dev:.1e})",
                t_dense / t_sparse
            );
        }
    }
    Ok(Exit::Success)
}
