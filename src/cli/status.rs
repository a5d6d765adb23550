//! `wetfoam status`: done / failed / missing replicas per grid point of a results directory,
//! and the checkpoints of replicas in progress.

use anyhow::{Context, Result};
use clap::Args;
use std::collections::BTreeMap;
use std::path::PathBuf;
use wetfoam::store::checkpoint;
use wetfoam::store::dataset::{Dataset, PartState};
use wetfoam::sweep::{expand, manifest};

#[derive(Args, Debug)]
#[command(after_help = "EXAMPLES:\n  wetfoam status results/smoke")]
pub struct StatusArgs {
    /// A results directory written by `wetfoam sweep`.
    pub dir: PathBuf,
}

pub fn main(a: StatusArgs) -> Result<i32> {
    let mpath = a.dir.join("manifest.toml");
    let (m, _) =
        manifest::load(&mpath).with_context(|| format!("{} is not a sweep results directory", a.dir.display()))?;
    let plan = expand::expand(&m)?;
    let ds = Dataset::open(&a.dir);
    let mut per_point: BTreeMap<String, [usize; 4]> = BTreeMap::new();
    let mut problems = vec![];
    for r in &plan {
        let e = per_point.entry(r.point_label()).or_default();
        match ds.state_expecting(&r.run_id, wetfoam::sweep::exec::expected_tables(&m)) {
            PartState::Done => e[0] += 1,
            PartState::Failed(err) => {
                e[1] += 1;
                problems.push(format!("failed  {} ({}): {err}", r.run_id, r.point_label()));
            }
            PartState::Missing => {
                e[2] += 1;
                let ck = ds.checkpoint(&r.run_id);
                if ck.exists() {
                    problems.push(match checkpoint::read_header(&ck) {
                        Ok(h) => {
                            let now = checkpoint::unix_now();
                            format!(
                                "checkpoint {} ({}): t* = {:.6}, {} bubbles, written {} s ago; the next sweep resumes it",
                                r.run_id,
                                r.point_label(),
                                h.t_star,
                                h.bubbles,
                                now.saturating_sub(h.written_unix)
                            )
                        }
                        Err(e) => format!("checkpoint {} unusable, the replica will restart: {e}", r.run_id),
                    });
                }
            }
            PartState::Corrupt(err) => {
                e[3] += 1;
                problems.push(format!("corrupt {} ({}): {err}", r.run_id, r.point_label()));
            }
        }
    }
    println!("sweep {} in {}: {} replicas", m.name, a.dir.display(), plan.len());
    println!("{:>6} {:>6} {:>7} {:>7}  point", "done", "failed", "missing", "corrupt");
    let mut tot = [0usize; 4];
    for (p, c) in &per_point {
        println!("{:>6} {:>6} {:>7} {:>7}  {p}", c[0], c[1], c[2], c[3]);
        for k in 0..4 {
            tot[k] += c[k];
        }
    }
    println!("{:>6} {:>6} {:>7} {:>7}  total", tot[0], tot[1], tot[2], tot[3]);
    for p in &problems {
        println!("  {p}");
    }
    Ok(if tot[0] == plan.len() { 0 } else { 3 })
}
