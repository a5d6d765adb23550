//! `wetfoam plan`: the replicas a manifest expands into, without running anything.

use anyhow::Result;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use wetfoam::sweep::{expand, manifest};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam plan sweeps/smoke.toml\n  wetfoam plan sweeps/jamming-fine-scan.toml --summary"
)]
pub struct PlanArgs {
    /// The sweep manifest (TOML).
    pub manifest: PathBuf,
    /// Print only the counts per grid point.
    #[arg(long)]
    pub summary: bool,
}

pub fn main(a: PlanArgs) -> Result<i32> {
    let (m, _) = manifest::load(&a.manifest)?;
    let plan = expand::expand(&m)?;
    let points = expand::points(&m);
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let total: f64 = plan.iter().map(|r| r.cost()).sum();
    writeln!(
        out,
        "sweep {}: {points} grid points x {} replicas = {} replicas (seed {})",
        m.name,
        m.replicas,
        plan.len(),
        m.seed
    )?;
    for (k, v) in &m.axes {
        let vals: Vec<String> = v.iter().map(|x| x.to_string()).collect();
        writeln!(out, "  axis {k} ({}): {}", v.len(), vals.join(", "))?;
    }
    writeln!(out, "  relative cost (Σ n·t_end/ε_K): {total:.3e}")?;
    if !a.summary {
        writeln!(out, "{:<18} {:>20} {:>4} {:>7}  point", "run_id", "seed", "rep", "n")?;
        for r in &plan {
            writeln!(
                out,
                "{:<18} {:>20} {:>4} {:>7}  {}",
                r.run_id,
                r.seed,
                r.replica,
                r.params.n,
                r.point_label()
            )?;
        }
    }
    out.flush()?;
    Ok(0)
}
