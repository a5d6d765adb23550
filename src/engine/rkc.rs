//! Simulate: a stabilised explicit second-order integrator for the overdamped dynamics,
//! Runge–Kutta–Chebyshev (RKC2: Sommeijer, Shampine and Verwer 1997, damping ε = 2/13).
//!
//! Why: overdamped dynamics is a gradient flow whose Jacobian has a real spectrum down to
//! −λ_max, the stiffest curvature of the packing. Heun's real stability interval is
//! [−2, 0], so its step sits at 2/λ_max (`wetfoam bench` prints the ratio: 1.00 on the
//! benchmark packing) whatever the tolerance. An s-stage RKC2 step is stable for
//! h λ_max ≤ β(s) ≈ 0.65 (s² − 1): s evaluations buy a step ~s²/3 times longer than Heun's
//! two, so the cost per unit time falls as ~1/s until accuracy, not stability, bounds h.
//!
//! The step: Y0 = y, Y1 = Y0 + μ̃1 h F(Y0), Y_j = (1 − μ_j − ν_j) Y0 + μ_j Y_{j−1} +
//! ν_j Y_{j−2} + μ̃_j h F(Y_{j−1}) + γ̃_j h F(Y0) for j = 2..s, y_next = Y_s, with the
//! coefficients of the shifted Chebyshev polynomials (`Coefficients`). Every stage is an
//! affine combination of states and rates, so the total volume stays a linear invariant.
//! Error estimate (ibid.): E = (12 (y − y_next) + 6 h (F(y) + F(y_next))) / 15, its
//! max-norm over every position component and every radius (as R = √(V/π) moves with V:
//! E_R = E_V / (2πR)) against `tol`, the same absolute tolerance as Heun's. A step whose
//! stage makes a volume ≤ 0 is rejected and halved. λ_max is re-estimated by power
//! iteration (`energy::largest_curvature`, from a fixed start: deterministic, and the same
//! after a resume) every `RESTIMATE` accepted steps and whenever bubbles were removed.

use super::dynamics::{Dynamics, RatesScratch};
use super::energy::largest_curvature;
use super::foam::{Foam, radius_of};
use super::integrate::DT_FLOOR;
use super::params::Integrator;
use super::partition::NeighbourList;
use super::stepper::{OverdampedIntegrator, StepError, StepStats};

/// Damping of the Chebyshev polynomial: widens the strip of damped modes around the real
/// axis at a small cost in stability length (the published choice).
const EPS: f64 = 2.0 / 13.0;
/// Safety factor on λ_max (the estimate is a lower bound that converges from below).
const SAFETY: f64 = 1.25;
/// The most stages a step may use (β(64) ≈ 2650).
pub const MAX_STAGES: usize = 64;
/// Accepted steps between two estimates of λ_max, and the estimate's relative tolerance
/// (SAFETY covers far more than it leaves).
const RESTIMATE: u64 = 100;
const LAMBDA_TOL: f64 = 1e-3;

/// The recurrence coefficients of an s-stage RKC2 step and its stability length β(s).
#[derive(Clone, Debug, PartialEq)]
pub struct Coefficients {
    pub s: usize,
    pub mu_t1: f64,
    /// (μ_j, ν_j, μ̃_j, γ̃_j) for j = 2..=s, at index j − 2.
    pub stages: Vec<(f64, f64, f64, f64)>,
    pub beta: f64,
}

impl Coefficients {
    pub fn new(s: usize) -> Coefficients {
        assert!(s >= 2, "RKC2 needs at least two stages");
        let w0 = 1.0 + EPS / (s * s) as f64;
        // T_j(w0), T_j'(w0), T_j''(w0)
        let (mut t, mut dt, mut ddt) = (vec![1.0, w0], vec![0.0, 1.0], vec![0.0, 0.0]);
        for j in 2..=s {
            t.push(2.0 * w0 * t[j - 1] - t[j - 2]);
            dt.push(2.0 * t[j - 1] + 2.0 * w0 * dt[j - 1] - dt[j - 2]);
            ddt.push(4.0 * dt[j - 1] + 2.0 * w0 * ddt[j - 1] - ddt[j - 2]);
        }
        let w1 = dt[s] / ddt[s];
        let b = |j: usize| {
            let j = j.max(2);
            ddt[j] / (dt[j] * dt[j])
        };
        let a = |j: usize| 1.0 - b(j) * t[j];
        let stages = (2..=s)
            .map(|j| {
                let mu = 2.0 * w0 * b(j) / b(j - 1);
                let nu = -b(j) / b(j - 2);
                let mu_t = 2.0 * w1 * b(j) / b(j - 1);
                (mu, nu, mu_t, -a(j - 1) * mu_t)
            })
            .collect();
        Coefficients {
            s,
            mu_t1: b(1) * w1,
            stages,
            beta: (w0 + 1.0) * ddt[s] / dt[s],
        }
    }
}

/// The RKC2 integrator with its workspace; no allocation once sized. Serialized without the
/// workspace (every step overwrites it before reading) but with λ_max's schedule, so that a
/// resumed run steps exactly as an uninterrupted one.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Rkc {
    /// Proposed next step (mechanical time).
    pub dt: f64,
    pub tol: f64,
    pub stats: StepStats,
    /// Rate evaluations of all steps, accepted or not.
    pub evaluations: u64,
    /// λ_max × SAFETY as last estimated, and the bubble count and accepted-step count then.
    lambda: f64,
    lambda_n: usize,
    lambda_at: u64,
    #[serde(skip)]
    coefficients: Vec<Coefficients>,
    /// The rates at the state, left by the last accepted step (first same as last), for a
    /// state of this many bubbles. Not serialized: a resumed run evaluates them afresh, with
    /// the same list and state, so to the same bits.
    #[serde(skip)]
    fsal: Option<usize>,
    #[serde(skip)]
    w: Work,
}

#[derive(Clone, Debug, Default)]
struct Work {
    f0_vel: Vec<[f64; 2]>,
    f0_dvol: Vec<f64>,
    /// Y_{j−2}, Y_{j−1}, Y_j: positions, volumes, radii.
    pos: [Vec<[f64; 2]>; 3],
    vol: [Vec<f64>; 3],
    rad: Vec<f64>,
    vel: Vec<[f64; 2]>,
    dvol: Vec<f64>,
    scratch: RatesScratch,
}

impl Work {
    /// The rates at the stage in `slot` into `vel`, `dvol` (radii from its volumes, the list
    /// kept valid for it); false when one of its volumes is ≤ 0.
    fn rates_at(
        &mut self,
        slot: usize,
        dy: &Dynamics,
        foam: &Foam,
        list: &mut NeighbourList,
    ) -> Result<bool, StepError> {
        let n = self.rad.len();
        let vol = &self.vol[slot][..n];
        let positive = dy.exec.each(&mut self.rad[..n], |k, r| {
            *r = radius_of(vol[k].max(0.0));
            vol[k] > 0.0
        });
        if !positive {
            return Ok(false);
        }
        list.ensure(&self.pos[slot], &self.rad, &foam.bx)?;
        dy.rates(
            &self.pos[slot],
            &self.rad,
            &foam.bx,
            list,
            &mut self.vel,
            &mut self.dvol,
            &mut self.scratch,
        );
        Ok(true)
    }
}

impl Rkc {
    pub fn new(dt: f64, tol: f64) -> Self {
        Rkc {
            dt,
            tol,
            stats: StepStats::default(),
            evaluations: 0,
            lambda: 0.0,
            lambda_n: 0,
            lambda_at: 0,
            coefficients: vec![],
            fsal: None,
            w: Work::default(),
        }
    }
}

/// The stages of one step of size h; the state is left untouched. Returns the error
/// estimate, or None when a stage made a volume ≤ 0. Y_j lives in slot j mod 3.
fn stages(
    w: &mut Work,
    evaluations: &mut u64,
    dy: &Dynamics,
    foam: &Foam,
    list: &mut NeighbourList,
    h: f64,
    c: &Coefficients,
) -> Result<Option<f64>, StepError> {
    let n = foam.len();
    let exec = dy.exec;
    w.pos[0][..n].copy_from_slice(&foam.pos);
    w.vol[0][..n].copy_from_slice(&foam.vol);
    // every slice cut to n, so that the passes run without bounds checks
    let (pos0, vol0) = (&foam.pos[..n], &foam.vol[..n]);
    {
        let (f0_vel, f0_dvol) = (&w.f0_vel[..n], &w.f0_dvol[..n]);
        let [_, p1, _] = &mut w.pos;
        let [_, v1, _] = &mut w.vol;
        exec.each2(&mut p1[..n], &mut v1[..n], |k, p1, v1| {
            let p0 = pos0[k];
            *p1 = [p0[0] + c.mu_t1 * h * f0_vel[k][0], p0[1] + c.mu_t1 * h * f0_vel[k][1]];
            *v1 = vol0[k] + c.mu_t1 * h * f0_dvol[k];
            true
        });
    }
    for j in 2..=c.s {
        // Y_j goes into the slot of Y_{j−3}; Y0 is read from the state itself (slot 0 is
        // overwritten at j = 3)
        let (before, prev, cur) = ((j - 2) % 3, (j - 1) % 3, j % 3);
        if !w.rates_at(prev, dy, foam, list)? {
            return Ok(None);
        }
        *evaluations += 1;
        let (mu, nu, mu_t, gamma_t) = c.stages[j - 2];
        let keep = 1.0 - mu - nu;
        // Y_j = keep Y0 + μ Y_{j−1} + ν Y_{j−2} + h (μ̃ F_{j−1} + γ̃ F0)
        let (pos_cur, pos_prev, pos_before) = slots(&mut w.pos, cur, prev, before);
        let (vol_cur, vol_prev, vol_before) = slots(&mut w.vol, cur, prev, before);
        let (pos_prev, pos_before, vol_prev, vol_before) =
            (&pos_prev[..n], &pos_before[..n], &vol_prev[..n], &vol_before[..n]);
        let (vel, dvol, f0_vel, f0_dvol) = (&w.vel[..n], &w.dvol[..n], &w.f0_vel[..n], &w.f0_dvol[..n]);
        exec.each2(&mut pos_cur[..n], &mut vol_cur[..n], |k, p, v| {
            let (y1, y2) = (pos_prev[k], pos_before[k]);
            let y0 = pos0[k];
            *p = [
                keep * y0[0] + mu * y1[0] + nu * y2[0] + h * (mu_t * vel[k][0] + gamma_t * f0_vel[k][0]),
                keep * y0[1] + mu * y1[1] + nu * y2[1] + h * (mu_t * vel[k][1] + gamma_t * f0_vel[k][1]),
            ];
            let (v1, v2) = (vol_prev[k], vol_before[k]);
            *v = keep * vol0[k] + mu * v1 + nu * v2 + h * (mu_t * dvol[k] + gamma_t * f0_dvol[k]);
            true
        });
    }
    // F(y_next) for the error estimate
    let last = c.s % 3;
    if !w.rates_at(last, dy, foam, list)? {
        return Ok(None);
    }
    *evaluations += 1;
    let (pos_last, vol_last, rad) = (&w.pos[last][..n], &w.vol[last][..n], &w.rad[..n]);
    let (vel, dvol, f0_vel, f0_dvol) = (&w.vel[..n], &w.dvol[..n], &w.f0_vel[..n], &w.f0_dvol[..n]);
    let [err] = exec.max_of(n, |k| {
        let (y, y1) = (pos0[k], pos_last[k]);
        let e = |a: f64, b: f64, fa: f64, fb: f64| ((12.0 * (a - b) + 6.0 * h * (fa + fb)) / 15.0).abs();
        let ex = e(y[0], y1[0], f0_vel[k][0], vel[k][0]);
        let ey = e(y[1], y1[1], f0_vel[k][1], vel[k][1]);
        let ev = e(vol0[k], vol_last[k], f0_dvol[k], dvol[k]);
        let er = ev / (2.0 * std::f64::consts::PI * rad[k]);
        // a non-finite term counts as an infinite error, which no finite one hides
        if !(ex + ey + er).is_finite() {
            return [f64::INFINITY];
        }
        let m = if ex > ey { ex } else { ey };
        [if er > m { er } else { m }]
    });
    if !err.is_finite() {
        return Err(StepError::NonFinite(f64::NAN));
    }
    Ok(Some(err))
}

/// The three distinct slots `a` (written), `b` and `c` (read) of a stage array.
fn slots<T>(v: &mut [Vec<T>; 3], a: usize, b: usize, c: usize) -> (&mut Vec<T>, &Vec<T>, &Vec<T>) {
    let [x, y, z] = v;
    match (a, b, c) {
        (0, 1, 2) => (x, y, z),
        (0, 2, 1) => (x, z, y),
        (1, 0, 2) => (y, x, z),
        (1, 2, 0) => (y, z, x),
        (2, 0, 1) => (z, x, y),
        (2, 1, 0) => (z, y, x),
        _ => unreachable!("the stages use three distinct slots"),
    }
}

impl Rkc {
    /// The start of a step: the spectral radius λ (re-estimated every `RESTIMATE` accepted
    /// steps or when the count changed), the workspace sized, and F(y0) unless the last
    /// step left it (first same as last).
    fn begin(&mut self, dy: &Dynamics, foam: &Foam, list: &mut NeighbourList) -> Result<(), StepError> {
        let n = foam.len();
        list.ensure(&foam.pos, &foam.radius, &foam.bx)?;
        if self.lambda == 0.0 || self.lambda_n != n || self.stats.accepted >= self.lambda_at + RESTIMATE {
            let (l, _) = largest_curvature(&foam.pos, &foam.radius, &foam.bx, &list.pairs, dy.f0, 200, LAMBDA_TOL);
            self.lambda = SAFETY * l.max(f64::MIN_POSITIVE);
            (self.lambda_n, self.lambda_at) = (n, self.stats.accepted);
        }
        let w = &mut self.w;
        for v in [&mut w.f0_vel, &mut w.vel] {
            v.resize(n, [0.0; 2]);
        }
        for v in [&mut w.f0_dvol, &mut w.dvol, &mut w.rad] {
            v.resize(n, 0.0);
        }
        for k in 0..3 {
            w.pos[k].resize(n, [0.0; 2]);
            w.vol[k].resize(n, 0.0);
        }
        // bubbles are only ever removed between steps, so an unchanged count means the
        // state the last step left
        if self.fsal != Some(n) {
            dy.rates(
                &foam.pos,
                &foam.radius,
                &foam.bx,
                list,
                &mut w.f0_vel,
                &mut w.f0_dvol,
                &mut w.scratch,
            );
            self.evaluations += 1;
        }
        Ok(())
    }
}

impl OverdampedIntegrator for Rkc {
    const INTEGRATOR: Integrator = Integrator::Rkc;
    fn start(first_step: f64, tol: f64) -> Self {
        Rkc::new(first_step, tol)
    }
    fn advance(
        &mut self,
        dy: &Dynamics,
        foam: &mut Foam,
        list: &mut NeighbourList,
        h_cap: f64,
    ) -> Result<f64, StepError> {
        let n = foam.len();
        self.begin(dy, foam, list)?;
        self.fsal = None;
        loop {
            let capped = self.dt >= h_cap;
            let h = if capped { h_cap } else { self.dt };
            if h.is_nan() || h < DT_FLOOR {
                return Err(StepError::Underflow(h, DT_FLOOR));
            }
            if self.coefficients.is_empty() {
                // built once per process: every stage count's recurrence, 2..=MAX_STAGES
                self.coefficients = (2..=MAX_STAGES).map(Coefficients::new).collect();
            }
            // the fewest stages whose stability length covers h λ
            let hl = h * self.lambda;
            let c = self
                .coefficients
                .iter()
                .find(|c| c.beta >= hl)
                .unwrap_or(&self.coefficients[MAX_STAGES - 2]);
            let (s, h) = (c.s, h.min(c.beta / self.lambda));
            match stages(&mut self.w, &mut self.evaluations, dy, foam, list, h, c)? {
                None => {
                    self.stats.rejected_volume += 1;
                    self.dt = h * 0.5;
                }
                Some(err) => {
                    let factor = if err == 0.0 {
                        5.0
                    } else {
                        (0.8 * (self.tol / err).cbrt()).clamp(0.2, 2.0)
                    };
                    if err > self.tol {
                        self.stats.rejected_error += 1;
                        self.dt = h * factor.min(1.0);
                        continue;
                    }
                    let w = &mut self.w;
                    let last = s % 3;
                    foam.pos.copy_from_slice(&w.pos[last]);
                    foam.vol.copy_from_slice(&w.vol[last]);
                    let (radius, vol) = (&mut foam.radius[..n], &foam.vol[..n]);
                    dy.exec.each(radius, |k, r| {
                        *r = radius_of(vol[k]);
                        true
                    });
                    // the estimate's rates at y_next are the next step's F(Y0)
                    std::mem::swap(&mut w.vel, &mut w.f0_vel);
                    std::mem::swap(&mut w.dvol, &mut w.f0_dvol);
                    self.fsal = Some(n);
                    let next = h * factor;
                    self.dt = if capped { self.dt.max(next) } else { next };
                    self.stats.accept(h);
                    return Ok(h);
                }
            }
        }
    }
    fn statistics(&mut self) -> &mut StepStats {
        &mut self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stability polynomial P_s(z) of the recurrence, applied to y' = λ y: bounded by 1
    /// on [−β(s), 0] and exceeding 1 just beyond; β(s) ≈ (2/3)(1 − 2ε/15)(s² − 1).
    #[test]
    fn stability_length_grows_with_the_square_of_the_stages() {
        for s in [2usize, 5, 10, 30] {
            let c = Coefficients::new(s);
            let amp = |z: f64| {
                let (mut y2, mut y1) = (1.0, 1.0 + c.mu_t1 * z);
                for &(mu, nu, mu_t, gamma_t) in &c.stages {
                    let y = (1.0 - mu - nu) + mu * y1 + nu * y2 + mu_t * z * y1 + gamma_t * z;
                    (y2, y1) = (y1, y);
                }
                y1
            };
            let inside = (1..=400)
                .map(|k| -c.beta * k as f64 / 400.0)
                .all(|z| amp(z).abs() <= 1.0 + 1e-9);
            assert!(inside, "s = {s}: |P| > 1 inside [−β, 0]");
            let beyond = (1..=40).any(|k| amp(-c.beta * (1.0 + k as f64 / 200.0)).abs() > 1.0);
            assert!(beyond, "s = {s}: stable beyond 1.2 β");
            let approx = 2.0 / 3.0 * (1.0 - 2.0 * EPS / 15.0) * ((s * s) as f64 - 1.0);
            assert!(
                (c.beta / approx - 1.0).abs() < 0.05,
                "s = {s}: β = {} vs {approx}",
                c.beta
            );
            // second order: P(z) = 1 + z + z²/2 + O(z³)
            let z = 1e-3;
            assert!((amp(z) - (1.0 + z + z * z / 2.0)).abs() < 1e-8, "s = {s}");
        }
    }
}
