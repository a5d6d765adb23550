//! Loading: the runs table and every completed replica's time series, as the fits use them.

use crate::store::dataset::{column_f64, column_str, read_all};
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

pub(super) struct Series {
    pub run_id: String,
    pub key: GridKey,
    pub t_end: f64,
    pub n_min: f64,
    /// The replica's last t* and why it ended.
    pub t_final: f64,
    pub end_reason: String,
    /// Whether the replica ran in the quasistatic mode, the one that can arrest.
    pub quasistatic: bool,
    pub t: Vec<f64>,
    pub r: Vec<f64>,
    pub r_nr: Vec<f64>,
    pub n: Vec<f64>,
    pub z: Vec<f64>,
}

/// Read the runs table and every replica's time series.
pub(super) fn load(dir: &Path) -> Result<Vec<Series>, String> {
    let runs = read_all(&dir.join("runs.parquet")).map_err(|e| e.to_string())?;
    let ids = column_str(&runs, "run_id")?;
    let status = column_str(&runs, "status")?;
    let cols = ["phi", "kappa", "n", "eps_k", "t_end", "n_min", "t_star_final"].map(|c| column_f64(&runs, c));
    let [phi, kappa, n, eps, t_end, n_min, t_final] = cols;
    let (phi, kappa, n, eps, t_end, n_min, t_final) = (phi?, kappa?, n?, eps?, t_end?, n_min?, t_final?);
    let end_reason = column_str(&runs, "end_reason")?;
    let dynamics = column_str(&runs, "dynamics")?;
    let points = column_str(&runs, "point_id").unwrap_or_else(|_| {
        (0..ids.len())
            .map(|k| crate::store::tables::legacy_point_id(kappa[k], n[k], eps[k], phi[k]))
            .collect()
    });
    let ds = crate::store::dataset::Dataset::open(dir);
    let mut out = vec![];
    for (k, id) in ids.iter().enumerate() {
        // the one completeness rule (a removed, damaged or foreign record is stale)
        if status[k] != "done" || !ds.row_is_current(id, &status[k]) {
            continue;
        }
        let path = ds.part("timeseries", id);
        let ts = read_all(&path).map_err(|e| e.to_string())?;
        let rid = column_str(&ts, "run_id")?;
        let sel: Vec<usize> = (0..rid.len()).filter(|&i| &rid[i] == id).collect();
        let pick = |name: &str| -> Result<Vec<f64>, String> {
            let c = column_f64(&ts, name)?;
            Ok(sel.iter().map(|&i| c[i]).collect())
        };
        out.push(Series {
            run_id: id.clone(),
            key: GridKey {
                point: points[k].clone(),
                phi: phi[k],
                kappa: kappa[k],
                n: n[k],
                eps_k: eps[k],
            },
            t_end: t_end[k],
            n_min: n_min[k],
            t_final: t_final[k],
            end_reason: end_reason[k].clone(),
            quasistatic: dynamics[k] == "quasistatic",
            t: pick("t_star")?,
            r: pick("mean_r")?,
            r_nr: pick("mean_r_nr")?,
            n: pick("n")?,
            z: pick("z")?,
        });
    }
    if out.is_empty() {
        return Err(format!("{}: no completed replica to fit", dir.display()));
    }
    Ok(out)
}
