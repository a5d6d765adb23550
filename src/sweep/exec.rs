//! Running a sweep: the replicas not yet complete, most expensive first, on a rayon pool of
//! `jobs` threads; each replica is written as soon as it ends, its completion record last,
//! so that an interrupted sweep resumes where it was. A long replica also writes its whole
//! state as a checkpoint every `checkpoint_every` and when asked to stop (SIGTERM, SIGINT),
//! and a rerun takes it up from there, bit-identically.

use super::checkpointed::{Checkpointing, Ended, run_checkpointed};
use super::expand::Replica;
use super::manifest::{Manifest, MechanicsSpec, Pairing};
use super::preparations::PreparationCache;
use crate::engine::foam::Foam;
use crate::engine::run::Coarsening;
use crate::engine::run::RunOutput;
use crate::engine::space::PeriodicBox;
use crate::mechanics::response::{Response, ResponseSpec, respond};
use crate::store::dataset::{Dataset, PartState};
use crate::store::lock::DirLock;
use crate::store::{StoreError, tables};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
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
    pub quiet: bool,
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
}

impl SweepError {
    /// Whether the sweep was refused before it touched any replica (another sweep's
    /// directory, a lock held or not a lock file), so that there is nothing to resume.
    pub fn before_any_work(&self) -> bool {
        use crate::store::lock::LockError;
        matches!(
            self,
            SweepError::NotOurs(_) | SweepError::Lock(LockError::Held { .. } | LockError::NotALockFile { .. })
        )
    }
}

/// How often a sweep whose log is not a terminal prints a progress line.
const HEARTBEAT: Duration = Duration::from_secs(180);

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

/// Run one replica (from its checkpoint if it has one) and write it; Err only when the
/// store fails. `progress` sees the fraction t*/t_end reached at every output time.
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
        let got = cache.get(&r.params, &mut |why| {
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
    let mut seen = |s: &crate::engine::observe::Sample| progress((s.t_star / r.params.t_end).clamp(0.0, 1.0));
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
fn probe(
    p: &crate::engine::params::ModelParams,
    spec: &MechanicsSpec,
    out: &RunOutput,
) -> Vec<(f64, Result<Response, String>)> {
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
/// directory belongs to another sweep or holds foreign files (unless `--claim`), or its
/// lock path is a link or is held by a live process.
pub fn refusal(m: &Manifest, o: &Options) -> Option<SweepError> {
    if !o.claim
        && let Err(e) = Dataset::open(&o.out).ownership(&m.name)
    {
        return Some(SweepError::NotOurs(e));
    }
    if o.shard.is_none() && o.out.is_dir() {
        return DirLock::acquire(&o.out).err().map(SweepError::Lock);
    }
    None
}

/// Run the plan (or, with `o.shard`, its share): a local sweep locks the directory, writes the
/// manifest and assembles `runs.parquet`; a shard writes only its own replicas' files.
pub fn run_sweep(m: &Manifest, src: &str, plan: &[Replica], o: &Options) -> Result<Report, SweepError> {
    let started = Instant::now();
    if !o.claim {
        Dataset::open(&o.out).ownership(&m.name).map_err(SweepError::NotOurs)?;
    }
    let ds = Dataset::create(&o.out)?;
    let full_plan = plan;
    let shard_plan;
    let (lock, plan) = match o.shard {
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
            shard_plan = super::shard::shard(plan, i, n);
            let ids: Vec<&str> = shard_plan.iter().map(|r| r.run_id.as_str()).collect();
            ds.clean_temporaries_of(&ids)?;
            (None, &shard_plan[..])
        }
    };

    let selected = plan
        .iter()
        .filter(|r| o.only.as_ref().is_none_or(|s| s.contains(&r.run_id)))
        .count();
    let todo = pending(m, plan, &ds, o);
    let mut report = Report {
        planned: selected,
        skipped: selected - todo.len(),
        ..Report::default()
    };

    // the bar advances by cost, so that its ETA weighs the expensive replicas that run first
    const UNITS: u64 = 10_000;
    let total_cost: f64 = todo.iter().map(|r| r.cost()).sum::<f64>().max(f64::MIN_POSITIVE);
    let done_cost = Mutex::new(0.0f64);
    let pb = ProgressBar::new(UNITS);
    let tty = std::io::stderr().is_terminal();
    if o.quiet || !tty {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {msg} · ETA {eta} (by cost and t*/t_end)")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let (done, failed, running) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    let n_todo = todo.len();
    let counts = || {
        let (d, f) = (done.load(Ordering::Relaxed), failed.load(Ordering::Relaxed));
        format!(
            "{}/{n_todo} ended · {d} ok · {f} failed · {} running",
            d + f,
            running.load(Ordering::Relaxed)
        )
    };
    let msg = |pb: &ProgressBar| pb.set_message(counts());
    // the cost done so far: that of ended replicas, plus each running replica's cost times
    // the fraction t*/t_end it has reached (stored as f64 bits, one slot per replica)
    let partial: Vec<AtomicU64> = (0..todo.len()).map(|_| AtomicU64::new(0)).collect();
    let cost_done = || {
        *done_cost.lock().expect("lock")
            + partial
                .iter()
                .map(|c| f64::from_bits(c.load(Ordering::Relaxed)))
                .sum::<f64>()
    };
    // remaining time from the cost done so far (unknown before any replica has progressed)
    let eta = || {
        let f = cost_done() / total_cost;
        if f <= 0.0 {
            "unknown".to_string()
        } else {
            super::select::duration(started.elapsed().as_secs_f64() * (1.0 - f) / f)
        }
    };
    let stamp = || {
        let s = started.elapsed().as_secs();
        format!("[+{:02}:{:02}:{:02}]", s / 3600, s / 60 % 60, s % 60)
    };
    msg(&pb);
    let failures = Mutex::new(vec![]);
    let suspended = Mutex::new(vec![]);
    let discarded = Mutex::new(vec![]);
    let not_started = AtomicUsize::new(0);
    // paired replicas share their packings: each is prepared once, by whichever needs it first
    let cache = match m.pairing {
        Pairing::Preparation => Some(PreparationCache::new(&o.out)?),
        Pairing::None => None,
    };
    let reused = AtomicUsize::new(0);
    let store_error: Mutex<Option<StoreError>> = Mutex::new(None);
    let lock_lost = Mutex::new(None);
    // set by a signal, or by a failed write (a full disk): the running replicas checkpoint
    // and stop rather than compute for hours what could not be stored
    let stop = o.stop.clone().unwrap_or_default();
    let log = &|line: String| {
        if o.quiet {
        } else if tty {
            pb.println(line)
        } else {
            crate::errln!("{line}")
        }
    };
    let shared = Shared {
        m,
        ds: &ds,
        o,
        log,
        stop: &stop,
        discarded: &discarded,
        cache: cache.as_ref(),
        reused: &reused,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(o.jobs.max(1)).build()?;
    let finished = AtomicBool::new(false);
    std::thread::scope(|scope| {
        // a log that is not a terminal gets a line every HEARTBEAT even while long replicas run
        if !tty && !o.quiet {
            scope.spawn(|| {
                let mut last = Instant::now();
                while !finished.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(200));
                    if last.elapsed() >= HEARTBEAT {
                        last = Instant::now();
                        log(format!("{} {} · ETA {}", stamp(), counts(), eta()));
                    }
                }
            });
        }
        let last_assembly = Mutex::new(Instant::now());
        pool.install(|| {
            todo.par_iter().enumerate().for_each(|(k, r)| {
                if let Some(Err(e)) = lock.as_ref().map(DirLock::still_held) {
                    log(format!("  {e}"));
                    stop.store(true, Ordering::Relaxed);
                    lock_lost.lock().expect("lock").get_or_insert(e);
                }
                if stop.load(Ordering::Relaxed) {
                    not_started.fetch_add(1, Ordering::Relaxed);
                    return;
                }
                running.fetch_add(1, Ordering::Relaxed);
                msg(&pb);
                let t0 = Instant::now();
                let progress = |f: f64| {
                    partial[k].store((r.cost() * f).to_bits(), Ordering::Relaxed);
                    pb.set_position((cost_done() / total_cost * UNITS as f64) as u64);
                };
                let res = run_one(&shared, r, &progress);
                partial[k].store(0, Ordering::Relaxed);
                running.fetch_sub(1, Ordering::Relaxed);
                *done_cost.lock().expect("lock") += r.cost();
                if o.shard.is_none() && matches!(res, Ok(Turn::Done) | Ok(Turn::Failed(_))) {
                    // one writer at a time; the table is replaced atomically under readers
                    let mut last = last_assembly.lock().expect("lock");
                    if last.elapsed() >= o.runs_every {
                        if let Err(e) = assemble(m, full_plan, &ds) {
                            log(format!("  runs.parquet not refreshed (it is at the end): {e}"));
                        }
                        *last = Instant::now();
                    }
                }
                match res {
                    Ok(Turn::Done) => {
                        done.fetch_add(1, Ordering::Relaxed);
                        if !tty {
                            log(format!(
                                "{} {} · done {} {} replica {} ({:.1} s) · ETA {}",
                                stamp(),
                                counts(),
                                r.run_id,
                                r.point_label(),
                                r.replica,
                                t0.elapsed().as_secs_f64(),
                                eta()
                            ));
                        }
                    }
                    Ok(Turn::Suspended(t_star)) => {
                        log(format!("  checkpointed {} at t* = {t_star:.6}", r.run_id));
                        suspended.lock().expect("lock").push((r.run_id.clone(), t_star));
                    }
                    Ok(Turn::Failed(e)) => {
                        failed.fetch_add(1, Ordering::Relaxed);
                        log(format!(
                            "  FAILED {} {} replica {}: {e}",
                            r.run_id,
                            r.point_label(),
                            r.replica
                        ));
                        failures
                            .lock()
                            .expect("lock")
                            .push((r.run_id.clone(), r.point_label(), e));
                    }
                    Err(e) => {
                        log(format!("  STORE ERROR {}: {e}", r.run_id));
                        stop.store(true, Ordering::Relaxed);
                        store_error.lock().expect("lock").get_or_insert(e);
                    }
                }
                pb.set_position((cost_done() / total_cost * UNITS as f64) as u64);
                msg(&pb);
            })
        });
        finished.store(true, Ordering::Relaxed);
    });
    pb.finish_and_clear();
    if let Some(e) = store_error.into_inner().expect("lock") {
        return Err(e.into());
    }
    if let Some(e) = lock_lost.into_inner().expect("lock") {
        return Err(e.into());
    }
    if o.shard.is_none() {
        assemble(m, full_plan, &ds)?;
    }
    let mut f = failures.into_inner().expect("lock");
    f.sort();
    report.failed = f;
    let mut sus = suspended.into_inner().expect("lock");
    sus.sort_by(|a, b| a.0.cmp(&b.0));
    report.suspended = sus;
    report.not_started = not_started.into_inner();
    report.reused_preparations = reused.into_inner();
    report.ran = todo.len() - report.not_started - report.suspended.len();
    let mut d = discarded.into_inner().expect("lock");
    d.sort();
    report.discarded_checkpoints = d;
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}
