//! What a running sweep tells whoever watches it. The library reports events; the binary
//! owns their presentation (a bar on a terminal, timestamped lines in a log), as it owns
//! the one of a single run.

use super::expand::Replica;

/// How a replica's turn ended, as told to a watcher.
#[derive(Clone, Copy, Debug)]
pub enum TurnEnd<'a> {
    Done,
    Failed(&'a str),
    /// Checkpointed at this t* and stopped on request.
    Suspended(f64),
    /// Stopped on request while it prepared its packing: nothing was kept.
    Interrupted,
    /// Its results could not be stored; the sweep stops.
    StoreError(&'a str),
}

/// A sweep's events. `k` indexes the replicas that run, in the order `begin` counted them;
/// calls come from the sweep's worker threads.
pub trait SweepWatch: Sync {
    /// These replicas will run, replica `k` being `replicas[k]`.
    fn begin(&self, _replicas: &[&Replica]) {}
    /// Replica `k` starts its turn.
    fn started(&self, _k: usize) {}
    /// Replica `k` reached this fraction of its run (the larger of t*/t_end and the bubbles lost over those to lose before n_min).
    fn advanced(&self, _k: usize, _fraction: f64) {}
    /// Replica `k` ended its turn after `seconds`.
    fn ended(&self, _k: usize, _how: TurnEnd<'_>, _seconds: f64) {}
    /// A line worth keeping in the log: a checkpoint discarded, a failed refresh, a lost lock.
    fn note(&self, _line: String) {}
    /// Every replica has ended its turn (or will not start).
    fn finish(&self) {}
}

/// Tells no one.
pub struct Unwatched;

impl SweepWatch for Unwatched {}
