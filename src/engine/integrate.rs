//! Simulate: the adaptive second-order predictor–corrector of docs/model.md, "Integration".
//!
//! Heun: Euler predictor y1 = y0 + h f(y0), trapezoidal corrector y2 = y0 + h/2 (f(y0) + f(y1)).
//! The local error is the max-norm of y2 − y1 over every position component and every
//! radius (radii from the volumes, which are what is integrated); a step is accepted when
//! error ≤ tol (absolute, length units, docs/model.md "Units") and every volume stays > 0. The next step is
//! h · clamp(0.9 sqrt(tol/err), 0.2, 5). The continued solution is the corrector y2.

use super::dynamics::{Dynamics, RatesScratch};
use super::foam::{Foam, radius_of};
use super::params::Integrator;
use super::partition::NeighbourList;
use super::simd::Exec;
use super::stepper::{OverdampedIntegrator, StepError, StepStats};

/// The step-size controller of docs/model.md, "Integration": the next step is h · this, from the error
/// estimate `err` of a step against the tolerance.
pub fn step_factor(tol: f64, err: f64) -> f64 {
    if err == 0.0 {
        5.0
    } else {
        (0.9 * (tol / err).sqrt()).clamp(0.2, 5.0)
    }
}

/// Smallest step (mechanical time) before the run is declared stuck.
pub const DT_FLOOR: f64 = 1e-12;

/// Heun's real stability interval is [−HEUN_REAL_STABILITY, 0] in dt·λ: its amplification
/// 1 + z + z²/2 stays within [−1, 1] there. For overdamped dynamics dt·λ_max (the stiffest
/// curvature, `energy::largest_curvature`) beyond it makes the step diverge.
pub const HEUN_REAL_STABILITY: f64 = 2.0;

/// The Heun integrator with its workspace; no allocation once sized. Serialized without the
/// workspace, which every step overwrites before reading.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Heun {
    /// Proposed next step (mechanical time).
    pub dt: f64,
    pub tol: f64,
    pub stats: StepStats,
    #[serde(skip)]
    vel0: Vec<[f64; 2]>,
    #[serde(skip)]
    dvol0: Vec<f64>,
    #[serde(skip)]
    pos1: Vec<[f64; 2]>,
    #[serde(skip)]
    vol1: Vec<f64>,
    #[serde(skip)]
    rad1: Vec<f64>,
    #[serde(skip)]
    vel1: Vec<[f64; 2]>,
    #[serde(skip)]
    dvol1: Vec<f64>,
    #[serde(skip)]
    rad2: Vec<f64>,
    #[serde(skip)]
    scratch: RatesScratch,
}

impl Heun {
    pub fn new(dt: f64, tol: f64) -> Self {
        Heun {
            dt,
            tol,
            stats: StepStats::default(),
            vel0: vec![],
            dvol0: vec![],
            pos1: vec![],
            vol1: vec![],
            rad1: vec![],
            vel1: vec![],
            dvol1: vec![],
            rad2: vec![],
            scratch: RatesScratch::default(),
        }
    }

    fn resize(&mut self, n: usize) {
        self.vel0.resize(n, [0.0; 2]);
        self.dvol0.resize(n, 0.0);
        self.pos1.resize(n, [0.0; 2]);
        self.vol1.resize(n, 0.0);
        self.rad1.resize(n, 0.0);
        self.vel1.resize(n, [0.0; 2]);
        self.dvol1.resize(n, 0.0);
        self.rad2.resize(n, 0.0);
    }
}

impl Heun {
    /// The predictor y1 = y0 + h f(y0) into pos1, vol1, rad1; false when a volume would not
    /// be positive.
    #[inline]
    fn predict(&mut self, exec: Exec, foam: &Foam, h: f64) -> bool {
        let n = foam.len();
        let (pos, vol) = (&foam.pos[..n], &foam.vol[..n]);
        let (vel0, dvol0) = (&self.vel0[..n], &self.dvol0[..n]);
        exec.each2(&mut self.pos1[..n], &mut self.vol1[..n], |k, p1, v1| {
            *p1 = [pos[k][0] + h * vel0[k][0], pos[k][1] + h * vel0[k][1]];
            *v1 = vol[k] + h * dvol0[k];
            *v1 > 0.0
        }) & {
            let vol1 = &self.vol1[..n];
            exec.each(&mut self.rad1[..n], |k, r1| {
                *r1 = radius_of(vol1[k].max(0.0));
                true
            })
        }
    }

    /// The corrector's radii into rad2 and the error estimate, the largest of
    /// h/2 |Δ velocity| and |R2 − R1| over all bubbles, without writing the state; false
    /// when a corrected volume is not positive.
    #[inline]
    fn correct(&mut self, exec: Exec, foam: &Foam, h: f64) -> Result<(f64, bool), StepError> {
        let n = foam.len();
        let half = 0.5 * h;
        let vol = &foam.vol[..n];
        let (dvol0, dvol1) = (&self.dvol0[..n], &self.dvol1[..n]);
        let positive = exec.each(&mut self.rad2[..n], |k, r2| {
            let v2 = vol[k] + half * (dvol0[k] + dvol1[k]);
            *r2 = radius_of(v2.max(0.0));
            v2 > 0.0
        });
        let (vel0, vel1, rad1, rad2) = (&self.vel0[..n], &self.vel1[..n], &self.rad1[..n], &self.rad2[..n]);
        let [err] = exec.max_of(n, |k| {
            let ex = (half * (vel1[k][0] - vel0[k][0])).abs();
            let ey = (half * (vel1[k][1] - vel0[k][1])).abs();
            let er = (rad2[k] - rad1[k]).abs();
            // a non-finite term counts as an infinite error, which no finite one hides
            if !(ex + ey + er).is_finite() {
                return [f64::INFINITY];
            }
            let e = if ex > ey { ex } else { ey };
            [if er > e { er } else { e }]
        });
        if !err.is_finite() {
            return Err(StepError::NonFinite(f64::NAN));
        }
        Ok((err, positive))
    }

    /// Take the step: y0 + h/2 (f(y0) + f(y1)), with the corrector's radii.
    #[inline]
    fn accept(&mut self, exec: Exec, foam: &mut Foam, h: f64) {
        let n = foam.len();
        let half = 0.5 * h;
        let (vel0, dvol0, vel1, dvol1) = (&self.vel0[..n], &self.dvol0[..n], &self.vel1[..n], &self.dvol1[..n]);
        exec.each2(&mut foam.pos[..n], &mut foam.vol[..n], |k, p, v| {
            p[0] += half * (vel0[k][0] + vel1[k][0]);
            p[1] += half * (vel0[k][1] + vel1[k][1]);
            *v += half * (dvol0[k] + dvol1[k]);
            true
        });
        // the corrector's radii, computed from the same volumes
        foam.radius.copy_from_slice(&self.rad2[..n]);
    }
}

impl OverdampedIntegrator for Heun {
    const INTEGRATOR: Integrator = Integrator::Heun;
    fn start(first_step: f64, tol: f64) -> Self {
        Heun::new(first_step, tol)
    }
    fn advance(
        &mut self,
        dy: &Dynamics,
        foam: &mut Foam,
        list: &mut NeighbourList,
        h_cap: f64,
    ) -> Result<f64, StepError> {
        let n = foam.len();
        self.resize(n);
        list.ensure(&foam.pos, &foam.radius, &foam.bx)?;
        dy.rates(
            &foam.pos,
            &foam.radius,
            &foam.bx,
            list,
            &mut self.vel0,
            &mut self.dvol0,
            &mut self.scratch,
        );
        loop {
            let capped = self.dt >= h_cap;
            let h = if capped { h_cap } else { self.dt };
            if h.is_nan() || h < DT_FLOOR {
                return Err(StepError::Underflow(h, DT_FLOOR));
            }
            if !self.predict(dy.exec, foam, h) {
                self.stats.rejected_volume += 1;
                self.dt = h * 0.5;
                continue;
            }
            // A rebuild here is referenced to y1; y0's rates were evaluated with a list
            // valid at y0, so they stay exact.
            list.ensure(&self.pos1, &self.rad1, &foam.bx)?;
            dy.rates(
                &self.pos1,
                &self.rad1,
                &foam.bx,
                list,
                &mut self.vel1,
                &mut self.dvol1,
                &mut self.scratch,
            );
            // corrector and error estimate, without writing the state yet
            let (err, positive) = self.correct(dy.exec, foam, h)?;
            if !positive {
                self.stats.rejected_volume += 1;
                self.dt = h * 0.5;
                continue;
            }
            let factor = step_factor(self.tol, err);
            if err > self.tol {
                self.stats.rejected_error += 1;
                self.dt = h * factor.min(1.0);
                continue;
            }
            self.accept(dy.exec, foam, h);
            let next = h * factor;
            self.dt = if capped { self.dt.max(next) } else { next };
            self.stats.accept(h);
            return Ok(h);
        }
    }
    fn statistics(&mut self) -> &mut StepStats {
        &mut self.stats
    }
}
