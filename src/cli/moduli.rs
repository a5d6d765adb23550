//! `wetfoam moduli`: the complex shear modulus G*(ω) of one saved snapshot.

use crate::Exit;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use wetfoam::engine::foam::Foam;
use wetfoam::engine::space::PeriodicBox;
use wetfoam::mechanics::matrices::Damping;
use wetfoam::mechanics::modulus::log_grid;
use wetfoam::mechanics::response::{ResponseSpec, respond};
use wetfoam::store::dataset::{column_f64, column_str, read_all};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam moduli results/smoke --run-id 86479ab6a53ad901 --t-star 0\n  wetfoam moduli results/one --run-id 721b4bf3b3f1a737 --t-star 100 --damping mean-field --n-omega 64"
)]
pub struct ModuliArgs {
    /// A results directory (of `wetfoam sweep` or `wetfoam run`).
    pub dir: PathBuf,
    /// The replica.
    #[arg(long)]
    pub run_id: String,
    /// The snapshot's age t* (one of the snapshot times of the run).
    #[arg(long, allow_negative_numbers = true)]
    pub t_star: f64,
    /// Damping model: contact (relative velocities of touching bubbles) or mean_field (drag against the affine flow).
    #[arg(long, value_enum, default_value_t = DampingArg::Contact)]
    pub damping: DampingArg,
    /// Damping coefficient b.
    #[arg(long, default_value_t = 1.0)]
    pub b: f64,
    /// Lowest angular frequency ω of the grid, in inverse mechanical time.
    #[arg(long, default_value_t = 1e-5)]
    pub omega_from: f64,
    /// Highest angular frequency ω of the grid.
    #[arg(long, default_value_t = 1e2)]
    pub omega_to: f64,
    /// Number of log-spaced frequencies from --omega-from to --omega-to.
    #[arg(long, default_value_t = 32)]
    pub n_omega: usize,
}

/// The most frequencies one `moduli` call solves for (each is a sparse complex solve).
const MAX_OMEGAS: usize = 100_000;

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum DampingArg {
    Contact,
    /// (also spelled mean_field, as in manifests)
    #[value(alias = "mean_field")]
    MeanField,
}

pub fn main(a: ModuliArgs) -> Result<Exit> {
    let finite = [a.omega_from, a.omega_to, a.b, a.t_star].iter().all(|x| x.is_finite());
    if !(finite && a.omega_from > 0.0 && a.omega_to >= a.omega_from && a.b > 0.0) {
        bail!(
            "expected finite 0 < --omega-from <= --omega-to and --b > 0 (got {}, {}, {})",
            a.omega_from,
            a.omega_to,
            a.b
        );
    }
    if !(1..=MAX_OMEGAS).contains(&a.n_omega) {
        bail!("--n-omega {}: expected 1 to {MAX_OMEGAS} frequencies", a.n_omega);
    }
    if a.t_star < 0.0 {
        bail!("--t-star {}: expected a snapshot age t* >= 0", a.t_star);
    }
    let parts = a.dir.join("snapshots");
    let path = if parts.is_dir() {
        parts.join(format!("{}.parquet", a.run_id))
    } else {
        a.dir.join("snapshots.parquet")
    };
    let snap = read_all(&path).with_context(|| format!("no snapshots for run {} in {}", a.run_id, a.dir.display()))?;
    let runs = read_all(&a.dir.join("runs.parquet"))?;
    let ids = column_str(&runs, "run_id").map_err(anyhow::Error::msg)?;
    let row = ids
        .iter()
        .position(|x| x == &a.run_id)
        .with_context(|| format!("run {} is not in runs.parquet", a.run_id))?;
    let col = |b: &arrow_array::RecordBatch, n: &str| column_f64(b, n).map_err(anyhow::Error::msg);
    let f0 = col(&runs, "mean_radius")?[row];
    let (skin, tol) = (col(&runs, "skin")?[row] * f0, col(&runs, "contact_tol")?[row]);
    let rid = column_str(&snap, "run_id").map_err(anyhow::Error::msg)?;
    let t = col(&snap, "t_star")?;
    let times: Vec<f64> = {
        let mut v: Vec<f64> = t.clone();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let sel: Vec<usize> = (0..t.len())
        .filter(|&k| rid[k] == a.run_id && (t[k] - a.t_star).abs() <= 1e-9 * a.t_star.max(1.0))
        .collect();
    if sel.is_empty() {
        bail!(
            "run {} has no snapshot at t* = {}; snapshot times: {:?}",
            a.run_id,
            a.t_star,
            times
        );
    }
    let (x, y, r, lx, ly) = (
        col(&snap, "x")?,
        col(&snap, "y")?,
        col(&snap, "radius")?,
        col(&snap, "lx")?,
        col(&snap, "ly")?,
    );
    let foam = Foam::new(
        PeriodicBox {
            lx: lx[sel[0]],
            ly: ly[sel[0]],
        },
        sel.iter().map(|&k| [x[k], y[k]]).collect(),
        sel.iter().map(|&k| r[k]).collect(),
    );
    let damping = match a.damping {
        DampingArg::Contact => Damping::contact(a.b),
        DampingArg::MeanField => Damping::MeanField { b: a.b },
    };
    let spec = ResponseSpec {
        omegas: log_grid(a.omega_from, a.omega_to, a.n_omega),
        damping,
        ftol: wetfoam::engine::minimize::FIRE_FTOL,
        contact_tol: tol,
        skin,
    };
    let res = respond(&foam, f0, &spec)?;
    wetfoam::outln!(
        "run {} at t* = {}: {} bubbles, backbone {} (z = {:.4}), pressure {:.4e}, force residual {:.1e}",
        a.run_id,
        a.t_star,
        foam.len(),
        res.n_backbone,
        res.z,
        res.pressure,
        res.residual
    );
    wetfoam::outln!(
        "  G_static = {:.6e}  G_aff = {:.6e}  G'(∞) = {:.6e}  η_∞ = {:.6e}  τ_r = {}",
        res.g_static,
        res.g_aff,
        res.g_inf,
        res.eta_inf,
        res.tau_r.map_or("none on the grid".into(), |t| format!("{t:.6e}"))
    );
    wetfoam::outln!("{:>14} {:>14} {:>14}", "omega", "G'", "G''");
    for (w, g) in res.omegas.iter().zip(&res.g) {
        wetfoam::outln!("{w:>14.6e} {:>14.6e} {:>14.6e}", g.re, g.im);
    }
    Ok(Exit::Success)
}
