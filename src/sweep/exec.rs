//! Running a sweep: the replicas not yet complete, most expensive first, on a rayon pool of
//! `jobs` threads; each replica is written as soon as it ends, its completion record last,
//! so that an interrupted sweep resumes where it was. A long replica also writes its whole
//! state as a checkpoint every `checkpoint_every` and when asked to stop (SIGTERM, SIGINT),
//! and a rerun takes it up from there, bit-identically.

use super::checkpointed::{Checkpointing, Ended, run_checkpointed};
use super::expand::Replica;
use super::manifest::{Manifest, MechanicsSpec, Pairing};
use super::preparations::PreparationCache;
use super::watch::{SweepWatch, TurnEnd};
use crate::engine::foam::Foam;
use crate::engine::params::ModelParams;
use crate::engine::run::Coarsening;
use crate::engine::run::RunOutput;
use crate::engine::space::PeriodicBox;
use crate::mechanics::response::{Response, ResponseSpec, respond};
use crate::store::dataset::{Dataset, PartState};
use crate::store::lock::DirLock;
use crate::store::{StoreError, tables};
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub struct Options {
    pub out: PathBuf,
    /// Run only shard I of N (0-based) and write no shared file.
    pub shard: Option<(usize, usize)>,
    pub jobs: usize,
    pub force: bool,
    /// Run only these replicas (`--where`, `--run-id`); the runs table still covers the plan.
    pub only: Option<std::collections::BTreeSet<String>>,
    /// Leave failed replicas as they are instead of rerunning them.
    pub skip_failed: bool,
    /// Work in a directory that holds another sweep's results or files wetfoam does not
    /// write (they are left as they are).
    pub claim: bool,
    /// Write a running replica's checkpoint this often (None: only when stopped).
    pub checkpoint_every: Option<Duration>,
    /// Rewrite `runs.parquet` at most this often while replicas end, so that `fit`,
    /// `report` and the loaders read the replicas done so far during a long sweep (it is
    /// always written at the end; not in a shard, which writes no shared file).
    pub runs_every: Duration,
    /// Set (by a signal handler) to stop: running replicas checkpoint and return, no new
    /// replica starts. A failed write does the same.
    pub stop: Option<Arc<AtomicBool>>,
}

#[derive(Debug, Default)]
pub struct Report {
    pub planned: usize,
    pub skipped: usize,
    pub ran: usize,
    /// (run_id, point, error) of every failed replica.
    pub failed: Vec<(String, String, String)>,
    /// (run_id, t*) of every replica checkpointed and stopped before its end.
    pub suspended: Vec<(String, f64)>,
    /// Replicas not started because a stop was requested.
    pub not_started: usize,
    /// Replicas that started from a packing prepared before (by a paired replica).
    pub reused_preparations: usize,
    /// Checkpoints that could not be resumed from (and were discarded), with why.
    pub discarded_checkpoints: Vec<(String, String)>,
    pub wall_seconds: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Lock(#[from] crate::store::lock::LockError),
    #[error("cannot build a thread pool: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
    #[error("{0}; choose another --out, or pass --claim to work there anyway (nothing of it is removed)")]
    NotOurs(String),
    #[error(
        "{count} replicas in {dir} were run or checkpointed by an earlier build, whose default integrator was heun; \
         this build's default is rkc, under which they are new replicas that would start over. Name the integrator: \
         `integrator = \"heun\"` under [model] (or --set 'model.integrator=\"heun\"') resumes them; \
         `integrator = \"rkc\"` integrates them anew (the heun results stay in the directory)"
    )]
    EarlierDefault { count: usize, dir: String },
}

impl SweepError {
    /// Whether the sweep was refused before it touched any replica (another sweep's
    /// directory, a lock held or not a lock file), so that there is nothing to resume.
    pub fn before_any_work(&self) -> bool {
        use crate::store::lock::LockError;
        matches!(
            self,
            SweepError::NotOurs(_)
                | SweepError::EarlierDefault { .. }
                | SweepError::Lock(LockError::Held { .. } | LockError::NotALockFile { .. })
        )
    }
}

/// The part tables a replica of this manifest has besides the long ones.
pub fn expected_tables(m: &Manifest) -> &'static [&'static str] {
    if m.mechanics.is_some() {
        &crate::store::dataset::MECHANICS_TABLES
    } else {
        &[]
    }
}

fn metadata(m: &Manifest, r: &Replica) -> Vec<(String, String)> {
    vec![
        ("wetfoam.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("wetfoam.schema_version".into(), tables::SCHEMA_VERSION.into()),
        ("wetfoam.git_commit".into(), tables::GIT_COMMIT.into()),
        ("wetfoam.sweep".into(), m.name.clone()),
        ("wetfoam.manifest_hash".into(), m.hash.clone()),
        ("wetfoam.run_id".into(), r.run_id.clone()),
        ("wetfoam.seed".into(), r.seed.to_string()),
    ]
}

/// How one replica's turn ended.
enum Turn {
    Done,
    Failed(String),
    /// Checkpointed at this t* and stopped on request.
    Suspended(f64),
    /// Stopped on request while preparing its packing (nothing to checkpoint).
    Interrupted,
}

/// What every replica of one sweep run shares.
struct Shared<'a> {
    m: &'a Manifest,
    ds: &'a Dataset,
    o: &'a Options,
    log: &'a (dyn Fn(String) + Sync),
    stop: &'a AtomicBool,
    discarded: &'a Mutex<Vec<(String, String)>>,
    cache: Option<&'a PreparationCache>,
    /// Replicas that started from a packing prepared before.
    reused: &'a AtomicUsize,
}

/// How far a replica has come towards its end, in [0, 1], for the progress bar and the ETA.
/// A run ends at t_end or as soon as fewer than n_min bubbles are left, whichever comes
/// first, so this is the larger of the two fractions. Coarsening runs mostly end at n_min,
/// long before t_end, so t*/t_end alone made the ETA many times too long. (An arrest
/// cannot be foreseen; it only ends a run early.)
fn progress_fraction(p: &ModelParams, t_star: f64, bubbles: usize) -> f64 {
    let by_time = t_star / p.t_end;
    let to_lose = (p.n + 1).saturating_sub(p.n_min);
    let by_count = if to_lose == 0 {
        0.0
    } else {
        p.n.saturating_sub(bubbles) as f64 / to_lose as f64
    };
    by_time.max(by_count).clamp(0.0, 1.0)
}

/// Run one replica (from its checkpoint if it has one) and write it; Err only when the
/// store fails. `progress` sees the `progress_fraction` reached at every output time.
fn run_one(cx: &Shared<'_>, r: &Replica, progress: &dyn Fn(f64)) -> Result<Turn, StoreError> {
    let Shared {
        m,
        ds,
        o,
        log,
        stop,
        discarded,
        cache,
        reused,
    } = *cx;
    let turn_started = crate::store::checkpoint::unix_now();
    if o.force {
        ds.remove_checkpoint(&r.run_id)?;
    }
    let path = ds.checkpoint(&r.run_id);
    let c = Checkpointing {
        path: &path,
        run_id: &r.run_id,
        every: o.checkpoint_every,
        stop: Some(stop),
    };
    let mut fresh = || -> Result<Option<Coarsening>, StoreError> {
        let Some(cache) = cache else { return Ok(None) };
        let started = Instant::now();
        let stopped = || stop.load(Ordering::Relaxed);
        let got = cache.get(&r.params, &stopped, &mut |why| {
            log(format!("  preparation of {}: {why}", r.run_id))
        })?;
        Ok(got.map(|g| {
            if g.reused {
                reused.fetch_add(1, Ordering::Relaxed);
            }
            let mut s = Coarsening::new(&r.params, g.foam, Some(g.preparation));
            s.seconds = started.elapsed().as_secs_f64();
            s
        }))
    };
    let mut seen = |s: &crate::engine::observe::Sample| progress(progress_fraction(&r.params, s.t_star, s.n));
    let ended = run_checkpointed(&r.params, &m.schedule, &c, &mut fresh, &mut seen, log, &mut |why| {
        log(format!(
            "  checkpoint of {} discarded, replica restarts: {why}",
            r.run_id
        ));
        discarded.lock().expect("lock").push((r.run_id.clone(), why));
    })?;
    let (out, seconds) = match ended {
        Ended::Finished { out, seconds } => (out, seconds),
        Ended::Suspended { t_star } => return Ok(Turn::Suspended(t_star)),
        Ended::Interrupted => return Ok(Turn::Interrupted),
    };
    let provenance = tables::Provenance::here(turn_started);
    let point = r.point_label();
    let info = tables::RunInfo {
        run_id: &r.run_id,
        point: &point,
        params: &r.params,
        wall_seconds: seconds,
        sweep: &m.name,
        replica: r.replica,
        manifest_hash: &m.hash,
        provenance: &provenance,
    };
    let mut parts = vec![
        tables::timeseries(&r.run_id, &out),
        tables::distributions(&r.run_id, &out),
        tables::histograms(&r.run_id, &out),
        tables::snapshots(&r.run_id, &out),
    ];
    if let Some(spec) = &m.mechanics {
        let states = probe(&r.params, spec, &out);
        parts.push(tables::moduli(&r.run_id, &states));
        parts.push(tables::mechanics(&r.run_id, &spec.damping_name, &states));
    }
    ds.write_replica(&r.run_id, &parts, &tables::runs(&[(info, &out)]), &metadata(m, r))?;
    // the completion record is written: the checkpoint has served
    ds.remove_checkpoint(&r.run_id)?;
    Ok(match out.end.error() {
        Some(e) => Turn::Failed(e),
        None => Turn::Done,
    })
}

/// The linear response of the snapshots taken at the mechanics ages (docs/model.md, "Linear response").
fn probe(p: &ModelParams, spec: &MechanicsSpec, out: &RunOutput) -> Vec<(f64, Result<Response, String>)> {
    let rs = ResponseSpec {
        omegas: spec.omegas.clone(),
        damping: spec.damping,
        ftol: crate::engine::minimize::FIRE_FTOL,
        contact_tol: p.contact_tol,
        skin: p.skin_length(),
    };
    let mut states = vec![];
    for &age in &spec.ages {
        // ages past the end of the run have no state
        let Some(s) = out
            .snapshots
            .iter()
            .find(|s| (s.t_star - age).abs() <= 1e-12 * age.max(1.0))
        else {
            continue;
        };
        let foam = Foam::new(PeriodicBox { lx: s.lx, ly: s.ly }, s.pos.clone(), s.radius.clone());
        states.push((age, respond(&foam, p.mean_radius, &rs).map_err(|e| e.to_string())));
    }
    states
}

/// The merge step of a sharded sweep: the manifest beside its results and `runs.parquet`
/// assembled from every completion record of the plan. Returns the rows written.
pub fn merge(m: &Manifest, src: &str, plan: &[Replica], out: &std::path::Path) -> Result<usize, StoreError> {
    let ds = Dataset::create(out)?;
    ds.write_manifest(src, &m.hash)?;
    assemble(m, plan, &ds)
}

/// `runs.parquet` from the completion records of the plan that exist (orphans left out).
pub fn assemble(m: &Manifest, plan: &[Replica], ds: &Dataset) -> Result<usize, StoreError> {
    let ids: Vec<String> = plan.iter().map(|r| r.run_id.clone()).collect();
    ds.assemble_runs(&ids, &runs_metadata(m))
}

fn runs_metadata(m: &Manifest) -> Vec<(String, String)> {
    vec![
        ("wetfoam.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("wetfoam.schema_version".into(), tables::SCHEMA_VERSION.into()),
        ("wetfoam.sweep".into(), m.name.clone()),
        ("wetfoam.manifest_hash".into(), m.hash.clone()),
    ]
}

/// The replicas of `plan` a run with these options would start, in the order it starts
/// them (most expensive first, ties by identity): those selected, not complete (unless
/// `force`) and not failed when `skip_failed`.
pub fn pending<'a>(m: &Manifest, plan: &'a [Replica], ds: &Dataset, o: &Options) -> Vec<&'a Replica> {
    let mut todo: Vec<&Replica> = plan
        .iter()
        .filter(|r| o.only.as_ref().is_none_or(|s| s.contains(&r.run_id)))
        .filter(|r| {
            o.force
                || match ds.state_expecting(&r.run_id, expected_tables(m)) {
                    PartState::Done => false,
                    PartState::Failed(_) => !o.skip_failed,
                    PartState::Missing | PartState::Corrupt(_) => true,
                }
        })
        .collect();
    todo.sort_by(|a, b| b.cost().total_cmp(&a.cost()).then_with(|| a.run_id.cmp(&b.run_id)));
    todo
}

/// Why a sweep with these options may not start in its directory at all, for `--dry-run`:
/// the refusals `run_sweep` makes before any work (`SweepError::before_any_work`): the
/// directory belongs to another sweep or holds foreign files (unless `--claim`), it holds
/// this manifest's work under the earlier default integrator (`earlier_default`), or its
/// lock path is a link or is held by a live process.
pub fn refusal(m: &Manifest, plan: &[Replica], o: &Options) -> Option<SweepError> {
    if !o.claim
        && let Err(e) = Dataset::open(&o.out).ownership(&m.name)
    {
        return Some(SweepError::NotOurs(e));
    }
    if let Some(e) = earlier_default(m, plan, o) {
        return Some(e);
    }
    if o.shard.is_none() && o.out.is_dir() {
        return DirLock::acquire(&o.out).err().map(SweepError::Lock);
    }
    None
}

/// The refusal of a sweep that would start over what an earlier build began here: replicas
/// that leave the integrator to the default have new ids since that default became RKC2,
/// so their Heun records and checkpoints (`id_under_the_heun_default`) would be orphaned
/// and hours of work, or a resume, silently lost. Naming the integrator decides.
fn earlier_default(m: &Manifest, plan: &[Replica], o: &Options) -> Option<SweepError> {
    let count = earlier_default_work(m, plan, &Dataset::open(&o.out)).len();
    (count > 0).then(|| earlier_default_refusal(count, &o.out))
}

/// The refusal `sweep` makes for `count` replicas of the earlier default in `dir` (its
/// message is what `status`, `plan` and `slurm` say too).
pub fn earlier_default_refusal(count: usize, dir: &std::path::Path) -> SweepError {
    SweepError::EarlierDefault {
        count,
        dir: dir.display().to_string(),
    }
}

/// The ids of the plan's replicas that have records or checkpoints in `ds` under the id an
/// earlier build's default integrator (Heun) gave them (`id_under_the_heun_default`), and
/// none under their own: this manifest's work, not orphans, for `status` and `clean` too.
/// Once a replica has work of its own here (the user chose RKC2), its Heun twin is an
/// ordinary file of an earlier manifest.
pub fn earlier_default_work(m: &Manifest, plan: &[Replica], ds: &Dataset) -> Vec<String> {
    let has_work = |id: &str| ds.checkpoint(id).exists() || ds.part("runs", id).exists();
    plan.iter()
        .filter(|r| !has_work(&r.run_id))
        .filter_map(|r| super::expand::id_under_the_heun_default(m, r))
        .filter(|id| has_work(id))
        .collect()
}

/// Run the plan (or, with `o.shard`, its share, under that shard's own lock): a local sweep
/// locks the directory, writes the manifest and assembles `runs.parquet`; a shard writes
/// only its own replicas' files.
pub fn run_sweep(
    m: &Manifest,
    src: &str,
    plan: &[Replica],
    o: &Options,
    watch: &dyn SweepWatch,
) -> Result<Report, SweepError> {
    let started = Instant::now();
    if !o.claim {
        Dataset::open(&o.out).ownership(&m.name).map_err(SweepError::NotOurs)?;
    }
    if let Some(e) = earlier_default(m, plan, o) {
        return Err(e);
    }
    let ds = Dataset::create(&o.out)?;
    let shard_plan;
    let (lock, shard) = match o.shard {
        None => {
            let lock = DirLock::acquire(&o.out)?;
            ds.clean_temporaries()?;
            ds.write_manifest(src, &m.hash)?;
            // runs.parquet follows the manifest from now on: replicas of an earlier manifest
            // (orphans) leave it at once, not only when this sweep ends
            assemble(m, plan, &ds)?;
            (Some(lock), plan)
        }
        Some((i, n)) => {
            // before its temporaries are cleaned: they may be another copy's of this shard
            let lock = DirLock::acquire_shard(&o.out, i, n)?;
            shard_plan = super::shard::shard(plan, i, n);
            let ids: Vec<&str> = shard_plan.iter().map(|r| r.run_id.as_str()).collect();
            ds.clean_temporaries_of(&ids)?;
            (Some(lock), &shard_plan[..])
        }
    };
    let selected = shard
        .iter()
        .filter(|r| o.only.as_ref().is_none_or(|s| s.contains(&r.run_id)))
        .count();
    let todo = pending(m, shard, &ds, o);
    // paired replicas share their packings: each is prepared once, by whichever needs it first
    let cache = match m.pairing {
        Pairing::Preparation => Some(PreparationCache::new(&o.out)?),
        Pairing::None => None,
    };
    let turns = Turns::default();
    // set by a signal, or by a failed write (a full disk): the running replicas checkpoint
    // and stop rather than compute for hours what could not be stored
    let stop = o.stop.clone().unwrap_or_default();
    let log = &|line: String| watch.note(line);
    let shared = Shared {
        m,
        ds: &ds,
        o,
        log,
        stop: &stop,
        discarded: &turns.discarded,
        cache: cache.as_ref(),
        reused: &turns.reused,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(o.jobs.max(1)).build()?;
    watch.begin(&todo);
    let last_assembly = Mutex::new(Instant::now());
    let lose = |e: crate::store::lock::LockError| {
        watch.note(format!("  {e}"));
        stop.store(true, Ordering::Relaxed);
        turns.lock_lost.lock().expect("lock").get_or_insert(e);
    };
    let finished = AtomicBool::new(false);
    std::thread::scope(|scope| {
        // the lock is watched while replicas run, not only between them: a removed lock file
        // would let a second sweep take the directory, so the running replicas checkpoint
        // and stop within about a second of its loss
        // (the one check of the lock: a replica that starts in the second before a loss is
        // noticed stops with the others)
        let (finished, lose) = (&finished, &lose);
        let watcher = lock.as_ref().map(|l| {
            scope.spawn(move || {
                loop {
                    std::thread::park_timeout(LOCK_WATCH);
                    if finished.load(Ordering::Relaxed) {
                        break;
                    }
                    if let Err(e) = l.still_held() {
                        lose(e);
                        break;
                    }
                }
            })
        });
        pool.install(|| {
            todo.par_iter().enumerate().for_each(|(k, r)| {
                if stop.load(Ordering::Relaxed) {
                    turns.not_started.fetch_add(1, Ordering::Relaxed);
                    return;
                }
                watch.started(k);
                let t0 = Instant::now();
                let res = run_one(&shared, r, &|f| watch.advanced(k, f));
                if o.shard.is_none() && matches!(res, Ok(Turn::Done) | Ok(Turn::Failed(_))) {
                    refresh_runs(m, plan, &ds, o.runs_every, &last_assembly, watch);
                }
                turns.record(k, r, res, t0.elapsed().as_secs_f64(), watch, &stop);
            })
        });
        finished.store(true, Ordering::Relaxed);
        if let Some(w) = watcher {
            w.thread().unpark();
        }
    });
    watch.finish();

    if o.shard.is_none()
        && turns.store_error.lock().expect("lock").is_none()
        && turns.lock_lost.lock().expect("lock").is_none()
    {
        assemble(m, plan, &ds)?;
    }
    turns.report(selected, todo.len(), started)
}

/// What the replicas' turns left for the sweep's report, gathered from the worker threads.
#[derive(Default)]
struct Turns {
    failures: Mutex<Vec<(String, String, String)>>,
    suspended: Mutex<Vec<(String, f64)>>,
    discarded: Mutex<Vec<(String, String)>>,
    not_started: AtomicUsize,
    reused: AtomicUsize,
    store_error: Mutex<Option<StoreError>>,
    lock_lost: Mutex<Option<crate::store::lock::LockError>>,
}

/// How often a sweep checks, while replicas run, that it still holds its directory's lock.
const LOCK_WATCH: Duration = Duration::from_secs(1);

/// Rewrite runs.parquet if the last rewrite is `every` ago, so that readers see the replicas
/// ended so far (one writer at a time; the table is replaced atomically under readers).
fn refresh_runs(
    m: &Manifest,
    plan: &[Replica],
    ds: &Dataset,
    every: Duration,
    last: &Mutex<Instant>,
    watch: &dyn SweepWatch,
) {
    let mut last = last.lock().expect("lock");
    if last.elapsed() >= every {
        if let Err(e) = assemble(m, plan, ds) {
            watch.note(format!("  runs.parquet not refreshed (it is at the end): {e}"));
        }
        *last = Instant::now();
    }
}

impl Turns {
    /// How replica `k`'s turn ended, told to the watcher and kept for the report; a store
    /// error also stops the sweep.
    fn record(
        &self,
        k: usize,
        r: &Replica,
        res: Result<Turn, StoreError>,
        seconds: f64,
        watch: &dyn SweepWatch,
        stop: &AtomicBool,
    ) {
        match res {
            Ok(Turn::Done) => watch.ended(k, TurnEnd::Done, seconds),
            Ok(Turn::Suspended(t_star)) => {
                watch.ended(k, TurnEnd::Suspended(t_star), seconds);
                self.suspended.lock().expect("lock").push((r.run_id.clone(), t_star));
            }
            Ok(Turn::Interrupted) => {
                // it had not got past its preparation: as if not started
                watch.ended(k, TurnEnd::Interrupted, seconds);
                self.not_started.fetch_add(1, Ordering::Relaxed);
            }
            Ok(Turn::Failed(e)) => {
                watch.ended(k, TurnEnd::Failed(&e), seconds);
                self.failures
                    .lock()
                    .expect("lock")
                    .push((r.run_id.clone(), r.point_label(), e));
            }
            Err(e) => {
                watch.ended(k, TurnEnd::StoreError(&e.to_string()), seconds);
                stop.store(true, Ordering::Relaxed);
                self.store_error.lock().expect("lock").get_or_insert(e);
            }
        }
    }

    fn report(self, selected: usize, todo: usize, started: Instant) -> Result<Report, SweepError> {
        if let Some(e) = self.store_error.into_inner().expect("lock") {
            return Err(e.into());
        }
        if let Some(e) = self.lock_lost.into_inner().expect("lock") {
            return Err(e.into());
        }
        let sorted = |mut v: Vec<(String, String)>| {
            v.sort();
            v
        };
        let mut failed = self.failures.into_inner().expect("lock");
        failed.sort();
        let mut suspended = self.suspended.into_inner().expect("lock");
        suspended.sort_by(|a, b| a.0.cmp(&b.0));
        let not_started = self.not_started.into_inner();
        Ok(Report {
            planned: selected,
            skipped: selected - todo,
            ran: todo - not_started - suspended.len(),
            failed,
            suspended,
            not_started,
            reused_preparations: self.reused.into_inner(),
            discarded_checkpoints: sorted(self.discarded.into_inner().expect("lock")),
            wall_seconds: started.elapsed().as_secs_f64(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_is_the_nearer_of_the_two_ends() {
        let p = ModelParams {
            n: 2000,
            n_min: 500,
            t_end: 300.0,
            ..ModelParams::default()
        };
        assert_eq!(progress_fraction(&p, 0.0, 2000), 0.0);
        // the run ends once fewer than n_min are left, i.e. at 499 bubbles
        assert_eq!(progress_fraction(&p, 30.0, 499), 1.0);
        assert_eq!(progress_fraction(&p, 300.0, 1900), 1.0);
        // 1501 of the 1501 bubbles to lose, halfway in count and a tenth in time
        assert!((progress_fraction(&p, 30.0, 2000 - 750) - 750.0 / 1501.0).abs() < 1e-15);
        // a nearly unchanged count: t*/t_end rules
        assert!((progress_fraction(&p, 150.0, 1990) - 0.5).abs() < 1e-15);
        // n_min above n cannot happen in a valid manifest, and is not a division by zero
        let q = ModelParams { n_min: 3000, ..p };
        assert_eq!(progress_fraction(&q, 30.0, 2000), 0.1);
    }
}
