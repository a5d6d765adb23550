//! One replica run with checkpoints: resumed from its checkpoint file when a usable one is
//! there, saved every so often and when a stop is requested (then suspended). Shared by
//! `wetfoam sweep` (one per replica) and `wetfoam run`.

use crate::engine::observe::{Sample, Schedule};
use crate::engine::params::ModelParams;
use crate::engine::run::{Coarsening, Control, Outcome, RunOutput, run_resumable};
use crate::store::{StoreError, checkpoint, dataset};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Exit code of `sweep` or `run` stopped by SIGTERM, SIGINT or SIGHUP after checkpointing
/// (EX_TEMPFAIL: rerun the same command to resume; the Slurm scripts requeue on it).
pub const EXIT_CHECKPOINTED: i32 = 75;

/// Where and when one replica checkpoints.
pub struct Checkpointing<'a> {
    pub path: &'a Path,
    pub run_id: &'a str,
    /// Save this often while running (None: only on a stop).
    pub every: Option<Duration>,
    /// Set (by a signal handler) to checkpoint and suspend.
    pub stop: Option<&'a AtomicBool>,
}

pub enum Ended {
    /// The replica ran to its end; `seconds` is its engine time over every process.
    Finished { out: Box<RunOutput>, seconds: f64 },
    /// Checkpointed at this t* and suspended on request.
    Suspended { t_star: f64 },
    /// Stopped on request while it prepared its packing: nothing to checkpoint, a rerun
    /// prepares again (to the same bits).
    Interrupted,
}

/// Everything a checkpoint's state depends on besides the program: the parameters of the
/// replica's identity with its seed, and the output schedule. Settings outside the identity
/// (`threads`) change no bit of the result, so a checkpoint resumes under any of them.
fn spec_hash(p: &ModelParams, schedule: &Schedule) -> String {
    let mut h = blake3::Hasher::new();
    h.update(p.identity_toml().as_bytes());
    h.update(&p.seed.to_le_bytes());
    h.update(&postcard::to_stdvec(schedule).expect("a schedule serializes"));
    h.finalize().to_hex().to_string()
}

/// What a checkpoint or a cached preparation records of the build that wrote it, and must
/// share with the build that reads it: the engine's fingerprint (build.rs: its source, the
/// state's serialized form, the locked crates, the compiler and its settings), not the
/// commit, so that a change elsewhere leaves every resume possible.
pub fn program() -> String {
    format!("wetfoam engine {}", env!("WETFOAM_ENGINE"))
}

/// Why a checkpoint whose header is `h` cannot resume replica `run_id` of `p` and
/// `schedule`, or None when it can: the one rule the sweep resumes by and `status` reports.
pub fn refusal(h: &checkpoint::Header, run_id: &str, p: &ModelParams, schedule: &Schedule) -> Option<String> {
    refusal_for(h, run_id, &spec_hash(p, schedule))
}

fn refusal_for(h: &checkpoint::Header, run_id: &str, spec: &str) -> Option<String> {
    if h.run_id != run_id {
        Some(format!("written for replica {}", h.run_id))
    } else if h.spec_hash != spec {
        Some("written for other parameters or output times".to_string())
    } else if h.program != program() {
        Some(format!(
            "written by {} (this is {}): resuming would not be bit-identical",
            h.program,
            program()
        ))
    } else {
        None
    }
}

/// The state to resume from, if a usable checkpoint exists; one that cannot be used is
/// moved aside (`dataset::stale_path`), and `discard` told why and where it went.
fn resumable(c: &Checkpointing<'_>, spec: &str, discard: &mut dyn FnMut(String)) -> Option<Coarsening> {
    if !c.path.exists() {
        return None;
    }
    let why = match checkpoint::read::<Coarsening>(c.path) {
        Ok((h, state)) => match refusal_for(&h, c.run_id, spec) {
            Some(why) => why,
            None => return Some(state),
        },
        Err(e) => e.to_string(),
    };
    let kept = dataset::stale_path(c.path);
    match std::fs::rename(c.path, &kept) {
        Ok(()) => discard(format!("{why}; kept as {}", kept.display())),
        Err(e) => {
            // a checkpoint that can be neither used nor moved is left where it is; the
            // replica's next checkpoint replaces it
            discard(format!("{why}; could not be moved aside ({e})"))
        }
    }
    None
}

/// Run (or resume) one replica. Without a checkpoint to resume, `fresh` may provide the
/// start at t* = 0 (a cached preparation); when it gives None the replica prepares its
/// packing itself. On resuming, `progress` first sees the samples recorded before, so that
/// a progress display shows the whole history. Err only when the checkpoint asked for by a
/// stop cannot be written, or when `fresh` fails.
pub fn run_checkpointed(
    p: &ModelParams,
    schedule: &Schedule,
    c: &Checkpointing<'_>,
    fresh: &mut dyn FnMut() -> Result<Option<Coarsening>, StoreError>,
    progress: &mut dyn FnMut(&Sample),
    log: &dyn Fn(String),
    discard: &mut dyn FnMut(String),
) -> Result<Ended, StoreError> {
    let t0 = Instant::now();
    let spec = spec_hash(p, schedule);
    let resume = resumable(c, &spec, discard);
    // engine seconds of earlier processes
    let before = resume.as_ref().map_or(0.0, |s| s.seconds);
    if let Some(s) = &resume {
        log(format!("  resume {} at t* = {:.6}", c.run_id, s.t_star(p)));
        s.samples().iter().for_each(&mut *progress);
    }
    let resume = match resume {
        Some(s) => Some(s),
        None => fresh()?,
    };
    let save = |s: &Coarsening| {
        let header = checkpoint::Header {
            run_id: c.run_id.to_string(),
            program: program(),
            spec_hash: spec.clone(),
            t_star: s.t_star(p),
            bubbles: s.foam.len() as u64,
            written_unix: checkpoint::unix_now(),
        };
        checkpoint::write(c.path, &header, s)
    };
    let (mut last_save, mut calls, mut stop_error) = (Instant::now(), 0u32, None);
    let mut hook = |s: &Coarsening| {
        if c.stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
            if let Err(e) = save(s) {
                stop_error = Some(e);
            }
            return Control::Suspend;
        }
        calls += 1;
        if let Some(every) = c.every
            && calls.is_multiple_of(16)
            && last_save.elapsed() >= every
        {
            // a failed periodic checkpoint (full disk) must not end a run that may still
            // finish: the previous checkpoint stands and the next attempt may succeed
            match save(s) {
                // also the heartbeat of a long replica in the log
                Ok(()) => log(format!(
                    "  checkpoint {} at t* = {:.4} of {}, {} bubbles",
                    c.run_id,
                    s.t_star(p),
                    p.t_end,
                    s.foam.len()
                )),
                Err(e) => log(format!("  checkpoint of {} not written: {e}", c.run_id)),
            }
            last_save = Instant::now();
        }
        Control::Continue
    };
    let stopped = || c.stop.is_some_and(|f| f.load(Ordering::Relaxed));
    match run_resumable(p, schedule, resume, progress, &mut hook, &stopped) {
        Outcome::Finished(out) => Ok(Ended::Finished {
            out,
            seconds: before + t0.elapsed().as_secs_f64(),
        }),
        Outcome::Suspended(s) => match stop_error {
            Some(e) => Err(e),
            None => Ok(Ended::Suspended { t_star: s.t_star(p) }),
        },
        Outcome::Interrupted => Ok(Ended::Interrupted),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint resumes under another thread count (threads change no bit of the
    /// result), never under another parameter, seed or output schedule.
    #[test]
    fn the_spec_covers_the_identity_and_nothing_else() {
        let p = ModelParams::default();
        let s = Schedule::default();
        let base = spec_hash(&p, &s);
        assert_eq!(
            spec_hash(
                &ModelParams {
                    threads: 4,
                    ..p.clone()
                },
                &s
            ),
            base
        );
        assert_ne!(spec_hash(&ModelParams { phi: 0.91, ..p.clone() }, &s), base);
        assert_ne!(
            spec_hash(
                &ModelParams {
                    seed: p.seed + 1,
                    ..p.clone()
                },
                &s
            ),
            base
        );
        assert_ne!(spec_hash(&p, &Schedule { n_log: 41, ..s.clone() }), base);
    }
}
