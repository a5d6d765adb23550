//! Loading: every completed replica's grid point and time series, as the fits use them.

use crate::store::results::{TimeSeries, current_runs, timeseries};
use std::path::Path;

/// A grid point: what fits group replicas by. `point` is the manifest's grid point (the
/// runs table's `point_id`), so that two points differing in any axis (the dynamics, ε_K,
/// N, …) are never pooled; φ, κ, N and ε_K are carried for the fit rows. A row that is not
/// grouped by one of them (φ_c per family of points, the β collapse over the sweep) has NaN
/// there.
#[derive(Clone, Debug, PartialEq)]
pub struct GridKey {
    pub point: String,
    pub phi: f64,
    pub kappa: f64,
    pub n: f64,
    pub eps_k: f64,
}

/// An ordered map key of a `GridKey`: the point, then the exact bits of the numbers.
pub type GroupKey = (String, [u64; 4]);

impl GridKey {
    /// No grouping key at all.
    pub fn none() -> GridKey {
        GridKey {
            point: String::new(),
            phi: f64::NAN,
            kappa: f64::NAN,
            n: f64::NAN,
            eps_k: f64::NAN,
        }
    }

    /// A family of grid points that differ only in φ (a φ scan), at κ.
    pub fn family(point: &str, kappa: f64) -> GridKey {
        GridKey {
            point: point.into(),
            kappa,
            ..GridKey::none()
        }
    }

    /// The map key: the values are read back bit for bit.
    pub fn group(&self) -> GroupKey {
        (
            self.point.clone(),
            [self.phi, self.kappa, self.n, self.eps_k].map(f64::to_bits),
        )
    }

    pub fn from_group((point, b): &GroupKey) -> GridKey {
        let [phi, kappa, n, eps_k] = b.map(f64::from_bits);
        GridKey {
            point: point.clone(),
            phi,
            kappa,
            n,
            eps_k,
        }
    }

    /// The family of this point across φ: its label without the φ axis (`phi=…`), so that
    /// φ_c and the jamming bracket are fitted per family and never across, say, two
    /// dynamics modes.
    pub fn phi_family(&self) -> String {
        crate::store::tables::phi_family(&self.point)
    }
}

/// A completed replica as the fits use it: its grid point, how it ended, its time series.
pub(super) struct ReplicaData {
    pub run_id: String,
    pub key: GridKey,
    pub t_end: f64,
    pub n_min: f64,
    /// The replica's last t* and why it ended.
    pub t_final: f64,
    pub end_reason: String,
    /// Whether the replica ran in the quasistatic mode, the one that can arrest.
    pub quasistatic: bool,
    /// R̄, the unit of length.
    pub mean_radius: f64,
    /// Heun's tolerance when the replica was integrated by Heun (overdamped mode), else None.
    pub heun_tol: Option<f64>,
    pub ts: TimeSeries,
}

/// Every current, completed replica with its time series (through the one reader of a
/// results directory, `store::results`).
pub(super) fn load(dir: &Path) -> Result<Vec<ReplicaData>, String> {
    let mut out = vec![];
    for run in current_runs(dir)?.into_iter().filter(|r| r.status == "done") {
        let ts = timeseries(dir, &run.run_id)?
            .ok_or_else(|| format!("{}: replica {} has no time series", dir.display(), run.run_id))?;
        out.push(ReplicaData {
            key: GridKey {
                point: run.point_id,
                phi: run.phi,
                kappa: run.kappa,
                n: run.n,
                eps_k: run.eps_k,
            },
            t_end: run.t_end,
            n_min: run.n_min,
            t_final: run.t_final,
            quasistatic: run.dynamics == "quasistatic",
            mean_radius: run.mean_radius,
            heun_tol: (run.dynamics != "quasistatic" && run.integrator == "heun").then_some(run.tol),
            end_reason: run.end_reason,
            run_id: run.run_id,
            ts,
        });
    }
    if out.is_empty() {
        return Err(format!("{}: no completed replica to fit", dir.display()));
    }
    Ok(out)
}
