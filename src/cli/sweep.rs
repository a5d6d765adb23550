//! `wetfoam sweep`: run every replica of a manifest that is not complete yet.

use crate::Exit;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use wetfoam::sweep::{exec, expand, manifest, sets};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam sweep sweeps/smoke.toml\n  wetfoam sweep sweeps/phi-scan.toml -o /scratch/phi-scan -j 16\n  wetfoam sweep sweeps/smoke.toml --set model.n=400 --set 'grid.kappa=[0, 0.1]' -o results/smoke-small\n  wetfoam sweep sweeps/smoke.toml --where phi=0.9,kappa=0 --dry-run\n  wetfoam sweep sweeps/smoke.toml --force   # rerun everything\n\nExit codes: 0 all selected replicas complete, 1 error, 3 some failed, 75 stopped by a signal after checkpointing (rerun to resume)."
)]
pub struct SweepArgs {
    /// The sweep manifest (TOML).
    pub manifest: PathBuf,
    /// Results directory [default: results/<sweep name>].
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Replicas run at once [default: the number of cores].
    #[arg(short, long)]
    pub jobs: Option<usize>,
    /// Override a manifest value: `model.n=500`, `grid.kappa=[0,0.1]`, `sweep.seed=3`
    /// (repeatable). The effective manifest is what is recorded and hashed.
    #[arg(long, value_name = "KEY.PATH=VALUE")]
    pub set: Vec<String>,
    /// Run only the grid points where AXIS=VALUE holds, e.g. `phi=0.9,kappa=0` (repeatable).
    /// Conditions on different axes must all hold; values of one axis are alternatives
    /// (`phi=0.88,phi=0.9`). A selection that matches nothing is an error (exit 1).
    #[arg(long = "where", value_name = "AXIS=VALUE,…")]
    pub where_: Vec<String>,
    /// Run only this replica (repeatable; ids as `wetfoam plan` prints them). With --where,
    /// only the given replicas that also satisfy it.
    #[arg(long, value_name = "ID")]
    pub run_id: Vec<String>,
    /// List what would run against the directory and how long it would take; run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Leave failed replicas as they are (failures are deterministic: a rerun fails again
    /// unless something changed).
    #[arg(long)]
    pub skip_failed: bool,
    /// Rerun replicas that are already complete.
    #[arg(long)]
    pub force: bool,
    /// Work in a directory that holds another sweep's results or files wetfoam does not
    /// write (refused otherwise); nothing of them is removed, but this sweep's manifest and
    /// runs table replace any of the same name.
    #[arg(long)]
    pub claim: bool,
    /// Run only a deterministic, cost-balanced share: `I/N` (0-based) or `auto` (from
    /// SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT). Shards write only their own
    /// replicas' files; `wetfoam merge` assembles the runs table.
    #[arg(long)]
    pub shard: Option<String>,
    /// Seconds between checkpoints of a running replica (0: only when stopped by SIGTERM,
    /// SIGINT or SIGHUP). A rerun resumes each replica from its checkpoint, bit-identically.
    #[arg(long, default_value_t = 300.0, value_name = "SECONDS")]
    pub checkpoint_every: f64,
    /// Seconds between rewrites of runs.parquet while replicas end, so that `fit` and
    /// `report` see the replicas done so far during the sweep (0: after every replica).
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS")]
    pub runs_every: f64,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

pub fn main(a: SweepArgs) -> Result<Exit> {
    // first, so that a signal arriving at once is already a checkpointed stop
    let stop = super::stop_flag()?;
    let (m, src) = sets::load_with_sets(&a.manifest, &a.set)?;
    let plan = expand::expand(&m)?;
    let only = wetfoam::sweep::select::select(&plan, &m.axes, &a.where_, &a.run_id).map_err(anyhow::Error::msg)?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("results").join(&m.name));
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !a.quiet {
        let selected = only
            .as_ref()
            .map_or(String::new(), |s| format!(", {} selected", s.len()));
        wetfoam::errln!(
            "sweep {}: {} replicas{selected} -> {} ({} jobs)",
            m.name,
            plan.len(),
            out.display(),
            jobs
        );
    }
    let checkpoint_every = super::checkpoint_period(a.checkpoint_every)?;
    let shard = a
        .shard
        .as_deref()
        .map(|s| wetfoam::sweep::shard::parse(s, |k| std::env::var(k).ok()))
        .transpose()?;
    let o = exec::Options {
        out: out.clone(),
        shard,
        jobs,
        force: a.force,
        only,
        skip_failed: a.skip_failed,
        claim: a.claim,
        checkpoint_every,
        runs_every: std::time::Duration::try_from_secs_f64(a.runs_every).map_err(|_| {
            anyhow::anyhow!(
                "`--runs-every` = {}: expected a finite number of seconds >= 0",
                a.runs_every
            )
        })?,
        stop: Some(stop),
    };
    if a.dry_run {
        return dry_run(&m, &plan, &o);
    }
    let r = match exec::run_sweep(&m, &src, &plan, &o, &super::watch::Shown::new(a.quiet)) {
        Ok(r) => r,
        // refused before any work: nothing to resume
        Err(e) if e.before_any_work() => anyhow::bail!("sweep {} refused, nothing was run: {e}", m.name),
        Err(e) => {
            return Err(anyhow::Error::from(e).context(format!(
                "sweep {} stopped (the replicas complete so far are kept; rerun the same command to resume)",
                m.name
            )));
        }
    };
    let mut left_failed = 0;
    if o.skip_failed {
        let ds = wetfoam::store::dataset::Dataset::open(&out);
        left_failed = plan
            .iter()
            .filter(|r| o.only.as_ref().is_none_or(|s| s.contains(&r.run_id)))
            .filter(|r| matches!(ds.state(&r.run_id), wetfoam::store::dataset::PartState::Failed(_)))
            .count();
    }
    wetfoam::outln!(
        "sweep {}: {} planned, {} already complete, {} run, {} failed, {:.1} s -> {}",
        m.name,
        r.planned,
        r.skipped - left_failed,
        r.ran,
        r.failed.len(),
        r.wall_seconds,
        out.display()
    );
    if r.reused_preparations > 0 {
        wetfoam::outln!(
            "  {} replicas started from a packing a paired replica prepared ({}/)",
            r.reused_preparations,
            out.join("preparations").display()
        );
    }
    for (id, point, e) in &r.failed {
        wetfoam::outln!("  failed {id} ({point}): {e}");
    }
    for (id, why) in &r.discarded_checkpoints {
        wetfoam::outln!("  checkpoint of {id} discarded (replica rerun from the start): {why}");
    }
    if !r.suspended.is_empty() || r.not_started > 0 {
        wetfoam::outln!(
            "sweep {}: stopped by a signal: {} replicas checkpointed, {} not started; rerun the same command to resume",
            m.name,
            r.suspended.len(),
            r.not_started
        );
        for (id, t_star) in &r.suspended {
            wetfoam::outln!("  checkpointed {id} at t* = {t_star:.6}");
        }
        return Ok(Exit::Checkpointed);
    }
    if left_failed > 0 {
        wetfoam::outln!(
            "  {left_failed} failed replicas left as they are (--skip-failed); `wetfoam clean --failed` removes them"
        );
    }
    Ok(if r.failed.is_empty() && left_failed == 0 {
        Exit::Success
    } else {
        Exit::Incomplete
    })
}

/// `--dry-run`: what would run, against the directory as it is, and the time it would take.
fn dry_run(m: &manifest::Manifest, plan: &[expand::Replica], o: &exec::Options) -> Result<Exit> {
    use wetfoam::store::dataset::{Dataset, PartState};
    // what the sweep would refuse, the dry run refuses too
    if let Some(why) = exec::refusal(m, plan, o) {
        anyhow::bail!("sweep {} would be refused: {why}", m.name);
    }
    use wetfoam::sweep::select::{REFERENCE_SECONDS_PER_COST, calibrate, duration, wall_seconds};
    let ds = Dataset::open(&o.out);
    let todo = exec::pending(m, plan, &ds, o);
    let (rate, basis) = match calibrate(&ds, plan) {
        Some((rate, n)) => (rate, format!("calibrated on the {n} completed replicas here")),
        None => (
            REFERENCE_SECONDS_PER_COST,
            "no completed replica here yet: rate of the reference machine (2-core CI machine kind)".to_string(),
        ),
    };
    wetfoam::outln!(
        "sweep {} (dry run) -> {}: {} of {} replicas would run",
        m.name,
        o.out.display(),
        todo.len(),
        plan.len()
    );
    for r in &todo {
        let state = match ds.state_expecting(&r.run_id, exec::expected_tables(m)) {
            PartState::Missing if ds.checkpoint(&r.run_id).exists() => "resume from checkpoint".to_string(),
            PartState::Missing => "new".to_string(),
            PartState::Failed(e) => format!("rerun, failed before: {e}"),
            PartState::Corrupt(e) => format!("rerun, corrupt: {e}"),
            PartState::Done => "rerun (--force)".to_string(),
        };
        wetfoam::outln!(
            "  {} {} replica {}  ~{}  {state}",
            r.run_id,
            r.point_label(),
            r.replica,
            duration(r.cost() * rate)
        );
    }
    wetfoam::outln!(
        "estimated wall time on {} jobs: {} ({basis})",
        o.jobs,
        duration(wall_seconds(&todo, rate, o.jobs))
    );
    Ok(Exit::Success)
}
