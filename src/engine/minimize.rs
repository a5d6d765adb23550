//! Minimize: bringing a packing at fixed radii to mechanical equilibrium.
//! Two methods: the literature's overdamped relaxation (docs/model.md, "Preparation" step 3) and FIRE 2.0
//! (Guénolé et al., Comput. Mater. Sci. 175, 109584 (2020)) with LAMMPS's `min_style fire`
//! defaults.

use super::energy::{ContactSums, forces, max_force};
use super::foam::Foam;
use super::gather;
use super::partition::{BoxTooSmall, NeighbourList};
use super::simd::Exec;

/// Energy per bubble (in units of F0 R̄) below which a packing counts as fully relaxed
/// with no overlaps left (an unjammed packing never meets a relative criterion).
pub const ZERO_ENERGY_PER_BUBBLE: f64 = 1e-20;

/// One overdamped Euler step dr = dt F / μ0 (μ0 = 1); `force` is scratch. Without `SUMS`
/// the forces come from `gather::forces` on `exec` (the same bits on any thread count).
pub fn overdamped_step<const SUMS: bool>(
    f0: f64,
    foam: &mut Foam,
    list: &mut NeighbourList,
    force: &mut Vec<[f64; 2]>,
    dt: f64,
    exec: Exec,
) -> Result<ContactSums, BoxTooSmall> {
    force.resize(foam.len(), [0.0; 2]);
    list.ensure(&foam.pos, &foam.radius, &foam.bx)?;
    let s = if SUMS {
        forces::<true>(&foam.pos, &foam.radius, &foam.bx, &list.pairs, f0, force)
    } else {
        let (pos, radius, bx) = (&foam.pos, &foam.radius, &foam.bx);
        gather::forces(list.gathered(), exec, pos, radius, bx, &list.pairs, f0, force);
        ContactSums::default()
    };
    for (p, f) in foam.pos.iter_mut().zip(force.iter()) {
        p[0] += dt * f[0];
        p[1] += dt * f[1];
    }
    Ok(s)
}

/// Outcome of a relaxation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RelaxReport {
    pub iterations: usize,
    pub converged: bool,
    pub energy: f64,
    /// Largest residual force divided by the mean contact force (NaN without contacts).
    pub residual: f64,
}

/// Forces and sums at the foam's positions (the list brought up to date first).
fn eval_forces(f0: f64, foam: &Foam, list: &mut NeighbourList, f: &mut [[f64; 2]]) -> Result<ContactSums, BoxTooSmall> {
    list.ensure(&foam.pos, &foam.radius, &foam.bx)?;
    Ok(forces::<true>(&foam.pos, &foam.radius, &foam.bx, &list.pairs, f0, f))
}

/// Residual max|F| / mean contact force, and the sums, at the current configuration.
pub fn residual(
    f0: f64,
    foam: &Foam,
    list: &mut NeighbourList,
    force: &mut Vec<[f64; 2]>,
) -> Result<(f64, ContactSums), BoxTooSmall> {
    force.resize(foam.len(), [0.0; 2]);
    let s = eval_forces(f0, foam, list, force)?;
    Ok((max_force(force) / s.mean_contact_force(), s))
}

/// The literature's criterion: overdamped steps of `dt` until the energy changes by less
/// than `rel` (1e-6) relative over `window` (1000) successive iterations.
/// `on_check` sees the energy at every check (every `window` iterations) and says whether
/// to go on: false ends the relaxation there, not converged.
#[allow(clippy::too_many_arguments)]
pub fn relax_paper(
    f0: f64,
    foam: &mut Foam,
    list: &mut NeighbourList,
    dt: f64,
    rel: f64,
    window: usize,
    max_iter: usize,
    exec: Exec,
    mut on_check: impl FnMut(f64) -> bool,
) -> Result<RelaxReport, BoxTooSmall> {
    let mut force = Vec::new();
    let floor = ZERO_ENERGY_PER_BUBBLE * f0 * f0 * foam.len() as f64;
    let mut prev = f64::INFINITY;
    let mut it = 0;
    let converged = loop {
        let e = overdamped_step::<true>(f0, foam, list, &mut force, dt, exec)?.energy;
        it += 1;
        let go_on = on_check(e);
        if e <= floor || (prev - e).abs() < rel * e {
            break true;
        }
        if it >= max_iter || !go_on {
            break false;
        }
        prev = e;
        for _ in 1..window {
            overdamped_step::<false>(f0, foam, list, &mut force, dt, exec)?;
            it += 1;
        }
    };
    let (res, s) = residual(f0, foam, list, &mut force)?;
    Ok(RelaxReport {
        iterations: it,
        converged,
        energy: s.energy,
        residual: res,
    })
}

/// The relative force tolerance of every relaxation of a prepared or probed state: FIRE stops at
/// max|F| ≤ `FIRE_FTOL` · mean contact force (preparation, and the mechanical backbone).
/// Tighter targets approach the round-off floor of the force sums at N ~ 10³.
pub const FIRE_FTOL: f64 = 1e-10;

/// FIRE 2.0 settings; `Default` gives LAMMPS's documented defaults for `min_style fire`
/// relative to the initial step `dt0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fire {
    pub dt0: f64,
    pub n_delay: usize,
    pub f_inc: f64,
    pub f_dec: f64,
    pub alpha0: f64,
    pub f_alpha: f64,
    /// Δt_max = `dt_max_factor` · dt0.
    pub dt_max_factor: f64,
    /// Δt_min = `dt_min_factor` · dt0.
    pub dt_min_factor: f64,
    /// Stop after this many successive uphill steps (LAMMPS `vdfmax`).
    pub n_neg_max: usize,
    pub max_iter: usize,
    /// Converged when max|F| ≤ ftol · mean contact force.
    pub ftol: f64,
}

impl Default for Fire {
    fn default() -> Self {
        Fire {
            dt0: 0.05,
            n_delay: 20,
            f_inc: 1.1,
            f_dec: 0.5,
            alpha0: 0.25,
            f_alpha: 0.99,
            dt_max_factor: 10.0,
            dt_min_factor: 0.02,
            n_neg_max: 2000,
            max_iter: 2_000_000,
            ftol: 1e-12,
        }
    }
}

/// How often (iterations) `Fire::minimize_until` asks whether to give up.
const STOP_CHECK_EVERY: usize = 16;

/// A relaxation to force balance at fixed radii: it stops when `balanced` holds.
pub trait Relaxation {
    /// `minimize`, giving up (not converged) as soon as `give_up(positions)` says so.
    fn minimize_until(
        &self,
        f0: f64,
        foam: &mut Foam,
        list: &mut NeighbourList,
        give_up: &mut dyn FnMut(&[[f64; 2]]) -> bool,
    ) -> Result<RelaxReport, BoxTooSmall>;

    /// Relax until balanced (or the iteration cap).
    fn minimize(&self, f0: f64, foam: &mut Foam, list: &mut NeighbourList) -> Result<RelaxReport, BoxTooSmall> {
        self.minimize_until(f0, foam, list, &mut |_| false)
    }
}

/// The criterion every relaxation stops at: no overlap left (energy below `floor`), or
/// max|F| ≤ `ftol` × the mean contact force.
fn balanced(f: &[[f64; 2]], s: &ContactSums, floor: f64, ftol: f64) -> bool {
    s.energy <= floor || s.contacts > 0 && max_force(f) <= ftol * s.mean_contact_force()
}

/// FIRE with unit masses, semi-implicit Euler, initial delay and half step back;
/// `give_up` is asked every `STOP_CHECK_EVERY` iterations.
impl Relaxation for Fire {
    fn minimize_until(
        &self,
        f0: f64,
        foam: &mut Foam,
        list: &mut NeighbourList,
        give_up: &mut dyn FnMut(&[[f64; 2]]) -> bool,
    ) -> Result<RelaxReport, BoxTooSmall> {
        let n = foam.len();
        let mut v = vec![[0.0f64; 2]; n];
        let mut f = vec![[0.0f64; 2]; n];
        let (dt_max, dt_min) = (self.dt_max_factor * self.dt0, self.dt_min_factor * self.dt0);
        let (mut dt, mut alpha) = (self.dt0, self.alpha0);
        let (mut n_pos, mut n_neg) = (0usize, 0usize);
        let floor = ZERO_ENERGY_PER_BUBBLE * f0 * f0 * n as f64;
        let mut s = eval_forces(f0, foam, list, &mut f)?;
        let converged_now = |f: &[[f64; 2]], s: &ContactSums| balanced(f, s, floor, self.ftol);
        let mut it = 0;
        let mut converged = converged_now(&f, &s);
        while !converged && it < self.max_iter {
            it += 1;
            let power: f64 = v.iter().zip(&f).map(|(v, f)| v[0] * f[0] + v[1] * f[1]).sum();
            if power > 0.0 {
                n_pos += 1;
                n_neg = 0;
                if n_pos > self.n_delay {
                    dt = (dt * self.f_inc).min(dt_max);
                    alpha *= self.f_alpha;
                }
            } else {
                n_pos = 0;
                n_neg += 1;
                if n_neg > self.n_neg_max {
                    break;
                }
                if it >= self.n_delay && dt * self.f_dec >= dt_min {
                    dt *= self.f_dec;
                    alpha = self.alpha0;
                }
                // half step back
                for (p, v) in foam.pos.iter_mut().zip(&v) {
                    p[0] -= 0.5 * dt * v[0];
                    p[1] -= 0.5 * dt * v[1];
                }
                v.iter_mut().for_each(|x| *x = [0.0; 2]);
            }
            // semi-implicit Euler with FIRE mixing
            for (v, f) in v.iter_mut().zip(&f) {
                v[0] += dt * f[0];
                v[1] += dt * f[1];
            }
            let vnorm = v.iter().map(|x| x[0] * x[0] + x[1] * x[1]).sum::<f64>().sqrt();
            let fnorm = f.iter().map(|x| x[0] * x[0] + x[1] * x[1]).sum::<f64>().sqrt();
            if fnorm > 0.0 {
                let c = alpha * vnorm / fnorm;
                for (v, f) in v.iter_mut().zip(&f) {
                    v[0] = (1.0 - alpha) * v[0] + c * f[0];
                    v[1] = (1.0 - alpha) * v[1] + c * f[1];
                }
            }
            for (p, v) in foam.pos.iter_mut().zip(&v) {
                p[0] += dt * v[0];
                p[1] += dt * v[1];
            }
            s = eval_forces(f0, foam, list, &mut f)?;
            converged = converged_now(&f, &s);
            if !converged && it % STOP_CHECK_EVERY == 0 && give_up(&foam.pos) {
                break;
            }
        }
        Ok(RelaxReport {
            iterations: it,
            converged,
            energy: s.energy,
            residual: max_force(&f) / s.mean_contact_force(),
        })
    }
}

/// Σ a·b over every component, with eight independent partial sums: a single running sum
/// is a chain of dependent additions, and these dot products are most of L-BFGS's own work
/// (measured with `perf record`: 29% of a quasistatic run before, against 49% for the
/// forces). The order is fixed, so the bits are too.
fn dot(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let (a, b) = (a.as_flattened(), b.as_flattened());
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    let mut acc = [0.0f64; 8];
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// Limited-memory BFGS (Nocedal & Wright, Numerical Optimization, Alg. 7.4 and 7.5) on the
/// pair energy at fixed radii, with a backtracking Armijo line search. Stops at the same
/// criterion as `Fire`; where the line search can no longer decrease the energy (round-off
/// near the minimum) it hands over to FIRE from the point reached.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lbfgs {
    /// Stored correction pairs.
    pub memory: usize,
    /// Largest displacement of any bubble in one iteration, × R̄ (keeps a step on the
    /// packing's own scale).
    pub max_move: f64,
    pub max_iter: usize,
    /// Converged when max|F| ≤ ftol · mean contact force.
    pub ftol: f64,
}

impl Default for Lbfgs {
    fn default() -> Self {
        Lbfgs {
            // measured at N = 1000, φ = 0.90, κ = 0 (docs/quasistatic.md): memory 3 is
            // cheaper than 5 or 10, whose two-loop passes cost more than they save
            memory: 3,
            max_move: 0.05,
            max_iter: 2_000_000,
            ftol: 1e-12,
        }
    }
}

/// Iterations count force evaluations; `give_up` is asked after every iteration.
impl Relaxation for Lbfgs {
    fn minimize_until(
        &self,
        f0: f64,
        foam: &mut Foam,
        list: &mut NeighbourList,
        give_up: &mut dyn FnMut(&[[f64; 2]]) -> bool,
    ) -> Result<RelaxReport, BoxTooSmall> {
        let n = foam.len();
        let floor = ZERO_ENERGY_PER_BUBBLE * f0 * f0 * n as f64;
        let mut f = vec![[0.0f64; 2]; n];
        let mut f_new = vec![[0.0f64; 2]; n];
        let mut x_old = vec![[0.0f64; 2]; n];
        let mut dir = vec![[0.0f64; 2]; n];
        let mut history = History::new(self.memory.max(1), n);
        let converged_now = |f: &[[f64; 2]], s: &ContactSums| balanced(f, s, floor, self.ftol);
        let mut s = eval_forces(f0, foam, list, &mut f)?;
        let mut it = 1usize;
        let mut converged = converged_now(&f, &s);
        let mut stalled = false;
        while !converged && it < self.max_iter {
            let slope = history.direction(&f, &mut dir);
            // cap the largest move
            let longest = max_force(&dir);
            let step = if longest > 0.0 {
                (self.max_move * f0 / longest).min(1.0)
            } else {
                1.0
            };
            x_old.copy_from_slice(&foam.pos);
            let Some(s1) = backtrack(f0, foam, list, &x_old, &dir, step, s.energy, slope, &mut f_new, &mut it)? else {
                // no decrease to round-off: back to the last point, FIRE finishes
                foam.pos.copy_from_slice(&x_old);
                stalled = true;
                break;
            };
            history.push(&foam.pos, &x_old, &f, &f_new);
            std::mem::swap(&mut f, &mut f_new);
            s = s1;
            converged = converged_now(&f, &s);
            if !converged && give_up(&foam.pos) {
                break;
            }
        }
        if stalled {
            let fire = Fire {
                ftol: self.ftol,
                max_iter: self.max_iter.saturating_sub(it),
                ..Fire::default()
            };
            let mut r = fire.minimize_until(f0, foam, list, give_up)?;
            r.iterations += it;
            return Ok(r);
        }
        Ok(RelaxReport {
            iterations: it,
            converged,
            energy: s.energy,
            residual: max_force(&f) / s.mean_contact_force(),
        })
    }
}

/// L-BFGS's correction pairs s = Δx, y = Δ∇E = −ΔF with 1/(y·s): a ring of `memory`
/// slots, `len` of them filled, the newest at `head`.
struct History {
    s: Vec<Vec<[f64; 2]>>,
    y: Vec<Vec<[f64; 2]>>,
    rho: Vec<f64>,
    alpha: Vec<f64>,
    head: usize,
    len: usize,
}

impl History {
    fn new(memory: usize, n: usize) -> Self {
        History {
            s: vec![vec![[0.0f64; 2]; n]; memory],
            y: vec![vec![[0.0f64; 2]; n]; memory],
            rho: vec![0.0; memory],
            alpha: vec![0.0; memory],
            head: 0,
            len: 0,
        }
    }

    /// The search direction into `dir` by the two-loop recursion, dir = H F with H the
    /// inverse-Hessian estimate, or steepest descent when that is no descent direction (or
    /// no pair is stored yet); returns the slope F·dir.
    fn direction(&mut self, f: &[[f64; 2]], dir: &mut [[f64; 2]]) -> f64 {
        let m = self.s.len();
        dir.copy_from_slice(f);
        let slot = |k: usize| (self.head + m - k) % m; // k = 0: the newest
        for k in 0..self.len {
            let j = slot(k);
            self.alpha[j] = self.rho[j] * dot(&self.s[j], dir);
            for (d, y) in dir.iter_mut().zip(&self.y[j]) {
                d[0] -= self.alpha[j] * y[0];
                d[1] -= self.alpha[j] * y[1];
            }
        }
        if self.len > 0 {
            let j = slot(0);
            let gamma = 1.0 / (self.rho[j] * dot(&self.y[j], &self.y[j]));
            dir.iter_mut().for_each(|d| *d = [gamma * d[0], gamma * d[1]]);
        }
        for k in (0..self.len).rev() {
            let j = slot(k);
            let beta = self.rho[j] * dot(&self.y[j], dir);
            for (d, s) in dir.iter_mut().zip(&self.s[j]) {
                d[0] += (self.alpha[j] - beta) * s[0];
                d[1] += (self.alpha[j] - beta) * s[1];
            }
        }
        let slope = dot(f, dir);
        if slope <= 0.0 || self.len == 0 {
            self.len = 0;
            dir.copy_from_slice(f);
            return dot(f, dir);
        }
        slope
    }

    /// Store the pair of the step from `x_old` (forces `f`) to `x` (forces `f_new`), into
    /// the next slot; a pair with y·s at round-off is not kept.
    fn push(&mut self, x: &[[f64; 2]], x_old: &[[f64; 2]], f: &[[f64; 2]], f_new: &[[f64; 2]]) {
        let m = self.s.len();
        let j = (self.head + 1) % m;
        let mut sy = 0.0;
        for i in 0..x.len() {
            let sk = [x[i][0] - x_old[i][0], x[i][1] - x_old[i][1]];
            let yk = [f[i][0] - f_new[i][0], f[i][1] - f_new[i][1]];
            sy += sk[0] * yk[0] + sk[1] * yk[1];
            self.s[j][i] = sk;
            self.y[j][i] = yk;
        }
        if sy > 1e-300 {
            (self.head, self.len, self.rho[j]) = (j, (self.len + 1).min(m), 1.0 / sy);
        } else if self.len == m {
            // slot j held the oldest pair, now overwritten: drop it
            self.len -= 1;
        }
    }
}

/// Backtracking Armijo line search from `x_old` along `dir`, starting at `step` and halving
/// up to 30 times: the sums at the accepted point (positions in `foam`, forces in `f_new`),
/// or none when the energy did not decrease; each trial counts in `it`.
#[allow(clippy::too_many_arguments)]
fn backtrack(
    f0: f64,
    foam: &mut Foam,
    list: &mut NeighbourList,
    x_old: &[[f64; 2]],
    dir: &[[f64; 2]],
    mut step: f64,
    e0: f64,
    slope: f64,
    f_new: &mut [[f64; 2]],
    it: &mut usize,
) -> Result<Option<ContactSums>, BoxTooSmall> {
    for _ in 0..30 {
        for ((p, x), d) in foam.pos.iter_mut().zip(x_old).zip(dir) {
            *p = [x[0] + step * d[0], x[1] + step * d[1]];
        }
        let s1 = eval_forces(f0, foam, list, f_new)?;
        *it += 1;
        if s1.energy <= e0 - 1e-4 * step * slope {
            return Ok(Some(s1));
        }
        step *= 0.5;
    }
    Ok(None)
}
