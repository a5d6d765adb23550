//! Simulate, quasistatic limit (docs/model.md, "Integration"): the state is the set of volumes; positions
//! are a function of the radii, the force-balanced packing x*(R) reached from the previous
//! one at fixed radii. Volumes advance in t* with the same adaptive Heun pair as the
//! overdamped mode (docs/model.md, "Integration"), with rates G(x*(R), R) in units where K/R̄² = 1, so ε_K drops out.
//!
//! One step of size h (t*), from a balanced state (x0, V0) with rates G0:
//! 1. predictor V1 = V0 + h G0; positions predicted along the previous step's path
//!    (secant: x0 + (h/h_prev)(x0 − x_prev)), then relaxed to force balance at R1 (FIRE 2.0
//!    or L-BFGS as `balance` chooses, warm-started) — giving x1 = x*(R1);
//! 2. a relaxation that moved any bubble by more than `REARRANGEMENT_DISPLACEMENT` R̄ beyond
//!    the prediction crossed a rearrangement (x* jumped): the step is rejected and cut by 4
//!    until it is below `EVENT_STEP`, where the jump is accepted as the packing's own
//!    discontinuity (counted in `rearrangements`) instead of being averaged across;
//! 3. corrector V2 = V0 + h/2 (G0 + G1) with G1 = G(x1, R1); error max_i |R2_i − R1_i|
//!    (`error_norm = "radius"`) or max_i |V2_i − V1_i| / (2π R̄) (`"volume"`), accepted
//!    when ≤ tol (absolute, length units); next step h · clamp(0.9 sqrt(tol/err), 0.2, 5);
//!    a volume ≤ 0 rejects and halves the step;
//! 4. on acceptance, positions are relaxed once more at R2 (from x1: a perturbation of the
//!    size of the error), so that the state is balanced again.
//!
//! Force balance: max_i |F_i| ≤ `force_tol` × the mean contact force, or no overlap left.
//! Volumes are integrated, so Σ V is conserved to round-off as in the overdamped mode.

use super::dynamics::{Dynamics, RatesScratch};
use super::foam::{Foam, radius_of};
use super::integrate::step_factor;
use super::minimize::{Fire, Lbfgs, RelaxReport, Relaxation};
use super::params::{Balance, DynamicsMode, ErrorNorm, ModelParams};
use super::partition::NeighbourList;
use super::stepper::{StepError, StepStats, Stepper};

/// A relaxation that moves a bubble farther than this (× R̄) beyond the predicted
/// positions crossed a rearrangement.
pub const REARRANGEMENT_DISPLACEMENT: f64 = 0.02;
/// Steps (t*) at or below which a rearrangement is accepted as crossed. Across a jump of
/// the rates the error estimate h/2 |G1 − G0| bounds the true error (the jump may fall
/// anywhere in the step), so the error control still holds the crossing step to `tol`;
/// bracketing further (1e-5 was tried) cost 2× more at φ = 0.90 without changing ⟨R⟩(t*)
/// beyond replica noise (docs/quasistatic.md).
pub const EVENT_STEP: f64 = 1e-3;
/// First gas step (t*); the error control adapts it at once.
pub const INITIAL_STEP: f64 = 1e-3;
/// Smallest gas step (t*) before the run is declared stuck.
pub const STEP_FLOOR: f64 = 1e-12;
/// Iteration cap of one relaxation; a relaxation that does not converge rejects the step.
pub const RELAX_MAX_ITER: usize = 200_000;
/// Continuations (of `RELAX_MAX_ITER` each) of a relaxation at or below `EVENT_STEP` that
/// has not converged, before the step is rejected: 2·10⁶ iterations in all, the cap of the
/// preparation's relaxation.
pub const RELAX_CONTINUATIONS: usize = 9;

/// Arrest (κ = 0, unjammed): the mean exchange per bubble, Σ_i |dV_i/dt*| / N, has stayed
/// below this many R̄² per unit t* ... Measured at N = 300: jammed packings exchange
/// 0.1–0.6 R̄² (φ = 0.85–0.90), arrested ones about 1e-5 R̄² (docs/quasistatic.md). An
/// absolute scale, so that a packing that starts unjammed arrests too.
pub const ARREST_EXCHANGE: f64 = 1e-3;
/// ... for this long (t*).
pub const ARREST_SPAN: f64 = 5.0;

/// The quasistatic stepper with its workspace; serialized without the workspace.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Quasistatic {
    /// Proposed next step (t*).
    pub h: f64,
    pub tol: f64,
    pub force_tol: f64,
    /// Checkpoints written before the choice existed relaxed with FIRE.
    #[serde(default)]
    pub balance: Balance,
    /// Checkpoints written before the choice existed measured radii.
    #[serde(default)]
    pub error_norm: ErrorNorm,
    pub stats: StepStats,
    /// Whether the foam's positions are at force balance for its radii.
    balanced: bool,
    /// The previous balanced positions and the step from them (secant predictor); none
    /// at the start, after a removal and after a rearrangement.
    prev: Option<(Vec<[f64; 2]>, f64)>,
    /// The t* since which the exchange has stayed below the arrest threshold.
    low_since: Option<f64>,
    #[serde(skip)]
    dvol0: Vec<f64>,
    #[serde(skip)]
    dvol1: Vec<f64>,
    #[serde(skip)]
    vel: Vec<[f64; 2]>,
    #[serde(skip)]
    predicted: Vec<[f64; 2]>,
    #[serde(skip)]
    trial: Option<Foam>,
    #[serde(skip)]
    rad2: Vec<f64>,
    #[serde(skip)]
    scratch: RatesScratch,
}

/// The gas rates per unit t* (K/R̄² = 1, positions not moved by them).
pub fn gas_rates(p: &ModelParams) -> Dynamics {
    Dynamics::from_params(&ModelParams {
        eps_k: 1.0,
        frozen_positions: true,
        ..p.clone()
    })
}

impl Quasistatic {
    pub fn new(p: &ModelParams) -> Self {
        Quasistatic {
            h: INITIAL_STEP,
            tol: p.tol,
            force_tol: p.force_tol,
            balance: p.balance,
            error_norm: p.error_norm,
            stats: StepStats::default(),
            balanced: false,
            prev: None,
            low_since: None,
            dvol0: vec![],
            dvol1: vec![],
            vel: vec![],
            predicted: vec![],
            trial: None,
            rad2: vec![],
            scratch: RatesScratch::default(),
        }
    }

    /// The relaxation to force balance the parameters chose.
    fn relaxer(&self) -> Box<dyn Relaxation> {
        match self.balance {
            Balance::Fire => Box::new(self.fire()),
            Balance::Lbfgs => Box::new(Lbfgs {
                ftol: self.force_tol,
                max_iter: RELAX_MAX_ITER,
                ..Lbfgs::default()
            }),
        }
    }

    fn fire(&self) -> Fire {
        // FIRE's defaults, measured against others at N = 500, φ = 0.90, κ = 0.1 for
        // t* ≤ 5 (docs/quasistatic.md): dt0 0.1 or 0.2, Δt_max 1.0, 1.5 or 0.15, or a
        // delay of 5 were all slower
        Fire {
            ftol: self.force_tol,
            max_iter: RELAX_MAX_ITER,
            ..Fire::default()
        }
    }

    /// The positions no longer match the radii (a removal changed them): relax before the
    /// next step and restart the predictor.
    pub fn radii_changed(&mut self) {
        self.balanced = false;
        self.prev = None;
    }

    /// Bring the foam to force balance if it is not; counted in the statistics.
    pub fn balance(&mut self, f0: f64, foam: &mut Foam, list: &mut NeighbourList) -> Result<(), StepError> {
        if self.balanced {
            return Ok(());
        }
        let r = self.relaxer().minimize(f0, foam, list)?;
        self.stats.relax_iterations += r.iterations as u64;
        self.stats.residual_max = self.stats.residual_max.max(finite_or_zero(r.residual));
        self.balanced = true;
        Ok(())
    }

    /// When the exchange fell below the arrest threshold for good, once it has stayed there
    /// for `ARREST_SPAN` up to `t_star`.
    pub fn arrested(&self, t_star: f64) -> Option<f64> {
        self.low_since.filter(|&t0| t_star - t0 >= ARREST_SPAN)
    }

    /// Take one accepted step of at most `h_cap` from `t_star`; returns the step taken.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        gas: &Dynamics,
        f0: f64,
        foam: &mut Foam,
        list: &mut NeighbourList,
        t_star: f64,
        h_cap: f64,
    ) -> Result<f64, StepError> {
        let exchange = self.begin(gas, f0, foam, list)?;
        if exchange < ARREST_EXCHANGE {
            self.low_since.get_or_insert(t_star);
        } else {
            self.low_since = None;
        }
        let relax = self.relaxer();
        let mut trial = self.trial.take().unwrap_or_else(|| foam.clone());
        let result = loop {
            let capped = self.h >= h_cap;
            let h = if capped { h_cap } else { self.h };
            if h.is_nan() || h < STEP_FLOOR {
                break Err(StepError::Underflow(h, STEP_FLOOR));
            }
            // 1. predictor: volumes, then positions along the previous path
            if !self.predict(foam, &mut trial, h) {
                self.stats.rejected_volume += 1;
                self.h = h * 0.5;
                continue;
            }
            // 2. relax to x*(R1); a jump of x*(R) is bracketed down to EVENT_STEP
            let (r, jumped) = self.relax_trial(relax.as_ref(), f0, &mut trial, list, h)?;
            if jumped && h > EVENT_STEP {
                self.stats.rejected_rearrangement += 1;
                self.h = (h * 0.25).max(EVENT_STEP);
                continue;
            }
            if !r.converged {
                self.stats.rejected_relax += 1;
                self.h = h * 0.5;
                continue;
            }
            // 3. corrector and error estimate
            list.ensure(&trial.pos, &trial.radius, &trial.bx)?;
            gas.rates(
                &trial.pos,
                &trial.radius,
                &trial.bx,
                list,
                &mut self.vel,
                &mut self.dvol1,
                &mut self.scratch,
            );
            let (err, positive) = self.correct(foam, &trial, h, f0);
            if !err.is_finite() {
                break Err(StepError::NonFinite(err));
            }
            if !positive {
                self.stats.rejected_volume += 1;
                self.h = h * 0.5;
                continue;
            }
            let factor = step_factor(self.tol, err);
            if err > self.tol {
                self.stats.rejected_error += 1;
                self.h = h * factor.min(1.0);
                continue;
            }
            // 4. accept: volumes V2, positions from x1, balanced again at R2
            self.accept(foam, &mut trial, h, jumped);
            let r = relax.minimize(f0, foam, list)?;
            let s = &mut self.stats;
            s.relax_iterations += r.iterations as u64;
            s.residual_max = s.residual_max.max(finite_or_zero(r.residual));
            let next = h * factor;
            self.h = if capped { self.h.max(next) } else { next };
            s.accept(h);
            break Ok(h);
        };
        // keep the trial foam's allocations for the next step
        trial.pos.clear();
        self.trial = Some(trial);
        result
    }

    /// The start of a step: the foam balanced, the workspace sized and the rates G0 at x0;
    /// returns the mean exchange per bubble, Σ|G0| / N in R̄² per unit t*, which the
    /// arrest rule reads.
    fn begin(&mut self, gas: &Dynamics, f0: f64, foam: &mut Foam, list: &mut NeighbourList) -> Result<f64, StepError> {
        self.balance(f0, foam, list)?;
        let n = foam.len();
        for v in [&mut self.dvol0, &mut self.dvol1, &mut self.rad2] {
            v.resize(n, 0.0);
        }
        self.vel.resize(n, [0.0; 2]);
        self.predicted.resize(n, [0.0; 2]);
        list.ensure(&foam.pos, &foam.radius, &foam.bx)?;
        gas.rates(
            &foam.pos,
            &foam.radius,
            &foam.bx,
            list,
            &mut self.vel,
            &mut self.dvol0,
            &mut self.scratch,
        );
        Ok(self.dvol0.iter().map(|g| g.abs()).sum::<f64>() / (n as f64 * f0 * f0))
    }

    /// The relaxation of a step of `h` from the predicted positions in `trial`, and whether
    /// it moved a bubble farther than `REARRANGEMENT_DISPLACEMENT` R̄ from the prediction
    /// (x* jumped). Above `EVENT_STEP` it gives up as soon as a bubble has moved that far
    /// (the step will be cut anyway), which spares the long relaxations that follow a
    /// jump; at or below, one that does not converge is continued.
    fn relax_trial(
        &mut self,
        relax: &dyn Relaxation,
        f0: f64,
        trial: &mut Foam,
        list: &mut NeighbourList,
        h: f64,
    ) -> Result<(RelaxReport, bool), StepError> {
        let limit = REARRANGEMENT_DISPLACEMENT * f0;
        let predicted = &self.predicted;
        let far = |x: &[[f64; 2]]| moved_beyond(predicted, x) > limit;
        let mut r = if h > EVENT_STEP {
            relax.minimize_until(f0, trial, list, &mut |x| far(x))?
        } else {
            relax.minimize(f0, trial, list)?
        };
        let mut iterations = r.iterations as u64;
        // At or below EVENT_STEP a relaxation that does not converge is an avalanche the
        // step cannot avoid: the balanced state itself is marginal, so a shorter step
        // starts the same avalanche (halving then ran the step down to underflow).
        // Continue it from where it stopped instead.
        for _ in 0..RELAX_CONTINUATIONS {
            if r.converged || h > EVENT_STEP {
                break;
            }
            r = relax.minimize(f0, trial, list)?;
            iterations += r.iterations as u64;
        }
        let jumped = far(&trial.pos);
        self.stats.relax_iterations += iterations;
        Ok((r, jumped))
    }

    /// The predictor of a step of `h` into `trial`: volumes V0 + h dV0 and their radii, and
    /// positions continued along the previous step's path (the secant), or kept. False when
    /// a volume would not be positive.
    fn predict(&mut self, foam: &Foam, trial: &mut Foam, h: f64) -> bool {
        trial.bx = foam.bx;
        trial.vol.clear();
        trial
            .vol
            .extend(foam.vol.iter().zip(&self.dvol0).map(|(v, g)| v + h * g));
        if trial.vol.iter().any(|&v| v <= 0.0) {
            return false;
        }
        trial.radius.clear();
        trial.radius.extend(trial.vol.iter().map(|&v| radius_of(v)));
        match &self.prev {
            Some((x_prev, h_prev)) if x_prev.len() == foam.len() => {
                let s = h / h_prev;
                for ((q, x), xp) in self.predicted.iter_mut().zip(&foam.pos).zip(x_prev) {
                    *q = [x[0] + s * (x[0] - xp[0]), x[1] + s * (x[1] - xp[1])];
                }
            }
            _ => self.predicted.copy_from_slice(&foam.pos),
        }
        trial.pos.clear();
        trial.pos.extend_from_slice(&self.predicted);
        true
    }

    /// The corrector's radii R2 from V0 + h/2 (dV0 + dV1) into `rad2`, and the error
    /// estimate in the chosen norm, max_i |R2_i − R1_i| or max_i |V2_i − V1_i| / (2π R̄)
    /// with R̄ = `f0` (NaN-propagating); false when a corrected volume is not positive.
    fn correct(&mut self, foam: &Foam, trial: &Foam, h: f64, f0: f64) -> (f64, bool) {
        let half = 0.5 * h;
        let (mut err, mut positive) = (0.0f64, true);
        // dR = dV / (2π R): the volume norm is the radius error at R = R̄
        let per_volume = 1.0 / (2.0 * std::f64::consts::PI * f0);
        for k in 0..foam.len() {
            let v2 = foam.vol[k] + half * (self.dvol0[k] + self.dvol1[k]);
            positive &= v2 > 0.0;
            let r2 = radius_of(v2.max(0.0));
            self.rad2[k] = r2;
            let e = match self.error_norm {
                ErrorNorm::Radius => (r2 - trial.radius[k]).abs(),
                ErrorNorm::Volume => (v2 - trial.vol[k]).abs() * per_volume,
            };
            // NaN-propagating maximum
            err = if e > err || e.is_nan() { e } else { err };
        }
        (err, positive)
    }

    /// Take the step: volumes V2, radii R2, positions from the trial's relaxation; the old
    /// positions become the secant's previous point unless the packing rearranged.
    fn accept(&mut self, foam: &mut Foam, trial: &mut Foam, h: f64, jumped: bool) {
        let half = 0.5 * h;
        let x0 = std::mem::take(&mut foam.pos);
        foam.pos = std::mem::take(&mut trial.pos);
        for k in 0..foam.len() {
            foam.vol[k] += half * (self.dvol0[k] + self.dvol1[k]);
        }
        foam.radius.copy_from_slice(&self.rad2);
        self.prev = if jumped { None } else { Some((x0, h)) };
        if jumped {
            self.stats.rearrangements += 1;
        }
    }
}

/// The largest displacement of a bubble from `a` to `b`.
fn moved_beyond(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// A residual is NaN when no contact is left (nothing to balance).
fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

impl Stepper for Quasistatic {
    fn chosen(p: &ModelParams) -> bool {
        p.dynamics == DynamicsMode::Quasistatic
    }
    fn new_for(p: &ModelParams) -> Self {
        Quasistatic::new(p)
    }
    fn dynamics(&self, p: &ModelParams) -> Dynamics {
        gas_rates(p)
    }
    /// The quasistatic clock is t* itself; ε_K plays no role.
    fn clock_per_t_star(&self, _p: &ModelParams) -> f64 {
        1.0
    }
    fn step(
        &mut self,
        dy: &Dynamics,
        f0: f64,
        foam: &mut Foam,
        list: &mut NeighbourList,
        t: f64,
        h_cap: f64,
    ) -> Result<f64, StepError> {
        Quasistatic::step(self, dy, f0, foam, list, t, h_cap)
    }
    fn stats(&mut self) -> &mut StepStats {
        &mut self.stats
    }
    fn balance(&mut self, f0: f64, foam: &mut Foam, list: &mut NeighbourList) -> Result<(), StepError> {
        Quasistatic::balance(self, f0, foam, list)
    }
    fn radii_changed(&mut self) {
        Quasistatic::radii_changed(self)
    }
    fn arrested(&self, t: f64) -> Option<f64> {
        Quasistatic::arrested(self, t)
    }
}
