//! `wetfoam report`: the morning report of a results directory (index.html with the
//! paper's figures as inline SVG, and summary.md).

use crate::Exit;
use anyhow::{Result, bail};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use wetfoam::report::{PlanStatus, write};
use wetfoam::store::dataset::{Dataset, PartState};
use wetfoam::sweep::{exec, expand, manifest};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam fit results/smoke && wetfoam report results/smoke\n  chromium results/smoke/report/index.html"
)]
pub struct ReportArgs {
    /// A results directory (of `wetfoam sweep`, or of `wetfoam run`); run `wetfoam fit` on it
    /// first for the fitted lines and the fits against φ.
    pub dir: PathBuf,
    /// Where to write index.html and summary.md [default: DIR/report].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn main(a: ReportArgs) -> Result<Exit> {
    if !a.dir.join("runs.parquet").exists() {
        bail!(
            "{} has no runs.parquet: not a results directory, or no replica is complete yet",
            a.dir.display()
        );
    }
    // the plan, when the directory is a sweep's: how many replicas are missing
    let mut plan = PlanStatus::default();
    if let Ok((m, _)) = manifest::load(&a.dir.join("manifest.toml")) {
        let replicas = expand::expand(&m)?;
        let ds = Dataset::open(&a.dir);
        plan.sweep = m.name.clone();
        plan.planned = replicas.len();
        plan.missing = replicas
            .iter()
            .filter(|r| ds.state_expecting(&r.run_id, exec::expected_tables(&m)) == PartState::Missing)
            .count();
        let ids: Vec<String> = replicas.iter().map(|r| r.run_id.clone()).collect();
        plan.orphans = ds.orphans(&ids).len();
    }
    let out = a.out.unwrap_or_else(|| a.dir.join("report"));
    let w = write(&a.dir, &out, &plan).map_err(anyhow::Error::msg)?;
    // written, not printed: a closed pipe (`… | head`) is an error main passes over
    let mut so = std::io::stdout().lock();
    writeln!(
        so,
        "report of {}: {} figures ({} not drawn, for want of data) -> {}",
        a.dir.display(),
        w.figures,
        w.omitted,
        out.join("index.html").display()
    )?;
    for line in &w.warnings {
        writeln!(so, "  {line}")?;
    }
    Ok(Exit::Success)
}
