//! `wetfoam sweep`: run every replica of a manifest that is not complete yet.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use wetfoam::sweep::{exec, expand, manifest};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam sweep sweeps/smoke.toml\n  wetfoam sweep sweeps/phi-scan.toml --out /scratch/phi-scan --jobs 16\n  wetfoam sweep sweeps/smoke.toml --force   # rerun everything"
)]
pub struct SweepArgs {
    /// The sweep manifest (TOML).
    pub manifest: PathBuf,
    /// Results directory [default: results/<sweep name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replicas run at once [default: the number of cores].
    #[arg(long)]
    pub jobs: Option<usize>,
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
    /// Seconds between checkpoints of a running replica (0: only when stopped by SIGTERM or
    /// SIGINT). A rerun resumes each replica from its checkpoint, bit-identically.
    #[arg(long, default_value_t = 300.0, value_name = "SECONDS")]
    pub checkpoint_every: f64,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

pub fn main(a: SweepArgs) -> Result<i32> {
    // first, so that a signal arriving at once is already a checkpointed stop
    let stop = super::stop_flag()?;
    let (m, src) = manifest::load(&a.manifest)?;
    let plan = expand::expand(&m)?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("results").join(&m.name));
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !a.quiet {
        eprintln!(
            "sweep {}: {} replicas -> {} ({} jobs)",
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
        claim: a.claim,
        quiet: a.quiet,
        checkpoint_every,
        stop: Some(stop),
    };
    let r = exec::run_sweep(&m, &src, &plan, &o).with_context(|| {
        format!(
            "sweep {} stopped (the replicas complete so far are kept; rerun the same command to resume)",
            m.name
        )
    })?;
    println!(
        "sweep {}: {} planned, {} already complete, {} run, {} failed, {:.1} s -> {}",
        m.name,
        r.planned,
        r.skipped,
        r.ran,
        r.failed.len(),
        r.wall_seconds,
        out.display()
    );
    if r.reused_preparations > 0 {
        println!(
            "  {} replicas started from a packing a paired replica prepared ({}/)",
            r.reused_preparations,
            out.join("preparations").display()
        );
    }
    for (id, point, e) in &r.failed {
        println!("  failed {id} ({point}): {e}");
    }
    for (id, why) in &r.discarded_checkpoints {
        println!("  checkpoint of {id} discarded (replica rerun from the start): {why}");
    }
    if !r.suspended.is_empty() || r.not_started > 0 {
        println!(
            "sweep {}: stopped by a signal: {} replicas checkpointed, {} not started; rerun the same command to resume",
            m.name,
            r.suspended.len(),
            r.not_started
        );
        for (id, t_star) in &r.suspended {
            println!("  checkpointed {id} at t* = {t_star:.6}");
        }
        return Ok(wetfoam::sweep::checkpointed::EXIT_CHECKPOINTED);
    }
    Ok(if r.failed.is_empty() { 0 } else { 3 })
}
