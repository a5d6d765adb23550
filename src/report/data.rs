//! What the report draws, read from a results directory's Parquet tables only: the runs
//! table (current replicas), each replica's time series, size distributions, snapshots,
//! local slopes, moduli and mechanics parts, and the fits, through the reader `fit` uses
//! too (`store::results`).

use crate::store::dataset::{column_f64, column_str, read_all};
use crate::store::results::{RunRow, TimeSeries, current_runs, replica_rows, timeseries};
use arrow_array::RecordBatch;
use std::collections::BTreeMap;
use std::path::Path;

/// A grid point: what distinguishes replicas' parameters in a sweep (φ, κ, ε_K, N, mode).
#[derive(Clone, Debug, PartialEq, PartialOrd)]
pub struct Point {
    pub phi: f64,
    pub kappa: f64,
    pub eps_k: f64,
    pub n: f64,
    pub dynamics: String,
    /// The runs table's `point_id`: every axis of the sweep with its value.
    pub id: String,
}

impl Point {
    /// Every axis of the sweep with its value (so that two curves that differ in any axis
    /// are told apart); φ and κ for a single run.
    pub fn label(&self) -> String {
        self.label_except(None)
    }

    /// The label of a curve in a figure of one κ: every axis but κ (φ for a single run).
    pub fn label_within_kappa(&self) -> String {
        self.label_except(Some("kappa"))
    }

    fn label_except(&self, skip: Option<&str>) -> String {
        if self.id.is_empty() || self.id == crate::store::tables::SINGLE_POINT {
            return match skip {
                Some(_) => format!("φ = {}", self.phi),
                None => format!("φ = {} κ = {}", self.phi, self.kappa),
            };
        }
        let parts: Vec<String> = self
            .id
            .split(' ')
            .filter(|a| skip.is_none_or(|k| a.split_once('=').is_none_or(|(axis, _)| axis != k)))
            .map(|a| match a.split_once('=') {
                Some((k, v)) => format!("{} = {v}", axis_symbol(k)),
                None => a.to_string(),
            })
            .collect();
        if parts.is_empty() {
            format!("κ = {}", self.kappa)
        } else {
            parts.join(" ")
        }
    }
}

/// How an axis is written in a figure.
fn axis_symbol(axis: &str) -> &str {
    match axis {
        "phi" => "φ",
        "kappa" => "κ",
        "eps_k" => "ε_K",
        "n" => "N",
        other => other,
    }
}

/// A replica of the runs table with the grid point the figures group it by.
#[derive(Clone, Debug)]
pub struct ReplicaRun {
    pub point: Point,
    pub row: RunRow,
}

#[derive(Clone, Debug)]
pub struct SnapshotTable {
    pub t: f64,
    pub lx: f64,
    pub ly: f64,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub r: Vec<f64>,
    /// Rattlers (all false in tables written before the column existed).
    pub rattler: Vec<bool>,
}

/// One row of fits.parquet.
#[derive(Clone, Debug)]
pub struct Fit {
    pub quantity: String,
    pub run_id: String,
    /// The grid point, or for a fit across φ its family (fits.point_id; "" when absent).
    pub point_id: String,
    pub phi: f64,
    pub kappa: f64,
    pub value: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    pub window_lo: f64,
    pub window_hi: f64,
    pub estimate: String,
    pub note: String,
    pub n_replicas: f64,
}

#[derive(Clone, Debug)]
pub struct Mechanics {
    pub run_id: String,
    pub t: f64,
    pub tau_r: f64,
    pub g_static: f64,
    /// A stable minimum (tables written before the `stable` column: G_static ≥ 0).
    pub stable: bool,
}

/// (bin_lo, bin_hi, count) of one histogram bin.
pub type Bin = (f64, f64, f64);

/// (ω, G', G'') at one frequency.
pub type Modulus = (f64, f64, f64);

#[derive(Default)]
pub struct Data {
    /// Replicas of runs.parquet whose completion record (if the directory has records) exists.
    pub replicas: Vec<ReplicaRun>,
    pub series: BTreeMap<String, TimeSeries>,
    /// Per replica and bits of t*: the counts of R/⟨R⟩ on the histograms table's bins,
    /// as (bin_lo, bin_hi, count).
    pub histograms: BTreeMap<String, BTreeMap<u64, Vec<Bin>>>,
    pub snapshots: BTreeMap<String, Vec<SnapshotTable>>,
    /// Per replica: (t*, d ln⟨R⟩/d ln t*).
    pub slopes: BTreeMap<String, Vec<(f64, f64)>>,
    /// Per (replica, bits of t*): (ω, G', G'').
    pub moduli: BTreeMap<(String, u64), Vec<Modulus>>,
    pub mechanics: Vec<Mechanics>,
    pub fits: Vec<Fit>,
    pub has_fits: bool,
}

fn col(b: &RecordBatch, name: &str) -> Result<Vec<f64>, String> {
    column_f64(b, name)
}

pub fn load(dir: &Path) -> Result<Data, String> {
    let mut d = Data::default();
    for run in current_runs(dir)? {
        d.replicas.push(ReplicaRun {
            point: Point {
                phi: run.phi,
                kappa: run.kappa,
                eps_k: run.eps_k,
                n: run.n,
                dynamics: run.dynamics.clone(),
                id: run.point_id.clone(),
            },
            row: run,
        });
    }
    if d.replicas.is_empty() {
        return Err(format!(
            "{}: no row of runs.parquet has its completion record here (runs/<run_id>.parquet): nothing to report",
            dir.display()
        ));
    }
    let done: Vec<String> = d
        .replicas
        .iter()
        .filter(|r| r.row.status == "done")
        .map(|r| r.row.run_id.clone())
        .collect();
    for id in &done {
        if let Some(ts) = timeseries(dir, id)? {
            d.series.insert(id.clone(), ts);
        }
        if let Some(b) = replica_rows(dir, "histograms", id)? {
            d.histograms.insert(id.clone(), histograms(&b)?);
        }
        if let Some(b) = replica_rows(dir, "snapshots", id)? {
            d.snapshots.insert(id.clone(), snapshots(&b)?);
        }
        if let Some(b) = replica_rows(dir, "moduli", id)? {
            d.add_moduli(id, &b)?;
        }
        if let Some(b) = replica_rows(dir, "mechanics", id)? {
            d.add_mechanics(id, &b)?;
        }
    }
    let slopes = dir.join("local_slopes.parquet");
    if slopes.exists() {
        d.add_slopes(&read_all(&slopes).map_err(|e| e.to_string())?)?;
    }
    let fits = dir.join("fits.parquet");
    if fits.exists() {
        d.has_fits = true;
        d.add_fits(&read_all(&fits).map_err(|e| e.to_string())?)?;
    }
    Ok(d)
}

/// One replica's histograms by time (the bits of t*): (bin low, bin high, count) each.
fn histograms(b: &RecordBatch) -> Result<BTreeMap<u64, Vec<Bin>>, String> {
    let mut h: BTreeMap<u64, Vec<Bin>> = BTreeMap::new();
    let [t, lo, hi, c] = ["t_star", "bin_lo", "bin_hi", "count"].map(|c| col(b, c));
    let (t, lo, hi, c) = (t?, lo?, hi?, c?);
    for i in 0..t.len() {
        h.entry(t[i].to_bits()).or_default().push((lo[i], hi[i], c[i]));
    }
    Ok(h)
}

/// One replica's snapshots, in time order.
fn snapshots(b: &RecordBatch) -> Result<Vec<SnapshotTable>, String> {
    let [t, lx, ly, x, y, rad] = ["t_star", "lx", "ly", "x", "y", "radius"].map(|c| col(b, c));
    let (t, lx, ly, x, y, rad) = (t?, lx?, ly?, x?, y?, rad?);
    let rattler: Vec<bool> = b
        .column_by_name("rattler")
        .and_then(|c| c.as_any().downcast_ref::<arrow_array::BooleanArray>())
        .map_or(vec![false; t.len()], |a| (0..a.len()).map(|i| a.value(i)).collect());
    let mut snaps: Vec<SnapshotTable> = vec![];
    for i in 0..t.len() {
        if snaps.last().is_none_or(|s| s.t != t[i]) {
            snaps.push(SnapshotTable {
                t: t[i],
                lx: lx[i],
                ly: ly[i],
                x: vec![],
                y: vec![],
                r: vec![],
                rattler: vec![],
            });
        }
        let s = snaps.last_mut().expect("pushed");
        s.x.push(x[i]);
        s.y.push(y[i]);
        s.r.push(rad[i]);
        s.rattler.push(rattler[i]);
    }
    Ok(snaps)
}

impl Data {
    fn add_moduli(&mut self, id: &str, b: &RecordBatch) -> Result<(), String> {
        let [t, w, g1, g2] = ["t_star", "omega", "g1", "g2"].map(|c| col(b, c));
        let (t, w, g1, g2) = (t?, w?, g1?, g2?);
        for i in 0..t.len() {
            self.moduli
                .entry((id.to_string(), t[i].to_bits()))
                .or_default()
                .push((w[i], g1[i], g2[i]));
        }
        Ok(())
    }

    fn add_mechanics(&mut self, id: &str, b: &RecordBatch) -> Result<(), String> {
        let [t, tau, gs] = ["t_star", "tau_r", "g_static"].map(|c| col(b, c));
        let (t, tau, gs) = (t?, tau?, gs?);
        let stable = b
            .column_by_name("stable")
            .and_then(|c| c.as_any().downcast_ref::<arrow_array::BooleanArray>());
        for i in 0..t.len() {
            self.mechanics.push(Mechanics {
                run_id: id.to_string(),
                t: t[i],
                tau_r: tau[i],
                g_static: gs[i],
                stable: stable.map_or(gs[i] >= 0.0, |a| a.value(i)),
            });
        }
        Ok(())
    }

    fn add_slopes(&mut self, b: &RecordBatch) -> Result<(), String> {
        let (id, t, s) = (column_str(b, "run_id")?, col(b, "t_star")?, col(b, "slope_r")?);
        for i in 0..id.len() {
            self.slopes.entry(id[i].clone()).or_default().push((t[i], s[i]));
        }
        Ok(())
    }

    fn add_fits(&mut self, b: &RecordBatch) -> Result<(), String> {
        let [q, id, est, note] = ["quantity", "run_id", "estimate", "note"].map(|c| column_str(b, c));
        let (q, id, est, note) = (q?, id?, est?, note?);
        let point_ids = column_str(b, "point_id").unwrap_or_else(|_| vec![String::new(); q.len()]);
        let [phi, kappa, v, lo, hi, wlo, whi, nr] = [
            "phi",
            "kappa",
            "value",
            "ci_low",
            "ci_high",
            "window_lo",
            "window_hi",
            "n_replicas",
        ]
        .map(|c| col(b, c));
        let (phi, kappa, v, lo, hi, wlo, whi, nr) = (phi?, kappa?, v?, lo?, hi?, wlo?, whi?, nr?);
        for i in 0..q.len() {
            self.fits.push(Fit {
                quantity: q[i].clone(),
                run_id: id[i].clone(),
                point_id: point_ids[i].clone(),
                phi: phi[i],
                kappa: kappa[i],
                value: v[i],
                ci_low: lo[i],
                ci_high: hi[i],
                window_lo: wlo[i],
                window_hi: whi[i],
                estimate: est[i].clone(),
                note: note[i].clone(),
                n_replicas: nr[i],
            });
        }
        Ok(())
    }
}

impl Data {
    /// The grid points with their done replicas, in order.
    pub fn points(&self) -> Vec<(Point, Vec<&ReplicaRun>)> {
        let mut out: Vec<(Point, Vec<&ReplicaRun>)> = vec![];
        for r in self.replicas.iter().filter(|r| r.row.status == "done") {
            match out.iter_mut().find(|(p, _)| *p == r.point) {
                Some((_, v)) => v.push(r),
                None => out.push((r.point.clone(), vec![r])),
            }
        }
        out.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
        out
    }

    /// The per-point fit of `quantity` of grid point `p`, if any (by (φ, κ) in fits
    /// written before points were recorded).
    pub fn point_fit(&self, quantity: &str, p: &Point) -> Option<&Fit> {
        self.fits.iter().find(|f| {
            f.quantity == quantity
                && f.run_id.is_empty()
                && if f.point_id.is_empty() {
                    f.phi == p.phi && f.kappa == p.kappa
                } else {
                    f.point_id == p.id
                }
        })
    }

    /// The per-replica fits of `quantity` of these replicas.
    pub fn replica_fits<'a>(&'a self, quantity: &'a str, ids: &'a [&ReplicaRun]) -> impl Iterator<Item = &'a Fit> + 'a {
        self.fits
            .iter()
            .filter(move |f| f.quantity == quantity && ids.iter().any(|r| r.row.run_id == f.run_id))
    }

    /// A fit across φ (no φ), e.g. `phi_c`, of the family of points `family` at κ.
    pub fn sweep_fit(&self, quantity: &str, family: &str, kappa: f64) -> Option<&Fit> {
        self.fits.iter().find(|f| {
            f.quantity == quantity
                && f.run_id.is_empty()
                && f.point_id == family
                && f.kappa == kappa
                && f.value.is_finite()
        })
    }

    /// The families of points across φ (`phi_family` of their point_id) with their κ, in
    /// order.
    pub fn phi_families(&self) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = vec![];
        for (p, _) in self.points() {
            let f = (crate::store::tables::phi_family(&p.id), p.kappa);
            if !out.contains(&f) {
                out.push(f);
            }
        }
        out
    }
}
