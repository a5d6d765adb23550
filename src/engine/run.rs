//! One replica from t* = 0 to its end (MODEL.md §6 step 4): Heun steps of the coarsening
//! dynamics, vanishing bubbles, observations on the schedule, and the reason the run ended.
//! Failures end the run with an error value and keep everything observed so far.

use super::dynamics::Dynamics;
use super::foam::Foam;
use super::integrate::{DT_FLOOR, Heun, StepError, StepStats};
use super::observe::{Distribution, Sample, Schedule, Snapshot, distribution, sample, snapshot};
use super::params::ModelParams;
use super::partition::{BoxTooSmall, NeighbourList};
use super::prepare::{Preparation, prepare};
use super::removal::remove_vanishing;
use std::time::Instant;

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// t* reached t_end.
    TEnd,
    /// Fewer than n_min bubbles were left.
    NMin,
    /// The run failed; the message says why.
    Failed(RunError),
}

impl End {
    pub fn reason(&self) -> &'static str {
        match self {
            End::TEnd => "t_end",
            End::NMin => "n_min",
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
}

/// Prepare a packing with the standard protocol, then coarsen it.
pub fn run(p: &ModelParams, schedule: &Schedule, progress: &mut dyn FnMut(&Sample)) -> RunOutput {
    let started = Instant::now();
    let fail = |e: RunError| RunOutput {
        preparation: None,
        samples: vec![],
        distributions: vec![],
        snapshots: vec![],
        end: End::Failed(e),
        t_star_final: 0.0,
        steps: StepStats::default(),
        removed: 0,
    };
    if let Err(e) = p.validate() {
        return fail(e.into());
    }
    let (foam, prep) = match prepare(p) {
        Ok(x) => x,
        Err(e) => return fail(e.into()),
    };
    let mut out = coarsen(p, foam, schedule, started, progress);
    out.preparation = Some(prep);
    out
}

/// Coarsen a prepared foam from t* = 0.
pub fn coarsen(
    p: &ModelParams,
    mut foam: Foam,
    schedule: &Schedule,
    started: Instant,
    progress: &mut dyn FnMut(&Sample),
) -> RunOutput {
    let dy = Dynamics::from_params(p);
    let mut list = NeighbourList::new(p.skin * p.mean_radius);
    let mut heun = Heun::new(p.relax_dt, p.tol);
    let mut force = Vec::new();
    let initial_volume = foam.total_volume();
    let stops = schedule.stops(p.t_end);
    let mut out = RunOutput {
        preparation: None,
        samples: vec![],
        distributions: vec![],
        snapshots: vec![],
        end: End::TEnd,
        t_star_final: 0.0,
        steps: StepStats::default(),
        removed: 0,
    };
    // mechanical time t, coarsening time t* = ε_K t
    let to_mech = 1.0 / p.eps_k;
    let mut t = 0.0f64;
    let mut next = 0usize;
    let mut interval = StepStats::default();
    let mut steps_since_clock = 0u32;
    let mut new_index = Vec::new();
    let observe = |t_star: f64,
                   foam: &Foam,
                   list: &mut NeighbourList,
                   removed: usize,
                   steps: StepStats,
                   force: &mut Vec<[f64; 2]>| {
        sample(
            t_star,
            dy.f0,
            p.contact_tol,
            foam,
            list,
            initial_volume,
            removed,
            steps,
            force,
        )
    };
    let end = 'run: loop {
        // record every stop we are at
        while next < stops.len() && t >= stops[next].t_star * to_mech {
            let st = stops[next];
            match observe(st.t_star, &foam, &mut list, out.removed, interval, &mut force) {
                Ok(s) => {
                    progress(&s);
                    out.samples.push(s);
                }
                Err(e) => break 'run End::Failed(e.into()),
            }
            if st.distribution {
                out.distributions.push(distribution(st.t_star, &foam));
            }
            if st.snapshot {
                out.snapshots.push(snapshot(st.t_star, &foam));
            }
            out.steps.absorb(&interval);
            interval = StepStats::default();
            next += 1;
        }
        if next >= stops.len() {
            break End::TEnd;
        }
        if foam.len() < p.n_min {
            break End::NMin;
        }
        let t_next = stops[next].t_star * to_mech;
        heun.stats = interval;
        let h = match heun.step(&dy, &mut foam, &mut list, t_next - t) {
            Ok(h) => h,
            Err(e) => break End::Failed(e.into()),
        };
        interval = heun.stats;
        // land exactly on the stop when the step was cut to reach it, or when it ended
        // within round-off of it (a remaining sliver below the step floor would otherwise
        // end the run with a step-size underflow)
        let snap = 1e-12 * t_next.abs().max(1.0) + DT_FLOOR;
        t = if h >= t_next - t || t_next - (t + h) <= snap {
            t_next
        } else {
            t + h
        };
        let gone = remove_vanishing(&mut foam, p.removal, p.removal_threshold, &mut new_index);
        if gone > 0 {
            out.removed += gone;
            list.follow_removal(&new_index);
        }
        steps_since_clock += 1;
        if p.wall_time_limit > 0.0 && steps_since_clock >= 256 {
            steps_since_clock = 0;
            if started.elapsed().as_secs_f64() > p.wall_time_limit {
                break End::Failed(RunError::WallTime {
                    limit: p.wall_time_limit,
                    t_star: t / to_mech,
                });
            }
        }
    };
    out.t_star_final = t / to_mech;
    // the final state is always observed once
    if out.samples.last().is_none_or(|s| s.t_star < out.t_star_final) {
        if let Ok(s) = observe(out.t_star_final, &foam, &mut list, out.removed, interval, &mut force) {
            out.samples.push(s);
        }
        out.steps.absorb(&interval);
    }
    if schedule.final_state {
        if out.distributions.last().is_none_or(|d| d.t_star < out.t_star_final) {
            out.distributions.push(distribution(out.t_star_final, &foam));
        }
        if out.snapshots.last().is_none_or(|d| d.t_star < out.t_star_final) {
            out.snapshots.push(snapshot(out.t_star_final, &foam));
        }
    }
    out.end = end;
    out
}
