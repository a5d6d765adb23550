//! The dynamics modes behind one interface: what advances a replica's state from one
//! accepted step to the next, and the step statistics and errors every mode shares. `run`
//! drives a `registry::ModeStepper` through the `Stepper` trait and never asks which mode
//! it holds.
//!
//! A new mode is its own file (the stepper and its `impl Stepper`), its value in
//! `params::DynamicsMode` or `params::Integrator` for users to choose it, and one line in
//! `registry`.

use super::dynamics::Dynamics;
use super::foam::Foam;
use super::params::{DynamicsMode, Integrator, ModelParams};
use super::partition::{BoxTooSmall, NeighbourList};

/// One dynamics mode's stepping.
pub trait Stepper {
    /// Whether the parameters choose this mode.
    fn chosen(p: &ModelParams) -> bool
    where
        Self: Sized;

    /// The mode's stepper at the start of coarsening.
    fn new_for(p: &ModelParams) -> Self
    where
        Self: Sized;

    /// The terms this mode integrates; by default the coupled overdamped equations of
    /// motion (the quasistatic limit integrates the gas exchange alone).
    fn dynamics(&self, p: &ModelParams) -> Dynamics {
        Dynamics::from_params(p)
    }

    /// Clock units per unit t*; by default 1/ε_K, the clock being mechanical time.
    fn clock_per_t_star(&self, p: &ModelParams) -> f64 {
        1.0 / p.eps_k
    }

    /// Take one accepted step of at most `h_cap` clock units from clock time `t`; returns
    /// the step taken.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        dy: &Dynamics,
        f0: f64,
        foam: &mut Foam,
        list: &mut NeighbourList,
        t: f64,
        h_cap: f64,
    ) -> Result<f64, StepError>;

    /// The statistics since they were last taken.
    fn stats(&mut self) -> &mut StepStats;

    /// Bring the state to where it may be observed (force balance in the quasistatic limit).
    fn balance(&mut self, _f0: f64, _foam: &mut Foam, _list: &mut NeighbourList) -> Result<(), StepError> {
        Ok(())
    }

    /// Bubbles vanished between steps.
    fn radii_changed(&mut self) {}

    /// When coarsening arrested, as of clock `t`; only a mode that can tell says so.
    fn arrested(&self, _t: f64) -> Option<f64> {
        None
    }
}

/// An integrator of the coupled overdamped equations (Heun, RKC2): a `Stepper` once it
/// names its `integrator` value, how it starts and how it steps. Both start at the
/// preparation's step and take the model's tolerance.
pub trait OverdampedIntegrator {
    const INTEGRATOR: Integrator;
    fn start(first_step: f64, tol: f64) -> Self;
    /// One accepted step of at most `h_cap` mechanical time; returns the step taken.
    fn advance(
        &mut self,
        dy: &Dynamics,
        foam: &mut Foam,
        list: &mut NeighbourList,
        h_cap: f64,
    ) -> Result<f64, StepError>;
    fn statistics(&mut self) -> &mut StepStats;
}

impl<T: OverdampedIntegrator> Stepper for T {
    fn chosen(p: &ModelParams) -> bool {
        p.dynamics == DynamicsMode::Overdamped && p.integrator == T::INTEGRATOR
    }
    fn new_for(p: &ModelParams) -> Self {
        T::start(p.relax_dt, p.tol)
    }
    fn step(
        &mut self,
        dy: &Dynamics,
        _f0: f64,
        foam: &mut Foam,
        list: &mut NeighbourList,
        _t: f64,
        h_cap: f64,
    ) -> Result<f64, StepError> {
        self.advance(dy, foam, list, h_cap)
    }
    fn stats(&mut self) -> &mut StepStats {
        self.statistics()
    }
}

/// Step-size statistics over some stretch of a run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepStats {
    pub accepted: u64,
    /// Rejected because the error exceeded tol.
    pub rejected_error: u64,
    /// Rejected because a volume would have become ≤ 0.
    pub rejected_volume: u64,
    pub dt_min: f64,
    pub dt_max: f64,
    pub dt_sum: f64,
    /// Quasistatic mode: rejected because the relaxation crossed a rearrangement.
    pub rejected_rearrangement: u64,
    /// Quasistatic mode: rejected because the relaxation did not converge.
    pub rejected_relax: u64,
    /// Quasistatic mode: relaxation (FIRE) iterations.
    pub relax_iterations: u64,
    /// Quasistatic mode: accepted steps across which the packing rearranged.
    pub rearrangements: u64,
    /// Quasistatic mode: largest residual max|F|/mean contact force after a relaxation.
    pub residual_max: f64,
}

impl Default for StepStats {
    fn default() -> Self {
        StepStats {
            accepted: 0,
            rejected_error: 0,
            rejected_volume: 0,
            dt_min: f64::INFINITY,
            dt_max: 0.0,
            dt_sum: 0.0,
            rejected_rearrangement: 0,
            rejected_relax: 0,
            relax_iterations: 0,
            rearrangements: 0,
            residual_max: 0.0,
        }
    }
}

impl StepStats {
    /// Add another stretch's statistics to these.
    pub fn absorb(&mut self, s: &StepStats) {
        self.accepted += s.accepted;
        self.rejected_error += s.rejected_error;
        self.rejected_volume += s.rejected_volume;
        self.dt_sum += s.dt_sum;
        self.dt_min = self.dt_min.min(s.dt_min);
        self.dt_max = self.dt_max.max(s.dt_max);
        self.rejected_rearrangement += s.rejected_rearrangement;
        self.rejected_relax += s.rejected_relax;
        self.relax_iterations += s.relax_iterations;
        self.rearrangements += s.rearrangements;
        self.residual_max = self.residual_max.max(s.residual_max);
    }

    /// The counts and step sums of the stretch since `earlier` was taken from the same
    /// run (the extremes stay those of the whole run).
    pub fn since(&self, earlier: &StepStats) -> StepStats {
        StepStats {
            accepted: self.accepted - earlier.accepted,
            rejected_error: self.rejected_error - earlier.rejected_error,
            rejected_volume: self.rejected_volume - earlier.rejected_volume,
            dt_sum: self.dt_sum - earlier.dt_sum,
            rejected_rearrangement: self.rejected_rearrangement - earlier.rejected_rearrangement,
            rejected_relax: self.rejected_relax - earlier.rejected_relax,
            relax_iterations: self.relax_iterations - earlier.relax_iterations,
            rearrangements: self.rearrangements - earlier.rearrangements,
            ..*self
        }
    }

    /// Count an accepted step of size h.
    pub fn accept(&mut self, h: f64) {
        self.accepted += 1;
        self.dt_sum += h;
        self.dt_min = self.dt_min.min(h);
        self.dt_max = self.dt_max.max(h);
    }

    /// Every rejected step, whatever the reason.
    pub fn rejected(&self) -> u64 {
        self.rejected_error + self.rejected_volume + self.rejected_rearrangement + self.rejected_relax
    }

    pub fn mean_dt(&self) -> f64 {
        if self.accepted == 0 {
            f64::NAN
        } else {
            self.dt_sum / self.accepted as f64
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("non-finite value in the state or its rates (error estimate {0})")]
    NonFinite(f64),
    #[error("step size underflow: dt = {0:e} below the floor {1:e}")]
    Underflow(f64, f64),
    #[error(transparent)]
    BoxTooSmall(#[from] BoxTooSmall),
}
