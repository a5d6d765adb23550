//! `wetfoam fit`: α, τ_c, z crossings and the jamming divergence from a results directory.

use crate::Exit;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use wetfoam::fit::Censoring;
use wetfoam::fit::{fit_directory, reference};
use wetfoam::store::fits;
use wetfoam::store::{self, tables::SCHEMA_VERSION};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam fit results/smoke\n  wetfoam fit results/smoke --save-reference analysis/reference/smoke.toml\n  wetfoam fit results/jamming --censoring ignore   # today's rule, for comparison"
)]
pub struct FitArgs {
    /// A results directory (of `wetfoam sweep` or `wetfoam run`).
    pub dir: PathBuf,
    /// Also write the group-level fits as a reference file for `wetfoam check`.
    #[arg(long)]
    pub save_reference: Option<PathBuf>,
    /// Bootstrap resamplings for the jamming divergence.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Seed of the bootstrap stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// φ_c for the collapse of τ_r(t*) [default: the κ = 0 divergence fit's].
    #[arg(long)]
    pub phi_c: Option<f64>,
    /// How replicas that ended before τ_c or a z crossing enter: as lower bounds
    /// (Kaplan–Meier medians, the censored divergence fit), or ignored (dropped, the rule
    /// before bounds were handled; for comparison only: its intervals are too narrow).
    #[arg(long, value_enum, default_value_t = CensoringArg::Bounds)]
    pub censoring: CensoringArg,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum CensoringArg {
    Bounds,
    Ignore,
}

impl CensoringArg {
    pub fn rule(self) -> Censoring {
        match self {
            CensoringArg::Bounds => Censoring::Bounds,
            CensoringArg::Ignore => Censoring::Ignore,
        }
    }
}

/// The readable table of the grid-point rows: every value with its stderr and interval, "–"
/// where a number is null (never NaN), and the point with every axis that separates it
/// (two rows of a force_tol scan at one φ differ there).
pub fn print_rows(rows: &[wetfoam::fit::FitRow]) {
    let rows: Vec<_> = rows.iter().filter(|r| r.run_id.is_empty()).collect();
    let point = |r: &wetfoam::fit::FitRow| {
        // empty for a fit across φ of a sweep with no other axis: the whole sweep
        if r.point_id.is_empty() {
            "–".to_string()
        } else {
            r.point_id.clone()
        }
    };
    let width = rows.iter().map(|r| point(r).chars().count()).max().unwrap_or(0).max(5);
    let or_dash = |x: f64, text: String| if x.is_finite() { text } else { "–".to_string() };
    wetfoam::outln!(
        "{:<22} {:<width$} {:>13} {:>10} {:>25} {:>4} {:>9} {:>9}  note",
        "quantity",
        "point",
        "value",
        "stderr",
        "95% interval",
        "reps",
        "bounded",
        "loo"
    );
    for r in rows {
        let ci = fits::interval_text(r.ci_low, r.ci_high, |x| format!("{x:.4}"));
        // a bound is printed as ">= value"
        let bound = if r.estimate == "lower_bound" { ">=" } else { "" };
        let value = or_dash(r.value, format!("{bound}{:.5}", r.value));
        let stderr = or_dash(r.stderr, format!("{:.2e}", r.stderr));
        let bounded = r
            .censored_by
            .split(' ')
            .next()
            .filter(|c| c.parse::<u64>().is_ok())
            .unwrap_or("–");
        let loo = or_dash(r.loo_shift, format!("{:.2e}", r.loo_shift));
        wetfoam::outln!(
            "{:<22} {:<width$} {:>13} {:>10} {:>25} {:>4} {:>9} {:>9}  {}",
            r.quantity,
            point(r),
            value,
            stderr,
            ci,
            r.n_replicas,
            bounded,
            loo,
            r.note
        );
    }
}

/// The most bootstrap resamples a fit draws (each refits the divergence).
const MAX_BOOTSTRAP: usize = 100_000;

pub fn main(a: FitArgs) -> Result<Exit> {
    if let Some(p) = a.phi_c
        && !(p > 0.0 && p < 1.0)
    {
        anyhow::bail!("--phi-c {p}: expected a gas fraction in (0, 1)");
    }
    if a.bootstrap > MAX_BOOTSTRAP {
        anyhow::bail!(
            "--bootstrap {}: expected at most {MAX_BOOTSTRAP} resamples",
            a.bootstrap
        );
    }
    if let Some(path) = &a.save_reference {
        // checked before the fit's work: only a reference wetfoam wrote is replaced
        store::owned::may_replace(path, reference::is_reference).map_err(anyhow::Error::msg)?;
    }
    let (rows, slopes) = fit_directory(&a.dir, a.bootstrap, a.seed, a.phi_c, a.censoring.rule())
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("cannot fit {}", a.dir.display()))?;
    let md = vec![
        ("wetfoam.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("wetfoam.schema_version".to_string(), SCHEMA_VERSION.to_string()),
        ("wetfoam.bootstrap_seed".to_string(), a.seed.to_string()),
        (
            "wetfoam.censoring".to_string(),
            format!("{:?}", a.censoring).to_lowercase(),
        ),
    ];
    store::write_table(&fits::fits(&rows), &a.dir.join("fits.parquet"), &md)?;
    store::write_table(&fits::fits_wide(&rows), &a.dir.join("fits_wide.parquet"), &md)?;
    store::write_table(&fits::local_slopes(&slopes), &a.dir.join("local_slopes.parquet"), &md)?;
    if !a.quiet {
        print_rows(&rows);
        wetfoam::outln!(
            "wrote {}, {} and {}",
            a.dir.join("fits.parquet").display(),
            a.dir.join("fits_wide.parquet").display(),
            a.dir.join("local_slopes.parquet").display()
        );
    }
    if let Some(path) = a.save_reference {
        let r = reference::from_rows(
            &rows,
            &format!("fits of {} (wetfoam {})", a.dir.display(), env!("CARGO_PKG_VERSION")),
        );
        let text = format!(
            "# Reference fits for `wetfoam check`. Regenerate with:\n#   wetfoam fit {} --save-reference {}\n{}",
            a.dir.display(),
            path.display(),
            toml::to_string(&r)?
        );
        store::atomic::write_bytes(&path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
        wetfoam::outln!(
            "reference with {} quantities written to {}",
            r.quantity.len(),
            path.display()
        );
    }
    Ok(Exit::Success)
}
