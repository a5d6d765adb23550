//! `wetfoam fit`: α, τ_c, z crossings and the jamming divergence from a results directory.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use wetfoam::fit::{fit_directory, reference, report::fits_table};
use wetfoam::store::{self, tables::SCHEMA_VERSION};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam fit results/smoke\n  wetfoam fit results/smoke --save-reference analysis/reference/smoke.toml"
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
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
}

pub fn print_rows(rows: &[wetfoam::fit::FitRow]) {
    println!(
        "{:<22} {:>7} {:>6} {:>6} {:>12} {:>10} {:>25} {:>4}  note",
        "quantity", "phi", "kappa", "n", "value", "stderr", "95% interval", "reps"
    );
    for r in rows.iter().filter(|r| r.run_id.is_empty()) {
        let ci = if r.ci_low.is_finite() {
            format!("[{:.4}, {:.4}]", r.ci_low, r.ci_high)
        } else {
            "–".into()
        };
        let f = |x: f64| if x.is_nan() { "–".to_string() } else { format!("{x}") };
        println!(
            "{:<22} {:>7} {:>6} {:>6} {:>12.5} {:>10.2e} {:>25} {:>4}  {}",
            r.quantity,
            f(r.phi),
            f(r.kappa),
            f(r.n),
            r.value,
            r.stderr,
            ci,
            r.n_replicas,
            r.note
        );
    }
}

pub fn main(a: FitArgs) -> Result<i32> {
    let (rows, slopes) = fit_directory(&a.dir, a.bootstrap, a.seed, a.phi_c)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("cannot fit {}", a.dir.display()))?;
    let md = vec![
        ("wetfoam.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("wetfoam.schema_version".to_string(), SCHEMA_VERSION.to_string()),
        ("wetfoam.bootstrap_seed".to_string(), a.seed.to_string()),
    ];
    store::write_table(&fits_table(&rows), &a.dir.join("fits.parquet"), &md)?;
    store::write_table(&slopes, &a.dir.join("local_slopes.parquet"), &md)?;
    if !a.quiet {
        print_rows(&rows);
        println!(
            "wrote {} and {}",
            a.dir.join("fits.parquet").display(),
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
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
        println!(
            "reference with {} quantities written to {}",
            r.quantity.len(),
            path.display()
        );
    }
    Ok(0)
}
