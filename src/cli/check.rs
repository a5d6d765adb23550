//! `wetfoam check`: compare a results directory's fits with a stored reference.

use crate::Exit;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use wetfoam::fit::{fit_directory, reference};

#[derive(Args, Debug)]
#[command(after_help = "EXAMPLES:\n  wetfoam check results/smoke --against analysis/reference/smoke.toml")]
pub struct CheckArgs {
    /// A results directory.
    pub dir: PathBuf,
    /// The reference file (TOML, written by `wetfoam fit --save-reference`).
    #[arg(long)]
    pub against: PathBuf,
    /// Bootstrap resamplings and seed: must match those the reference was made with.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Seed of the bootstrap resampling (the reference was made with the same).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The censoring rule the reference was made with.
    #[arg(long, value_enum, default_value_t = super::fit::CensoringArg::Bounds)]
    pub censoring: super::fit::CensoringArg,
}

pub fn main(a: CheckArgs) -> Result<Exit> {
    let text = std::fs::read_to_string(&a.against).with_context(|| format!("cannot read {}", a.against.display()))?;
    let r: reference::Reference =
        toml::from_str(&text).with_context(|| format!("{} is not a reference file", a.against.display()))?;
    if r.quantity.is_empty() {
        anyhow::bail!("{} holds no quantity: nothing to check against", a.against.display());
    }
    if let Some(e) = r
        .quantity
        .iter()
        .find(|e| !(e.tol.is_finite() && e.tol >= 0.0 && e.value.is_finite()))
    {
        anyhow::bail!(
            "{}: quantity `{}` has value {} and tolerance {}: expected finite numbers, tolerance >= 0",
            a.against.display(),
            e.quantity,
            e.value,
            e.tol
        );
    }
    let (rows, _) = fit_directory(&a.dir, a.bootstrap, a.seed, None, a.censoring.rule()).map_err(anyhow::Error::msg)?;
    let diffs = reference::check(&r, &rows);
    print!("{}", reference::render(&diffs));
    let moved = diffs.iter().filter(|d| !d.ok).count();
    println!(
        "{} of {} quantities within tolerance of {}",
        diffs.len() - moved,
        diffs.len(),
        a.against.display()
    );
    Ok(if moved == 0 { Exit::Success } else { Exit::Moved })
}
