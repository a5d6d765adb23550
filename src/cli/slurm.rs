//! `wetfoam slurm`: sbatch scripts for a sweep (a job array of shards and a dependent merge
//! and fit job), and optionally their submission.

use crate::Exit;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use std::process::Command;
use wetfoam::store::dataset::Dataset;
use wetfoam::store::lock::DirLock;
use wetfoam::sweep::slurm::{SlurmSpec, scripts};
use wetfoam::sweep::{exec, expand, manifest};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam slurm sweeps/jamming-fine-scan.toml --tasks 44 --time 12:00:00 --partition standard\n  wetfoam slurm sweeps/smoke.toml --tasks 4 --time 10 --submit"
)]
pub struct SlurmArgs {
    /// The sweep manifest (TOML).
    pub manifest: PathBuf,
    /// Results directory [default: results/<sweep name>]; the scripts go to <out>/slurm/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Array tasks (each runs a cost-balanced share) [default: min(replicas, 100)].
    #[arg(long)]
    pub tasks: Option<usize>,
    /// Time limit of each task (Slurm syntax).
    #[arg(long, default_value = "24:00:00")]
    pub time: String,
    /// Slurm partition (A–Z a–z 0–9 . _ -).
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm account to charge (A–Z a–z 0–9 . _ -).
    #[arg(long)]
    pub account: Option<String>,
    /// Cores per task (replicas run at once within a task).
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: usize,
    /// Seconds between a running replica's checkpoints.
    #[arg(long, default_value_t = 300, value_name = "SECONDS")]
    pub checkpoint_every: u64,
    /// Seconds before the time limit at which Slurm warns the task (SIGUSR1); wetfoam then
    /// checkpoints, and the task requeues itself. Slurm may warn up to a minute early.
    #[arg(long, default_value_t = 300, value_name = "SECONDS")]
    pub signal_lead: u64,
    /// How many times one task may requeue itself.
    #[arg(long, default_value_t = 20)]
    pub max_requeues: u32,
    /// An extra #SBATCH option for both scripts, e.g. `--sbatch-arg=--mem=8G`
    /// (repeatable).
    #[arg(long, value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_arg: Vec<String>,
    /// A file of shell lines both scripts run before wetfoam (module loads, environment).
    #[arg(long, value_name = "FILE")]
    pub preamble: Option<PathBuf>,
    /// Submit with sbatch and print the job ids.
    #[arg(long)]
    pub submit: bool,
}

pub fn main(a: SlurmArgs) -> Result<Exit> {
    let (m, src) = manifest::load(&a.manifest)?;
    let plan = expand::expand(&m)?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("results").join(&m.name));
    let dir = out.join("slurm");
    Dataset::open(&out)
        .ownership(&m.name)
        .map_err(|e| anyhow::anyhow!("{e}; choose another --out"))?;
    // every shard would refuse the directory: say so before anything is submitted
    let earlier = exec::earlier_default_work(&m, &plan, &Dataset::open(&out)).len();
    if earlier > 0 {
        bail!("{}", exec::earlier_default_refusal(earlier, &out));
    }
    let spec = SlurmSpec {
        sweep: m.name.clone(),
        wetfoam: std::env::current_exe().context("cannot locate the wetfoam binary")?,
        // the shards read the copy kept in the results directory: editing the manifest after
        // submission cannot change what they run, and `status` knows the plan before `merge`
        manifest: std::path::absolute(Dataset::open(&out).kept_manifest(&m.hash))?,
        out: std::path::absolute(&out)?,
        tasks: a.tasks.unwrap_or(plan.len().min(100)),
        cpus_per_task: a.cpus_per_task,
        time: a.time,
        partition: a.partition,
        account: a.account,
        checkpoint_every: a.checkpoint_every,
        signal_lead: a.signal_lead,
        max_requeues: a.max_requeues,
        sbatch_args: a.sbatch_arg.clone(),
        preamble: match &a.preamble {
            Some(p) => wetfoam::store::owned::read_capped(p)
                .map_err(anyhow::Error::msg)
                .with_context(|| format!("--preamble {}", p.display()))?,
            None => String::new(),
        },
    };
    let (array, merge) = scripts(&spec)?;
    {
        let ds = Dataset::create(&out)?;
        let _lock = DirLock::acquire(&out)?;
        ds.write_manifest(&src, &m.hash)?;
    }
    let (pa, pm) = (dir.join("array.sbatch"), dir.join("merge.sbatch"));
    // the scripts' folder holds the jobs' logs too: those are the jobs' own files
    let mut ledger = wetfoam::store::owned::Ledger::claim(&dir, "slurm", &["array.sbatch", "merge.sbatch"], &[".out"])
        .map_err(anyhow::Error::msg)?;
    ledger
        .write("array.sbatch", array.as_bytes())
        .map_err(anyhow::Error::msg)?;
    ledger
        .write("merge.sbatch", merge.as_bytes())
        .map_err(anyhow::Error::msg)?;
    wetfoam::outln!(
        "{} replicas in {} array tasks: {} and {}",
        plan.len(),
        spec.tasks,
        pa.display(),
        pm.display()
    );
    if !a.submit {
        wetfoam::outln!(
            "submit with: wetfoam slurm {} --submit (or sbatch them, the merge with --dependency=afterok:<array id>)",
            a.manifest.display()
        );
        return Ok(Exit::Success);
    }
    let sbatch = |args: &[&str]| -> Result<String> {
        let o = Command::new("sbatch")
            .args(args)
            .output()
            .context("cannot run sbatch (is Slurm installed?)")?;
        if !o.status.success() {
            bail!("sbatch {args:?} failed: {}", String::from_utf8_lossy(&o.stderr).trim());
        }
        Ok(String::from_utf8_lossy(&o.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap_or("")
            .to_string())
    };
    let array_id = sbatch(&["--parsable", pa.to_str().context("non-UTF-8 path")?])?;
    let merge_id = sbatch(&[
        "--parsable",
        &format!("--dependency=afterok:{array_id}"),
        pm.to_str().context("non-UTF-8 path")?,
    ])?;
    wetfoam::outln!("submitted array job {array_id} and merge job {merge_id}");
    Ok(Exit::Success)
}
