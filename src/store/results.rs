//! A results directory read back: the one reader that `fit` and `report` share. Which rows
//! of runs.parquet count is the dataset's rule (`Dataset::row_is_current`: a removed,
//! damaged or foreign record is stale); a replica's rows of a table are its part file,
//! filtered to its run id (a part may hold only its own replica's rows).

use super::dataset::{Dataset, column_f64, column_str, read_all};
use arrow_array::RecordBatch;
use std::path::Path;

/// One current row of the runs table, as the readers use it.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    pub run_id: String,
    /// The manifest's grid point (`point_id`: every axis with its value).
    pub point_id: String,
    pub replica: usize,
    pub phi: f64,
    pub kappa: f64,
    pub n: f64,
    pub eps_k: f64,
    /// R̄, the unit of length (NaN in a table without the column).
    pub mean_radius: f64,
    pub dynamics: String,
    /// The overdamped integrator ("heun" in a table without the column) and its tolerance
    /// (NaN without the column).
    pub integrator: String,
    pub tol: f64,
    pub status: String,
    pub error: String,
    pub end_reason: String,
    pub t_end: f64,
    pub n_min: f64,
    /// The replica's last t*.
    pub t_final: f64,
    pub wall_seconds: f64,
}

/// The rows of runs.parquet that count, in table order.
pub fn current_runs(dir: &Path) -> Result<Vec<RunRow>, String> {
    let runs =
        read_all(&dir.join("runs.parquet")).map_err(|e| format!("{e} (is {} a results directory?)", dir.display()))?;
    let ids = column_str(&runs, "run_id")?;
    let num = |c: &str| column_f64(&runs, c);
    let [phi, kappa, eps, n, rep, t_final, t_end, n_min, wall] = [
        "phi",
        "kappa",
        "eps_k",
        "n",
        "replica",
        "t_star_final",
        "t_end",
        "n_min",
        "wall_seconds",
    ]
    .map(num);
    let (phi, kappa, eps, n, rep, t_final, t_end, n_min, wall) =
        (phi?, kappa?, eps?, n?, rep?, t_final?, t_end?, n_min?, wall?);
    let [status, error, end, dynamics] = ["status", "error", "end_reason", "dynamics"].map(|c| column_str(&runs, c));
    let (status, error, end, dynamics) = (status?, error?, end?, dynamics?);
    // runs tables of schema 3 have no point_id: the numbers stand for the point
    let point_ids = column_str(&runs, "point_id").unwrap_or_else(|_| {
        (0..ids.len())
            .map(|k| super::tables::legacy_point_id(kappa[k], n[k], eps[k], phi[k]))
            .collect()
    });
    let mean_radius = num("mean_radius").unwrap_or_else(|_| vec![f64::NAN; ids.len()]);
    let tol = num("tol").unwrap_or_else(|_| vec![f64::NAN; ids.len()]);
    let integrator = column_str(&runs, "integrator").unwrap_or_else(|_| vec!["heun".into(); ids.len()]);
    let ds = Dataset::open(dir);
    Ok((0..ids.len())
        .filter(|&k| ds.row_is_current(&ids[k], &status[k]))
        .map(|k| RunRow {
            run_id: ids[k].clone(),
            point_id: point_ids[k].clone(),
            replica: rep[k] as usize,
            phi: phi[k],
            kappa: kappa[k],
            n: n[k],
            eps_k: eps[k],
            mean_radius: mean_radius[k],
            dynamics: dynamics[k].clone(),
            integrator: integrator[k].clone(),
            tol: tol[k],
            status: status[k].clone(),
            error: error[k].clone(),
            end_reason: end[k].clone(),
            t_end: t_end[k],
            n_min: n_min[k],
            t_final: t_final[k],
            wall_seconds: wall[k],
        })
        .collect())
}

/// Replica `id`'s rows of `table` (None when it has no part there).
pub fn replica_rows(dir: &Path, table: &str, id: &str) -> Result<Option<RecordBatch>, String> {
    let path = Dataset::open(dir).part(table, id);
    if !path.exists() {
        return Ok(None);
    }
    let b = read_all(&path).map_err(|e| e.to_string())?;
    let ids = column_str(&b, "run_id")?;
    if ids.iter().all(|i| i == id) {
        return Ok(Some(b));
    }
    let mask = arrow_array::BooleanArray::from(ids.iter().map(|i| i == id).collect::<Vec<_>>());
    arrow_select::filter::filter_record_batch(&b, &mask)
        .map(Some)
        .map_err(|e| e.to_string())
}

/// One replica's time series: the columns that fits and figures read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeSeries {
    pub t: Vec<f64>,
    pub n: Vec<f64>,
    /// ⟨R⟩, and ⟨R⟩ over non-rattlers.
    pub r: Vec<f64>,
    pub r_nr: Vec<f64>,
    /// NaN where no backbone is left (null in the table).
    pub z: Vec<f64>,
    /// The fraction of bubbles that are rattlers.
    pub rattlers: Vec<f64>,
    /// Exchange through films and the continuous phase, mean overlap and chord (NaN in
    /// tables written before these columns existed).
    pub film: Vec<f64>,
    pub continuous: Vec<f64>,
    pub overlap: Vec<f64>,
    pub chord: Vec<f64>,
}

/// Replica `id`'s time series (None when it has no part).
pub fn timeseries(dir: &Path, id: &str) -> Result<Option<TimeSeries>, String> {
    let Some(b) = replica_rows(dir, "timeseries", id)? else {
        return Ok(None);
    };
    let t = column_f64(&b, "t_star")?;
    let optional = |name: &str| column_f64(&b, name).unwrap_or_else(|_| vec![f64::NAN; t.len()]);
    Ok(Some(TimeSeries {
        n: column_f64(&b, "n")?,
        r: column_f64(&b, "mean_r")?,
        r_nr: column_f64(&b, "mean_r_nr")?,
        z: column_f64(&b, "z")?,
        rattlers: optional("rattler_fraction"),
        film: optional("film_exchange"),
        continuous: optional("continuous_exchange"),
        overlap: optional("mean_overlap"),
        chord: optional("mean_chord"),
        t,
    }))
}
