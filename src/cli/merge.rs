//! `wetfoam merge`: the merge step of a sharded sweep (manifest copy and runs table).

use crate::Exit;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use wetfoam::store::dataset::{Dataset, PartState};
use wetfoam::sweep::{exec, expand, manifest};

#[derive(Args, Debug)]
#[command(after_help = "EXAMPLES:\n  wetfoam merge sweeps/phi-scan.toml --out /scratch/phi-scan")]
pub struct MergeArgs {
    /// The sweep manifest (TOML).
    pub manifest: PathBuf,
    /// Results directory [default: results/<sweep name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn main(a: MergeArgs) -> Result<Exit> {
    let (m, src) = manifest::load(&a.manifest)?;
    let plan = expand::expand(&m)?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("results").join(&m.name));
    // not while a local sweep (or another merge) works in the directory
    Dataset::open(&out)
        .ownership(&m.name)
        .map_err(|e| anyhow::anyhow!("{e}: merge refuses it"))?;
    let _lock = if out.is_dir() {
        Some(wetfoam::store::lock::DirLock::acquire(&out)?)
    } else {
        None
    };
    let rows = exec::merge(&m, &src, &plan, &out)?;
    let ds = Dataset::open(&out);
    let done = plan
        .iter()
        .filter(|r| ds.state_expecting(&r.run_id, exec::expected_tables(&m)) == PartState::Done)
        .count();
    wetfoam::outln!(
        "merged {}: runs.parquet has {rows} of {} replicas ({done} done) -> {}",
        m.name,
        plan.len(),
        out.display()
    );
    Ok(if done == plan.len() {
        Exit::Success
    } else {
        Exit::Incomplete
    })
}
