//! `wetfoam clean`: remove the replicas of a results directory that the current manifest
//! no longer plans (orphans) or that failed, or the checkpoints a sweep kept aside because
//! it could not resume them, listing them first; nothing is removed without `--yes`.

use crate::Exit;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use wetfoam::store::dataset::{Dataset, PartState};
use wetfoam::store::lock::DirLock;
use wetfoam::sweep::{exec, expand, manifest};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam clean results/smoke --orphans          # list what would go\n  wetfoam clean results/smoke --orphans --yes    # remove it\n  wetfoam clean results/smoke --failed --yes     # rerun failed replicas on the next sweep\n  wetfoam clean results/smoke --stale            # list the checkpoints kept aside"
)]
pub struct CleanArgs {
    /// A results directory written by `wetfoam sweep`.
    pub dir: PathBuf,
    /// Replicas with a completion record that the current manifest.toml no longer plans
    /// (left by an earlier manifest).
    #[arg(long)]
    pub orphans: bool,
    /// Replicas of the current plan that failed or whose files are corrupt.
    #[arg(long)]
    pub failed: bool,
    /// Checkpoints kept aside (`checkpoints/<run_id>.ckpt.stale…`) because they could not
    /// be resumed: damaged, or written by a build of another engine.
    #[arg(long)]
    pub stale: bool,
    /// Remove them (without it, only list them).
    #[arg(long)]
    pub yes: bool,
}

pub fn main(a: CleanArgs) -> Result<Exit> {
    if !a.orphans && !a.failed && !a.stale {
        bail!("say what to clean: --orphans, --failed, --stale or several of them");
    }
    let (m, _) = manifest::load(&a.dir.join("manifest.toml"))
        .with_context(|| format!("{} is not a sweep results directory", a.dir.display()))?;
    let plan = expand::expand(&m)?;
    let _lock = DirLock::acquire(&a.dir)?;
    let ds = Dataset::open(&a.dir);
    let mut victims: Vec<(String, String)> = vec![];
    if a.orphans {
        let ids: Vec<String> = plan.iter().map(|r| r.run_id.clone()).collect();
        // this manifest's work under the earlier default integrator is not an orphan
        let earlier = exec::earlier_default_work(&m, &plan, &ds);
        if !earlier.is_empty() {
            wetfoam::outln!(
                "  kept: {} replicas of this manifest run by an earlier build under its default integrator heun (name integrator = \"heun\" to resume them)",
                earlier.len()
            );
        }
        victims.extend(
            ds.orphans(&[ids, earlier].concat())
                .into_iter()
                .map(|id| (id, "orphan (not in the current manifest)".into())),
        );
    }
    if a.failed {
        for r in &plan {
            match ds.state_expecting(&r.run_id, exec::expected_tables(&m)) {
                PartState::Failed(e) => victims.push((r.run_id.clone(), format!("failed ({}): {e}", r.point_label()))),
                PartState::Corrupt(e) => {
                    victims.push((r.run_id.clone(), format!("corrupt ({}): {e}", r.point_label())))
                }
                PartState::Done | PartState::Missing => {}
            }
        }
    }
    let mut kept = ds.kept_checkpoints();
    for (id, why) in &victims {
        let with = match kept.remove(id).map_or(0, |v| v.len()) {
            0 => String::new(),
            1 => " (with its checkpoint kept aside)".to_string(),
            k => format!(" (with its {k} checkpoints kept aside)"),
        };
        wetfoam::outln!("  {id}  {why}{with}");
    }
    // kept-aside checkpoints of replicas that are not removed whole (theirs go with them)
    let stale: Vec<PathBuf> = if a.stale {
        kept.into_values().flatten().collect()
    } else {
        vec![]
    };
    for p in &stale {
        let here = p.parent().unwrap_or(p);
        wetfoam::outln!("  in {}: {}", here.display(), super::status::kept_about(p));
    }
    // what goes, in the words of what was asked for
    let what = if a.stale {
        format!("{} replicas and {} kept-aside checkpoints", victims.len(), stale.len())
    } else {
        format!("{} replicas", victims.len())
    };
    if !a.yes {
        wetfoam::outln!(
            "{what} would be removed from {}; rerun with --yes to remove them",
            a.dir.display()
        );
        return Ok(Exit::Success);
    }
    let mut files = 0;
    for (id, _) in &victims {
        files += ds.remove_replica(id)?;
    }
    for p in &stale {
        wetfoam::store::atomic::remove_if_present(p)?;
    }
    files += stale.len();
    if !victims.is_empty() {
        exec::assemble(&m, &plan, &ds)?;
    }
    wetfoam::outln!("removed {what} ({files} files) from {}", a.dir.display());
    Ok(Exit::Success)
}
