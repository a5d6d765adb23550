//! `wetfoam status`: done / failed / missing / corrupt replicas per grid point of a results
//! directory, the checkpoints of replicas in progress and those kept aside, and the orphans
//! an earlier manifest left; `--json` gives the same as one JSON object. It works on a Slurm
//! sweep from submission on (`wetfoam slurm` writes the manifest), before `merge`.

use crate::Exit;
use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use wetfoam::store::checkpoint;
use wetfoam::store::dataset::{Dataset, PartState};
use wetfoam::sweep::{checkpointed, expand, manifest};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam status results/smoke\n  wetfoam status results/smoke --json | jq .totals\n\nExit code 0 when every planned replica is done, 3 otherwise."
)]
pub struct StatusArgs {
    /// A results directory written by `wetfoam sweep` (or prepared by `wetfoam slurm`).
    pub dir: PathBuf,
    /// Print one JSON object (totals, per point, per replica that is not done, orphans).
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize, Default, Clone, Copy)]
struct Counts {
    done: usize,
    failed: usize,
    missing: usize,
    corrupt: usize,
}

/// One grid point: its id, its axis values as JSON values (numbers stay numbers), and
/// its counts.
#[derive(Serialize)]
struct PointCounts {
    point_id: String,
    axes: serde_json::Map<String, serde_json::Value>,
    #[serde(flatten)]
    counts: Counts,
}

#[derive(Serialize)]
struct Problem {
    run_id: String,
    point: String,
    /// failed, corrupt, checkpoint (in progress), unusable_checkpoint (the next sweep keeps
    /// it aside and restarts) or kept_checkpoint (kept aside earlier)
    state: &'static str,
    detail: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    t_star: Option<f64>,
}

#[derive(Serialize)]
struct Status {
    sweep: String,
    dir: String,
    manifest_hash: String,
    planned: usize,
    totals: Counts,
    /// In grid order.
    points: Vec<PointCounts>,
    problems: Vec<Problem>,
    /// Replicas with files here that the current manifest does not plan.
    orphans: Vec<String>,
    /// Replicas of this manifest run or checkpointed here by an earlier build under its
    /// default integrator, Heun (not orphans: naming `integrator = "heun"` resumes them).
    earlier_default: Vec<String>,
    /// The process that holds (or last held) the directory's lock: a running sweep or
    /// merge when `alive` is true.
    lock_holder: Option<wetfoam::store::lock::Holder>,
}

fn collect(a: &StatusArgs) -> Result<Status> {
    let mpath = a.dir.join("manifest.toml");
    let (m, _) =
        manifest::load(&mpath).with_context(|| format!("{} is not a sweep results directory", a.dir.display()))?;
    let plan = expand::expand(&m)?;
    let ds = Dataset::open(&a.dir);
    let mut points: Vec<PointCounts> = vec![];
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    let mut problems = vec![];
    let mut totals = Counts::default();
    let kept = ds.kept_checkpoints();
    for r in &plan {
        let k = *index.entry(r.point_label()).or_insert_with(|| {
            let axes = r
                .point
                .iter()
                // the axis value's own TOML form, which serialises as its JSON value
                .map(|(axis, v)| (axis.clone(), serde_json::to_value(v.to_toml()).unwrap_or_default()))
                .collect();
            points.push(PointCounts {
                point_id: r.point_label(),
                axes,
                counts: Counts::default(),
            });
            points.len() - 1
        });
        let e = &mut points[k].counts;
        let problem = |state, detail: String, t_star| Problem {
            run_id: r.run_id.clone(),
            point: r.point_label(),
            state,
            detail,
            t_star,
        };
        match ds.state_expecting(&r.run_id, wetfoam::sweep::exec::expected_tables(&m)) {
            PartState::Done => e.done += 1,
            PartState::Failed(err) => {
                e.failed += 1;
                problems.push(problem("failed", err, None));
            }
            PartState::Missing => {
                e.missing += 1;
                let ck = ds.checkpoint(&r.run_id);
                if ck.exists() {
                    problems.push(match checkpoint::read_header(&ck) {
                        Ok(h) if let Some(why) = checkpointed::refusal(&h, &r.run_id, &r.params, &m.schedule) => {
                            problem(
                                "unusable_checkpoint",
                                format!(
                                    "t* = {:.6}, {why}: the next sweep keeps it aside and restarts the replica",
                                    h.t_star
                                ),
                                Some(h.t_star),
                            )
                        }
                        Ok(h) => problem(
                            "checkpoint",
                            format!(
                                "t* = {:.6} of {}, {} bubbles, written {} s ago; the next sweep resumes it",
                                h.t_star,
                                r.params.t_end,
                                h.bubbles,
                                checkpoint::unix_now().saturating_sub(h.written_unix)
                            ),
                            Some(h.t_star),
                        ),
                        Err(e) => problem("unusable_checkpoint", format!("the replica will restart: {e}"), None),
                    });
                }
            }
            PartState::Corrupt(err) => {
                e.corrupt += 1;
                problems.push(problem("corrupt", err, None));
            }
        }
        if let Some(files) = kept.get(&r.run_id) {
            problems.push(problem("kept_checkpoint", kept_detail(files, &a.dir), None));
        }
    }
    for c in points.iter().map(|p| &p.counts) {
        totals.done += c.done;
        totals.failed += c.failed;
        totals.missing += c.missing;
        totals.corrupt += c.corrupt;
    }
    let ids: Vec<String> = plan.iter().map(|r| r.run_id.clone()).collect();
    let earlier_default = wetfoam::sweep::exec::earlier_default_work(&m, &plan, &ds);
    // the earlier default's replicas are this manifest's work, not orphans
    let orphans = ds.orphans(&[ids, earlier_default.clone()].concat());
    Ok(Status {
        sweep: m.name.clone(),
        dir: a.dir.display().to_string(),
        manifest_hash: m.hash.clone(),
        planned: plan.len(),
        totals,
        points,
        problems,
        orphans,
        earlier_default,
        lock_holder: wetfoam::store::lock::holder(&a.dir),
    })
}

/// What a replica's kept-aside checkpoints are and what can be done with them.
fn kept_detail(kept: &[PathBuf], dir: &std::path::Path) -> String {
    let each: Vec<String> = kept.iter().map(|p| kept_about(p)).collect();
    format!(
        "kept aside, never read again: {}; `wetfoam clean {} --stale` removes {}",
        each.join("; "),
        dir.display(),
        if kept.len() == 1 { "it" } else { "them" }
    )
}

/// One kept-aside checkpoint in a line: what it holds and whether any build can resume it.
pub(crate) fn kept_about(p: &std::path::Path) -> String {
    let name = p.file_name().unwrap_or_default().to_string_lossy();
    match checkpoint::read_header(p) {
        Ok(h) => format!(
            "{name} (t* = {:.6}, by {}: renamed back to .ckpt, it resumes under that build)",
            h.t_star, h.program
        ),
        Err(e) => format!("{name} (unreadable, so no build resumes it: {e})"),
    }
}

pub fn main(a: StatusArgs) -> Result<Exit> {
    let s = match collect(&a) {
        Ok(s) => s,
        // a script reading --json gets JSON on failure too (and the exit code of an error)
        Err(e) if a.json => {
            wetfoam::outln!("{}", serde_json::json!({ "error": format!("{e:#}") }));
            return Ok(Exit::Error);
        }
        Err(e) => return Err(e),
    };
    let code = if s.totals.done == s.planned {
        Exit::Success
    } else {
        Exit::Incomplete
    };
    if a.json {
        wetfoam::outln!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(code);
    }
    wetfoam::outln!("sweep {} in {}: {} replicas", s.sweep, s.dir, s.planned);
    wetfoam::outln!("{:>6} {:>6} {:>7} {:>7}  point", "done", "failed", "missing", "corrupt");
    let row = |c: &Counts, label: &str| {
        wetfoam::outln!(
            "{:>6} {:>6} {:>7} {:>7}  {label}",
            c.done,
            c.failed,
            c.missing,
            c.corrupt
        )
    };
    for p in &s.points {
        row(&p.counts, &p.point_id);
    }
    row(&s.totals, "total");
    let running = s.lock_holder.as_ref().filter(|h| h.alive != Some(false));
    if let Some(h) = running {
        let how = match h.alive {
            Some(_) => "running",
            None => "perhaps still running (another host: this one cannot tell)",
        };
        wetfoam::outln!(
            "  a sweep or merge holds this directory: pid {} on {}, {how}; its checkpoints below are replicas in progress",
            h.pid,
            h.host
        );
    }
    for p in &s.problems {
        let state = match p.state {
            "unusable_checkpoint" => "checkpoint",
            "kept_checkpoint" => "kept",
            st => st,
        };
        wetfoam::outln!("  {state:<10} {} ({}): {}", p.run_id, p.point, p.detail);
    }
    if !s.earlier_default.is_empty() {
        let why = wetfoam::sweep::exec::earlier_default_refusal(s.earlier_default.len(), &a.dir);
        wetfoam::outln!("  {why}");
    }
    if !s.orphans.is_empty() {
        let shown: Vec<&str> = s.orphans.iter().take(5).map(|s| s.as_str()).collect();
        wetfoam::outln!(
            "  {} orphans (replicas of an earlier manifest, left out of runs.parquet and the fits): {}{}; `wetfoam clean {} --orphans` lists and removes them",
            s.orphans.len(),
            shown.join(", "),
            if s.orphans.len() > 5 { ", …" } else { "" },
            s.dir
        );
    }
    Ok(code)
}
