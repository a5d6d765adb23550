//! One replica from t* = 0 to its end (docs/model.md, "Preparation" step 4): Heun steps of the coarsening
//! dynamics, vanishing bubbles, observations on the schedule, and the reason the run ended.
//! Failures end the run with an error value and keep everything observed so far.

use super::dynamics::Dynamics;
use super::foam::Foam;
use super::integrate::DT_FLOOR;
use super::observe::{Distribution, Sample, Schedule, Snapshot, Stop, distribution, exchange, sample, snapshot};
use super::params::ModelParams;
use super::partition::{BoxTooSmall, NeighbourList};
use super::prepare::{Preparation, PrepareError, prepare_until};
use super::registry::ModeStepper;
use super::removal::remove_vanishing;
use super::stepper::{StepError, StepStats};
use std::time::Instant;

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// t* reached t_end.
    TEnd,
    /// Fewer than n_min bubbles were left.
    NMin,
    /// Quasistatic mode: gas exchange stopped (an unjammed packing at κ = 0; docs/model.md, "Integration").
    Arrested,
    /// The largest bubble outgrew the periodic box: its neighbour cutoff passed half the
    /// box, so the minimum-image pair sums no longer hold. Like n_min, a limit of the
    /// system's size, not a failure: the replica was still coarsening.
    BoxLimit,
    /// The run failed; the message says why.
    Failed(RunError),
}

impl End {
    pub fn reason(&self) -> &'static str {
        match self {
            End::TEnd => "t_end",
            End::NMin => "n_min",
            End::Arrested => "arrested",
            End::BoxLimit => "box_limit",
            End::Failed(_) => "error",
        }
    }
    pub fn error(&self) -> Option<String> {
        match self {
            End::Failed(e) => Some(e.to_string()),
            _ => None,
        }
    }
}

/// How a run ends on an error: the box limit is an end of its own, everything else a failure.
fn end_on(e: RunError) -> End {
    match e {
        RunError::Box(_) | RunError::Step(StepError::BoxTooSmall(_)) => End::BoxLimit,
        e => End::Failed(e),
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    #[error("integrator: {0}")]
    Step(#[from] StepError),
    #[error("neighbour list: {0}")]
    Box(#[from] BoxTooSmall),
    #[error("wall-time budget of {limit} s exhausted at t* = {t_star}")]
    WallTime { limit: f64, t_star: f64 },
    #[error("invalid parameters: {0}")]
    Params(#[from] super::params::ParamError),
    /// The preparation failed (a stop is not a failure: `Outcome::Interrupted`).
    #[error(transparent)]
    Preparation(PrepareError),
}

/// Everything a replica produced.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutput {
    pub preparation: Option<Preparation>,
    pub samples: Vec<Sample>,
    pub distributions: Vec<Distribution>,
    pub snapshots: Vec<Snapshot>,
    pub end: End,
    pub t_star_final: f64,
    pub steps: StepStats,
    pub removed: usize,
    /// Quasistatic mode: t* at which the exchange fell below the arrest threshold for good
    /// (the run then ended `ARREST_SPAN` later).
    pub t_star_arrest: Option<f64>,
}

/// What a caller's hook tells a run after each step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    /// Stop here and hand the state back (to be checkpointed and resumed later).
    Suspend,
}

/// A run either finished, was suspended by its hook, or was stopped while it prepared its
/// packing (nothing to keep: a rerun prepares again, to the same bits).
#[derive(Clone, Debug)]
pub enum Outcome {
    Finished(Box<RunOutput>),
    Suspended(Box<Coarsening>),
    Interrupted,
}

/// A replica's coarsening in progress: everything its future depends on and everything it
/// has observed so far. Resuming a deserialized copy gives, bit for bit, what the
/// uninterrupted run gives: the integrator's next step size and the neighbour list's pair
/// order (the order of every force sum) are part of it. The random stream is not: it is
/// used only by the preparation, which is over once a `Coarsening` exists.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Coarsening {
    pub foam: Foam,
    list: NeighbourList,
    /// The dynamics mode's stepper (`registry`).
    stepper: ModeStepper,
    /// The stepper's clock: mechanical time t (t* = ε_K t) when overdamped, t* when
    /// quasistatic.
    t: f64,
    /// Index of the next output stop.
    next: usize,
    initial_volume: f64,
    /// Engine seconds spent on this replica so far, in every process (the wall-time budget
    /// spans restarts).
    pub seconds: f64,
    preparation: Option<Preparation>,
    samples: Vec<Sample>,
    distributions: Vec<Distribution>,
    snapshots: Vec<Snapshot>,
    steps: StepStats,
    removed: usize,
}

impl Coarsening {
    /// The start of coarsening of a prepared foam at t* = 0.
    pub fn new(p: &ModelParams, foam: Foam, preparation: Option<Preparation>) -> Self {
        Coarsening {
            initial_volume: foam.total_volume(),
            foam,
            list: NeighbourList::new(p.skin_length()),
            stepper: ModeStepper::new(p),
            t: 0.0,
            next: 0,
            seconds: 0.0,
            preparation,
            samples: vec![],
            distributions: vec![],
            snapshots: vec![],
            steps: StepStats::default(),
            removed: 0,
        }
    }

    /// Coarsening time reached.
    pub fn t_star(&self, p: &ModelParams) -> f64 {
        self.t / self.stepper.get().clock_per_t_star(p)
    }

    /// The samples recorded so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Run on until the end or until `hook` (called after every step) says suspend.
    pub fn advance(
        mut self,
        p: &ModelParams,
        schedule: &Schedule,
        progress: &mut dyn FnMut(&Sample),
        hook: &mut dyn FnMut(&Coarsening) -> Control,
    ) -> Outcome {
        let (started, seconds) = (Instant::now(), self.seconds);
        let dy = self.stepper.get().dynamics(p);
        // the vectorised kernels of a replica on several threads read a gathered table
        self.list.set_exec(dy.exec);
        let f0 = p.mean_radius;
        let mut force = Vec::new();
        let stops = schedule.stops(p.t_end);
        let to_clock = self.stepper.get().clock_per_t_star(p);
        let mut new_index = Vec::new();
        let end = loop {
            // the quasistatic state is observed at force balance
            if let Err(e) = self.stepper.get_mut().balance(f0, &mut self.foam, &mut self.list) {
                break end_on(e.into());
            }
            // record every stop we are at
            if let Err(e) = self.record_stops(&stops, to_clock, f0, p, &mut force, progress) {
                break end_on(e);
            }
            if self.next >= stops.len() {
                break End::TEnd;
            }
            if self.foam.len() < p.n_min {
                break End::NMin;
            }
            if self.stepper.get().arrested(self.t).is_some() {
                break End::Arrested;
            }
            let t_next = stops[self.next].t_star * to_clock;
            let stepped = self
                .stepper
                .get_mut()
                .step(&dy, f0, &mut self.foam, &mut self.list, self.t, t_next - self.t);
            let h = match stepped {
                Ok(h) => h,
                Err(e) => break end_on(e.into()),
            };
            self.land(h, t_next);
            self.remove_vanished(p, &mut new_index);
            // a clock read costs nothing beside a step over every pair
            self.seconds = seconds + started.elapsed().as_secs_f64();
            if p.wall_time_limit > 0.0 && self.seconds > p.wall_time_limit {
                break End::Failed(RunError::WallTime {
                    limit: p.wall_time_limit,
                    t_star: self.t / to_clock,
                });
            }
            if hook(&self) == Control::Suspend {
                return Outcome::Suspended(Box::new(self));
            }
        };
        Outcome::Finished(Box::new(self.finish(end, p, schedule, f0, &mut force)))
    }

    /// Record a sample (and the distributions and snapshots due) at every stop the clock
    /// has reached; the integrator's statistics restart at each.
    fn record_stops(
        &mut self,
        stops: &[Stop],
        to_clock: f64,
        f0: f64,
        p: &ModelParams,
        force: &mut Vec<[f64; 2]>,
        progress: &mut dyn FnMut(&Sample),
    ) -> Result<(), RunError> {
        while self.next < stops.len() && self.t >= stops[self.next].t_star * to_clock {
            let st = stops[self.next];
            let s = self.observe(st.t_star, f0, p, force)?;
            progress(&s);
            self.samples.push(s);
            if st.distribution {
                self.distributions.push(distribution(st.t_star, &self.foam));
            }
            if st.snapshot {
                self.snapshots
                    .push(snapshot(st.t_star, &self.foam, &self.list.pairs, p.contact_tol));
            }
            // the integrator's statistics are those since the last sample
            let stats = self.stepper.get_mut().stats();
            self.steps.absorb(stats);
            *stats = StepStats::default();
            self.next += 1;
        }
        Ok(())
    }

    /// Advance the clock by the step `h` taken towards the stop at `t_next`: exactly onto
    /// the stop when the step was cut to reach it, or when it ended within round-off of it
    /// (a remaining sliver below the step floor would otherwise end the run with a
    /// step-size underflow).
    fn land(&mut self, h: f64, t_next: f64) {
        let t = self.t;
        let snap = 1e-12 * t_next.abs().max(1.0) + DT_FLOOR;
        self.t = if h >= t_next - t || t_next - (t + h) <= snap {
            t_next
        } else {
            t + h
        };
    }

    /// Remove the bubbles that vanished (the removal rule), and tell the list and the
    /// stepper.
    fn remove_vanished(&mut self, p: &ModelParams, new_index: &mut Vec<u32>) {
        let gone = remove_vanishing(&mut self.foam, p.removal, p.removal_threshold, new_index);
        if gone > 0 {
            self.removed += gone;
            self.list.follow_removal(new_index);
            self.stepper.get_mut().radii_changed();
        }
    }

    fn observe(
        &mut self,
        t_star: f64,
        f0: f64,
        p: &ModelParams,
        force: &mut Vec<[f64; 2]>,
    ) -> Result<Sample, BoxTooSmall> {
        let mut s = sample(
            t_star,
            f0,
            p.contact_tol,
            &self.foam,
            &mut self.list,
            self.initial_volume,
            self.removed,
            *self.stepper.get_mut().stats(),
            force,
        )?;
        // the same gas terms the dynamics integrates
        let d = Dynamics::from_params(p);
        s.exchange = exchange(&self.foam, &self.list.pairs, &d.continuous, d.films);
        Ok(s)
    }

    /// The final state is always observed once.
    fn finish(
        mut self,
        end: End,
        p: &ModelParams,
        schedule: &Schedule,
        f0: f64,
        force: &mut Vec<[f64; 2]>,
    ) -> RunOutput {
        let t_star_final = self.t_star(p);
        let arrest = if end == End::Arrested {
            self.stepper.get().arrested(self.t)
        } else {
            None
        };
        if self.samples.last().is_none_or(|s| s.t_star < t_star_final) {
            if let Ok(s) = self.observe(t_star_final, f0, p, force) {
                self.samples.push(s);
            }
            let stats = *self.stepper.get_mut().stats();
            self.steps.absorb(&stats);
        }
        if schedule.final_state {
            if self.distributions.last().is_none_or(|d| d.t_star < t_star_final) {
                self.distributions.push(distribution(t_star_final, &self.foam));
            }
            if self.snapshots.last().is_none_or(|d| d.t_star < t_star_final) {
                self.snapshots
                    .push(snapshot(t_star_final, &self.foam, &self.list.pairs, p.contact_tol));
            }
        }
        RunOutput {
            preparation: self.preparation,
            samples: self.samples,
            distributions: self.distributions,
            snapshots: self.snapshots,
            end,
            t_star_final,
            steps: self.steps,
            removed: self.removed,
            t_star_arrest: arrest,
        }
    }
}

fn failed(e: RunError) -> RunOutput {
    RunOutput {
        preparation: None,
        samples: vec![],
        distributions: vec![],
        snapshots: vec![],
        end: End::Failed(e),
        t_star_final: 0.0,
        steps: StepStats::default(),
        removed: 0,
        t_star_arrest: None,
    }
}

/// Prepare a packing with the standard protocol (or take up `resume`), then coarsen it
/// until the end or until `hook` suspends it; `stopped` is asked while the packing is
/// prepared, which a hook cannot suspend (there is no state to hand back yet).
pub fn run_resumable(
    p: &ModelParams,
    schedule: &Schedule,
    resume: Option<Coarsening>,
    progress: &mut dyn FnMut(&Sample),
    hook: &mut dyn FnMut(&Coarsening) -> Control,
    stopped: &dyn Fn() -> bool,
) -> Outcome {
    if let Err(e) = p.validate() {
        return Outcome::Finished(Box::new(failed(e.into())));
    }
    let state = match resume {
        Some(c) => c,
        None => {
            let started = Instant::now();
            match prepare_until(p, stopped) {
                Ok((foam, prep)) => {
                    let mut c = Coarsening::new(p, foam, Some(prep));
                    c.seconds = started.elapsed().as_secs_f64();
                    c
                }
                Err(PrepareError::Stopped) => return Outcome::Interrupted,
                Err(e) => return Outcome::Finished(Box::new(failed(RunError::Preparation(e)))),
            }
        }
    };
    state.advance(p, schedule, progress, hook)
}

/// Run with a hook that never suspends.
fn to_the_end(go: impl FnOnce(&mut dyn FnMut(&Coarsening) -> Control) -> Outcome) -> RunOutput {
    match go(&mut |_| Control::Continue) {
        Outcome::Finished(out) => *out,
        Outcome::Suspended(_) | Outcome::Interrupted => unreachable!("a hook that never suspends"),
    }
}

/// Prepare a packing with the standard protocol, then coarsen it.
pub fn run(p: &ModelParams, schedule: &Schedule, progress: &mut dyn FnMut(&Sample)) -> RunOutput {
    to_the_end(|hook| run_resumable(p, schedule, None, progress, hook, &|| false))
}

/// Coarsen a prepared foam from t* = 0.
pub fn coarsen(p: &ModelParams, foam: Foam, schedule: &Schedule, progress: &mut dyn FnMut(&Sample)) -> RunOutput {
    to_the_end(|hook| Coarsening::new(p, foam, None).advance(p, schedule, progress, hook))
}
