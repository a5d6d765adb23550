//! `wetfoam compare`: results directories side by side (or the values of one axis in one
//! directory): one page of overlaid curves and fits, and the differences of every fitted
//! quantity in combined standard errors.

use crate::Exit;
use anyhow::{Result, bail};
use clap::Args;
use std::path::PathBuf;
use wetfoam::fit::{fit_directory, reference};
use wetfoam::report::compare::{self, Side, axis_value, without_axis};
use wetfoam::store::fits::FitRow;

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam compare results/heun results/rkc2 --out results/heun-vs-rkc2\n  wetfoam compare results/unjamming-eps-k --by eps_k\n\nEvery directory is fitted as `wetfoam check` fits it (the same bootstrap), so the \
differences are those `check --statistical` would report."
)]
pub struct CompareArgs {
    /// Results directories (two or more), or one with --by.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Compare the values of this axis of one directory (eps_k, dynamics, kappa, …) instead
    /// of directories.
    #[arg(long)]
    pub by: Option<String>,
    /// Where to write index.html [default: the first DIR/compare].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Bootstrap resamplings of the fits (as `check` uses them).
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Seed of the bootstrap resampling.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Rows whose key no longer holds the compared axis, so that sides match on the rest.
fn matched(rows: Vec<FitRow>, axis: Option<&str>) -> Vec<FitRow> {
    rows.into_iter()
        .map(|mut r| {
            if let Some(a) = axis {
                r.point_id = without_axis(&r.point_id, Some(a));
                match a {
                    "phi" => r.phi = f64::NAN,
                    "kappa" => r.kappa = f64::NAN,
                    "n" => r.n = f64::NAN,
                    "eps_k" => r.eps_k = f64::NAN,
                    _ => {}
                }
            }
            r
        })
        .collect()
}

pub fn main(a: CompareArgs) -> Result<Exit> {
    let axis = a.by.as_deref();
    match (axis, a.dirs.len()) {
        (Some(_), 1) | (None, 2..) => {}
        (Some(_), _) => bail!(
            "--by compares the values of an axis in one directory; {} given",
            a.dirs.len()
        ),
        (None, _) => bail!("give two or more results directories, or one with --by AXIS"),
    }
    let fits = |dir: &PathBuf| -> Result<Vec<FitRow>> {
        let (rows, _) = fit_directory(dir, a.bootstrap, a.seed, None, wetfoam::fit::Censoring::Bounds)
            .map_err(anyhow::Error::msg)
            .map_err(|e| e.context(format!("cannot fit {}", dir.display())))?;
        Ok(rows)
    };
    let load = |dir: &PathBuf| wetfoam::report::data::load(dir).map_err(anyhow::Error::msg);
    let (sides, rows): (Vec<Side>, Vec<(String, Vec<FitRow>)>) = match axis {
        Some(ax) => {
            let dir = &a.dirs[0];
            let sides = compare::split(load(dir)?, ax).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
            let all = fits(dir)?;
            let rows = sides
                .iter()
                .map(|s| {
                    let own: Vec<FitRow> = all
                        .iter()
                        .filter(|r| axis_value(&r.point_id, ax) == s.value.as_deref())
                        .cloned()
                        .collect();
                    (s.label.clone(), matched(own, axis))
                })
                .collect();
            (sides, rows)
        }
        None => {
            let mut sides = vec![];
            let mut rows = vec![];
            for dir in &a.dirs {
                let label = dir.display().to_string();
                sides.push(Side {
                    label: label.clone(),
                    value: None,
                    data: load(dir)?,
                });
                rows.push((label, fits(dir)?));
            }
            (sides, rows)
        }
    };
    let mut diffs = String::new();
    let mut beyond = 0;
    let base = reference::from_rows(&rows[0].1, &rows[0].0);
    for (label, r) in &rows[1..] {
        let d = reference::check_statistical(&base, r, reference::STATISTICAL_SIGMAS);
        let moved = d.iter().filter(|x| !x.ok).count();
        beyond += moved;
        let gated = d.iter().filter(|x| x.gated).count();
        diffs.push_str(&format!(
            "{} (reference column) against {label}: {moved} of {gated} quantities with an uncertainty differ by more than {} combined standard errors\n",
            rows[0].0,
            reference::STATISTICAL_SIGMAS
        ));
        diffs.push_str(&reference::render(&d));
        diffs.push('\n');
    }
    let outcomes = compare::figures(&sides, axis);
    let title: Vec<&str> = sides.iter().map(|s| s.label.as_str()).collect();
    let html = compare::page(&title.join(" | "), &sides, &outcomes, &diffs);
    let out = a.out.unwrap_or_else(|| a.dirs[0].join("compare"));
    let mut ledger = wetfoam::store::owned::Ledger::claim(&out, "compare", &[], &[]).map_err(anyhow::Error::msg)?;
    ledger
        .write("index.html", html.as_bytes())
        .map_err(anyhow::Error::msg)?;
    let drawn = outcomes
        .iter()
        .filter(|o| matches!(o, wetfoam::report::figures::Drawing::Drawn(_)))
        .count();
    wetfoam::outln!("{diffs}");
    wetfoam::outln!(
        "compared {} sides: {drawn} figures, {beyond} quantities beyond {} combined standard errors -> {}",
        sides.len(),
        reference::STATISTICAL_SIGMAS,
        out.join("index.html").display()
    );
    Ok(Exit::Success)
}
