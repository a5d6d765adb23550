//! `wetfoam check`: compare a results directory's fits with a stored reference.

use crate::Exit;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use wetfoam::fit::{fit_directory, reference};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam check results/smoke --against analysis/reference/smoke.toml\n  wetfoam check results/smoke --against analysis/reference/smoke.toml --statistical   # the physics, not the bits\n\nExit 4 when a quantity moved beyond its tolerance."
)]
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
    /// The physics tolerance instead of the regression one: pass when every quantity lies
    /// within --sigmas combined standard errors √(se_ref² + se_now²) of the reference
    /// (quantities without an uncertainty are shown, not gated).
    #[arg(long)]
    pub statistical: bool,
    /// The gate of --statistical, in combined standard errors.
    #[arg(long, default_value_t = reference::STATISTICAL_SIGMAS, requires = "statistical")]
    pub sigmas: f64,
    /// The censoring rule the reference was made with.
    #[arg(long, value_enum, default_value_t = super::fit::CensoringArg::Bounds)]
    pub censoring: super::fit::CensoringArg,
}

pub fn main(a: CheckArgs) -> Result<Exit> {
    let r = reference::load(&a.against).map_err(anyhow::Error::msg)?;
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
    if !(a.sigmas.is_finite() && a.sigmas > 0.0) {
        anyhow::bail!("--sigmas {}: expected a positive number", a.sigmas);
    }
    let diffs = if a.statistical {
        reference::check_statistical(&r, &rows, a.sigmas)
    } else {
        reference::check(&r, &rows)
    };
    wetfoam::out!("{}", reference::render(&diffs));
    let moved = diffs.iter().filter(|d| !d.ok).count();
    if a.statistical {
        let ungated = diffs.iter().filter(|d| !d.gated).count();
        wetfoam::outln!(
            "{} of {} quantities with an uncertainty within {} combined standard errors of {}; {ungated} without one (not gated)",
            diffs.len() - ungated - moved,
            diffs.len() - ungated,
            a.sigmas,
            a.against.display()
        );
    } else {
        wetfoam::outln!(
            "{} of {} quantities within tolerance of {}",
            diffs.len() - moved,
            diffs.len(),
            a.against.display()
        );
    }
    Ok(if moved == 0 { Exit::Success } else { Exit::Moved })
}
