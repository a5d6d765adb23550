//! A sweep's results directory: one part file per replica and table, written atomically,
//! the replica's `runs` row written last as its completion record, and `runs.parquet`
//! assembled from those rows.
//!
//! ```text
//! <dir>/manifest.toml                     the current manifest
//! <dir>/manifests/<hash>.toml             every manifest that has run here (BLAKE3 of its text)
//! <dir>/runs.parquet                      assembled, one row per replica of the current plan
//! <dir>/runs/<run_id>.parquet             one row: written last, marks completion
//! <dir>/timeseries/<run_id>.parquet       (and distributions/, histograms/, snapshots/)
//! <dir>/checkpoints/<run_id>.ckpt         a replica in progress; removed once it is complete
//! <dir>/checkpoints/<run_id>.ckpt.stale   one that could not be resumed, kept (not read again)
//! <dir>/preparations/<key>.prep           packings shared by paired replicas
//! ```
//! A replica with files here that the current manifest no longer plans is an *orphan* (left
//! by an earlier manifest): runs.parquet leaves it out, `status` lists it, `clean` removes it.

use super::atomic::{TEMPORARY_SUFFIX, io_error as io, temporary};
use super::error::StoreError;
use super::parquet::write_table;
use super::table::Table;
use arrow_array::{Array, RecordBatch, StringArray};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where an unusable checkpoint is kept: beside it, `<run_id>.ckpt.stale` (then `.stale.1`,
/// `.stale.2`, … if taken), so that the build that wrote it can still resume from it
/// (rename it back) and no later discard overwrites it.
pub fn stale_path(path: &Path) -> PathBuf {
    let name = path.file_name().unwrap_or_default().to_string_lossy().into_owned();
    (0..)
        .map(|k| {
            let suffix = if k == 0 {
                STALE.to_string()
            } else {
                format!("{STALE}.{k}")
            };
            path.with_file_name(format!("{name}{suffix}"))
        })
        .find(|p| !p.exists())
        .expect("an unbounded range")
}

/// What `stale_path` appends to a checkpoint's name.
const STALE: &str = ".stale";

/// The replica a kept-aside checkpoint belongs to, if `name` is one of `stale_path`'s names
/// (`<run_id>.ckpt.stale` or `<run_id>.ckpt.stale.<k>`).
fn kept_owner(name: &str) -> Option<&str> {
    let (id, rest) = name.split_once(".ckpt")?;
    let k = rest.strip_prefix(STALE)?;
    let numbered = |d: &str| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit());
    (k.is_empty() || k.strip_prefix('.').is_some_and(numbered)).then_some(id)
}

pub const PART_TABLES: [&str; 4] = ["timeseries", "distributions", "histograms", "snapshots"];

/// The part tables of a sweep with a `[mechanics]` section.
pub const MECHANICS_TABLES: [&str; 2] = ["moduli", "mechanics"];

/// Every directory of part files (the completion records in runs/ included).
const PART_DIRS: [&str; 7] = [
    "runs",
    "timeseries",
    "distributions",
    "histograms",
    "snapshots",
    "moduli",
    "mechanics",
];

/// The tables `wetfoam fit` derives from a results directory, in it (one list for every
/// place that must know them: what a directory may hold, what `run --force` removes).
pub const DERIVED_TABLES: [&str; 3] = ["fits.parquet", "fits_wide.parquet", "local_slopes.parquet"];

/// Files and folders a sweep directory holds besides the part folders, checkpoints and
/// derived tables.
const KNOWN_FILES: [&str; 6] = [
    "manifest.toml",
    MANIFESTS,
    "runs.parquet",
    ".wetfoam.lock",
    "slurm",
    "report",
];

/// Checkpoints of replicas in progress (not results: never read by the fit layer).
const CHECKPOINTS: &str = "checkpoints";

/// Every manifest that has run in the directory, by hash.
const MANIFESTS: &str = "manifests";

/// Prepared packings shared by paired replicas (`sweep::preparations`).
pub const PREPARATIONS: &str = "preparations";

pub struct Dataset {
    pub dir: PathBuf,
}

/// How a replica's completion record reads.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PartState {
    Missing,
    Done,
    Failed(String),
    /// The record exists but cannot be read (truncated or corrupt).
    Corrupt(String),
}

impl Dataset {
    /// Open (creating the directory, its completion records and checkpoints) a results
    /// directory. Table folders appear with their first part, so a sweep without mechanics
    /// has no empty moduli/ or mechanics/ that a glob would trip over.
    pub fn create(dir: &Path) -> Result<Dataset, StoreError> {
        for sub in ["runs", CHECKPOINTS] {
            let d = dir.join(sub);
            std::fs::create_dir_all(&d).map_err(io(&d))?;
        }
        Ok(Dataset { dir: dir.to_path_buf() })
    }

    pub fn open(dir: &Path) -> Dataset {
        Dataset { dir: dir.to_path_buf() }
    }

    pub fn part(&self, table: &str, run_id: &str) -> PathBuf {
        self.dir.join(table).join(format!("{run_id}.parquet"))
    }

    /// Where a replica's checkpoint lives.
    pub fn checkpoint(&self, run_id: &str) -> PathBuf {
        self.dir.join(CHECKPOINTS).join(format!("{run_id}.ckpt"))
    }

    /// The checkpoints kept aside here (`stale_path`) because they could not be resumed,
    /// by replica, each replica's sorted by name: one read of the directory.
    pub fn kept_checkpoints(&self) -> BTreeMap<String, Vec<PathBuf>> {
        let mut by_id: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
        let Ok(rd) = std::fs::read_dir(self.dir.join(CHECKPOINTS)) else {
            return by_id;
        };
        for e in rd.flatten().filter(|e| e.path().is_file()) {
            if let Some(id) = kept_owner(&e.file_name().to_string_lossy()) {
                by_id.entry(id.to_string()).or_default().push(e.path());
            }
        }
        by_id.values_mut().for_each(|v| v.sort());
        by_id
    }

    /// Drop a replica's checkpoint (once its completion record is written, or to rerun it).
    pub fn remove_checkpoint(&self, run_id: &str) -> Result<(), StoreError> {
        super::checkpoint::remove(&self.checkpoint(run_id))
    }

    /// Whether this directory may take results of the sweep `name`: it must be absent or
    /// empty, or hold that sweep's results (its manifest.toml names it) and nothing wetfoam
    /// does not write. Returns why not.
    pub fn ownership(&self, name: &str) -> Result<(), String> {
        let Ok(rd) = std::fs::read_dir(&self.dir) else {
            return Ok(());
        };
        let manifest = self.dir.join("manifest.toml");
        if let Ok(text) = std::fs::read_to_string(&manifest) {
            let owner = text
                .parse::<toml::Table>()
                .ok()
                .and_then(|t| t.get("sweep")?.get("name")?.as_str().map(String::from));
            match owner {
                Some(o) if o == name => {}
                Some(o) => {
                    return Err(format!(
                        "{} holds the results of sweep `{o}` (its manifest.toml), not `{name}`",
                        self.dir.display()
                    ));
                }
                None => return Err(format!("{} is not a wetfoam manifest", manifest.display())),
            }
        }
        let known = |f: &str| {
            KNOWN_FILES.contains(&f)
                || DERIVED_TABLES.contains(&f)
                || PART_DIRS.contains(&f)
                || [CHECKPOINTS, PREPARATIONS].contains(&f)
                || f.ends_with(TEMPORARY_SUFFIX)
                || crate::store::lock::is_shard_lock_file(f)
        };
        let mut foreign: Vec<String> = rd
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|f| !known(f))
            .collect();
        if !foreign.is_empty() {
            foreign.sort();
            foreign.truncate(5);
            return Err(format!(
                "{} holds files wetfoam does not write ({}{})",
                self.dir.display(),
                foreign.join(", "),
                if foreign.len() == 5 { ", …" } else { "" }
            ));
        }
        Ok(())
    }

    /// Write the sweep's manifest beside its results as the current one, and keep it in the
    /// history `manifests/<hash>.toml` (atomically; `hash` is that of `src`).
    pub fn write_manifest(&self, src: &str, hash: &str) -> Result<(), StoreError> {
        let history = self.dir.join(MANIFESTS);
        std::fs::create_dir_all(&history).map_err(io(&history))?;
        let kept = self.kept_manifest(hash);
        if !kept.exists() {
            super::atomic::write_bytes(&kept, src.as_bytes())?;
        }
        super::atomic::write_bytes(&self.dir.join("manifest.toml"), src.as_bytes())
    }

    /// Where the manifest of this hash is kept once it has run here.
    pub fn kept_manifest(&self, hash: &str) -> PathBuf {
        self.dir.join(MANIFESTS).join(format!("{hash}.toml"))
    }

    /// The run ids of every replica with any file here (a record, a table part, a
    /// checkpoint or one kept aside), sorted.
    pub fn stored_ids(&self) -> Vec<String> {
        let mut ids: std::collections::BTreeSet<String> = self.kept_checkpoints().into_keys().collect();
        for (sub, ext) in PART_DIRS
            .map(|d| (d, ".parquet"))
            .into_iter()
            .chain([(CHECKPOINTS, ".ckpt")])
        {
            let Ok(rd) = std::fs::read_dir(self.dir.join(sub)) else {
                continue;
            };
            for e in rd.flatten() {
                if let Some(id) = e.file_name().to_string_lossy().strip_suffix(ext) {
                    ids.insert(id.to_string());
                }
            }
        }
        ids.into_iter().collect()
    }

    /// The replicas with files here that are not in `plan` (sorted): left by an earlier
    /// manifest.
    pub fn orphans(&self, plan: &[String]) -> Vec<String> {
        let planned: std::collections::HashSet<&str> = plan.iter().map(|s| s.as_str()).collect();
        self.stored_ids()
            .into_iter()
            .filter(|id| !planned.contains(id.as_str()))
            .collect()
    }

    /// Remove every file of a replica: its completion record first (so that an interrupted
    /// removal leaves an incomplete replica, never a complete-looking one), then its tables,
    /// its checkpoint and those kept aside. Returns the files removed.
    pub fn remove_replica(&self, run_id: &str) -> Result<usize, StoreError> {
        let mut n = 0;
        let files = PART_DIRS.map(|sub| self.part(sub, run_id));
        let kept = self.kept_checkpoints().remove(run_id).unwrap_or_default();
        for p in files.iter().chain([&self.checkpoint(run_id)]).chain(&kept) {
            if p.exists() {
                super::atomic::remove_if_present(p)?;
                n += 1;
            }
        }
        Ok(n)
    }

    /// Remove temporary files left by an interrupted writer: only wetfoam's own (their names
    /// end with `TEMPORARY_SUFFIX`), only in this directory and its table folders.
    pub fn clean_temporaries(&self) -> Result<usize, StoreError> {
        let mut n = 0;
        for sub in std::iter::once("").chain(PART_DIRS).chain([CHECKPOINTS, PREPARATIONS]) {
            let d = self.dir.join(sub);
            let Ok(rd) = std::fs::read_dir(&d) else { continue };
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().ends_with(TEMPORARY_SUFFIX) && e.path().is_file() {
                    std::fs::remove_file(e.path()).map_err(io(&e.path()))?;
                    n += 1;
                }
            }
        }
        Ok(n)
    }

    /// Remove the temporary files of these replicas only (a shard must not touch others').
    pub fn clean_temporaries_of(&self, run_ids: &[&str]) -> Result<usize, StoreError> {
        let mut n = 0;
        for id in run_ids {
            let files = PART_DIRS.map(|sub| self.part(sub, id));
            for p in files.iter().chain([&self.checkpoint(id)]).map(|f| temporary(f)) {
                if p.exists() {
                    std::fs::remove_file(&p).map_err(io(&p))?;
                    n += 1;
                }
            }
        }
        Ok(n)
    }

    /// Write a replica: its long tables first, its `runs` row last.
    pub fn write_replica(
        &self,
        run_id: &str,
        parts: &[Table],
        run_row: &Table,
        md: &[(String, String)],
    ) -> Result<(), StoreError> {
        for t in parts {
            let d = self.dir.join(t.name);
            std::fs::create_dir_all(&d).map_err(io(&d))?;
            write_table(t, &self.part(t.name, run_id), md)?;
        }
        write_table(run_row, &self.part("runs", run_id), md)
    }

    /// Read a replica's completion record (and check its long tables).
    pub fn state(&self, run_id: &str) -> PartState {
        self.state_expecting(run_id, &[])
    }

    /// Read a replica's completion record; complete means its long tables, and every table
    /// of `extra` (the mechanics tables of a sweep that plans them), are readable. A part
    /// of any other table that exists must be readable too.
    pub fn state_expecting(&self, run_id: &str, extra: &[&str]) -> PartState {
        let path = self.part("runs", run_id);
        if !path.exists() {
            return PartState::Missing;
        }
        let read = || -> Result<Option<String>, String> {
            let b = read_all(&path).map_err(|e| e.to_string())?;
            let col = b.column_by_name("status").ok_or("no status column")?;
            let status = col
                .as_any()
                .downcast_ref::<StringArray>()
                .ok_or("status is not a string")?;
            if status.len() != 1 {
                return Err(format!("{} rows, expected 1", status.len()));
            }
            // a record renamed (or copied) to another replica's name is not that replica's
            let named = column_str(&b, "run_id")?;
            if named[0] != run_id {
                return Err(format!("the record is run {}'s, not {run_id}'s", named[0]));
            }
            if status.value(0) == "done" {
                Ok(None)
            } else {
                let err = b
                    .column_by_name("error")
                    .and_then(|c| c.as_any().downcast_ref::<StringArray>().map(|a| a.value(0).to_string()));
                Ok(Some(err.unwrap_or_default()))
            }
        };
        match read() {
            Ok(None) => {
                // the long tables must be readable too
                for t in PART_TABLES.iter().chain(extra) {
                    if let Err(e) = self.part_of(t, run_id) {
                        return PartState::Corrupt(format!("{t}: {e}"));
                    }
                }
                for t in MECHANICS_TABLES.iter().filter(|t| !extra.contains(t)) {
                    if self.part(t, run_id).exists()
                        && let Err(e) = self.part_of(t, run_id)
                    {
                        return PartState::Corrupt(format!("{t}: {e}"));
                    }
                }
                PartState::Done
            }
            Ok(Some(e)) => PartState::Failed(e),
            Err(e) => PartState::Corrupt(e),
        }
    }

    /// A part file read whole, checked to hold only rows of `run_id`.
    fn part_of(&self, table: &str, run_id: &str) -> Result<RecordBatch, String> {
        let b = read_all(&self.part(table, run_id)).map_err(|e| e.to_string())?;
        if let Ok(ids) = column_str(&b, "run_id")
            && let Some(other) = ids.iter().find(|i| *i != run_id)
        {
            return Err(format!("it holds rows of run {other}, not only of {run_id}"));
        }
        Ok(b)
    }

    /// Whether a row of runs.parquet with this status stands for a replica here, by the one
    /// rule `status`, `fit`, `report` and `merge` share: its completion record and parts
    /// read as the row says (`state`). A row whose record was removed (to rerun it), was
    /// damaged, or belongs to another directory (a runs.parquet copied in) is stale.
    pub fn row_is_current(&self, run_id: &str, status: &str) -> bool {
        match self.state(run_id) {
            PartState::Done => status == "done",
            PartState::Failed(_) => status != "done",
            PartState::Missing | PartState::Corrupt(_) => false,
        }
    }

    /// Assemble `runs.parquet` from the completion records of `run_ids` that are readable,
    /// in that order; a damaged record is left out (its replica counts as not run, and
    /// runs again). Returns the number of rows.
    pub fn assemble_runs(&self, run_ids: &[String], md: &[(String, String)]) -> Result<usize, StoreError> {
        let mut batches = vec![];
        for id in run_ids {
            if matches!(self.state(id), PartState::Done | PartState::Failed(_)) {
                batches.push(read_all(&self.part("runs", id))?);
            }
        }
        let assembled = self.dir.join("runs.parquet");
        if batches.is_empty() {
            // none of the plan is complete: an earlier runs.parquet would describe other replicas
            super::atomic::remove_if_present(&assembled)?;
            return Ok(0);
        }
        let (schema, batches) = align(&batches).map_err(|cause| StoreError::Arrow {
            table: "runs".into(),
            cause,
        })?;
        let all = arrow_select::concat::concat_batches(&schema, &batches).map_err(|cause| StoreError::Arrow {
            table: "runs".into(),
            cause,
        })?;
        // the parts' schema metadata names one replica (its run_id and seed): not the table's
        let schema = std::sync::Arc::new(arrow_schema::Schema::new(all.schema().fields().clone()));
        let all = RecordBatch::try_new(schema, all.columns().to_vec()).map_err(|cause| StoreError::Arrow {
            table: "runs".into(),
            cause,
        })?;
        super::parquet::write_batch(&all, &assembled, md)?;
        Ok(all.num_rows())
    }
}

/// Batches of one table written by different versions, on one schema: the union of their
/// columns (in the order of the widest), a column a batch lacks filled with nulls (and
/// made nullable, as is one that any batch declares nullable). A record written before a column was added still counts, instead of
/// making the whole table unreadable; a column whose type changed is an error naming it.
pub fn align(batches: &[RecordBatch]) -> Result<(arrow_schema::SchemaRef, Vec<RecordBatch>), arrow_schema::ArrowError> {
    use arrow_schema::{ArrowError, Field, Schema};
    let Some(widest) = batches.iter().max_by_key(|b| b.num_columns()) else {
        return Ok((std::sync::Arc::new(Schema::empty()), vec![]));
    };
    let mut fields: Vec<Field> = widest.schema().fields().iter().map(|f| f.as_ref().clone()).collect();
    for b in batches {
        for f in b.schema().fields() {
            if !fields.iter().any(|g| g.name() == f.name()) {
                fields.push(f.as_ref().clone());
            }
        }
    }
    for f in &mut fields {
        let nullable_somewhere = batches
            .iter()
            .any(|b| b.schema().field_with_name(f.name()).map_or(true, |g| g.is_nullable()));
        if nullable_somewhere {
            *f = f.clone().with_nullable(true);
        }
    }
    let schema = std::sync::Arc::new(Schema::new(fields));
    let aligned = batches
        .iter()
        .map(|b| {
            let columns = schema
                .fields()
                .iter()
                .map(|f| match b.column_by_name(f.name()) {
                    Some(c) if c.data_type() == f.data_type() => Ok(c.clone()),
                    Some(c) => Err(ArrowError::SchemaError(format!(
                        "column `{}` is {} in one part and {} in another",
                        f.name(),
                        c.data_type(),
                        f.data_type()
                    ))),
                    None => Ok(arrow_array::new_null_array(f.data_type(), b.num_rows())),
                })
                .collect::<Result<Vec<_>, _>>()?;
            RecordBatch::try_new(schema.clone(), columns)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((schema, aligned))
}

/// Read a whole Parquet file into one batch.
pub fn read_all(path: &Path) -> Result<RecordBatch, StoreError> {
    let shown = || path.display().to_string();
    let f = std::fs::File::open(path).map_err(io(path))?;
    let pq = |cause| StoreError::Parquet { path: shown(), cause };
    let b = ParquetRecordBatchReaderBuilder::try_new(f).map_err(pq)?;
    let schema = b.schema().clone();
    let batches: Result<Vec<_>, _> = b.build().map_err(pq)?.collect();
    let batches = batches.map_err(|cause| StoreError::Arrow { table: shown(), cause })?;
    arrow_select::concat::concat_batches(&schema, &batches).map_err(|cause| StoreError::Arrow { table: shown(), cause })
}

/// A column read back as numbers (integers are widened), strings, for the fit layer.
pub fn column_f64(b: &RecordBatch, name: &str) -> Result<Vec<f64>, String> {
    use arrow_array::{Float64Array, Int64Array, UInt32Array, UInt64Array};
    let c = b.column_by_name(name).ok_or_else(|| format!("no column `{name}`"))?;
    if let Some(a) = c.as_any().downcast_ref::<Float64Array>() {
        return Ok(a.iter().map(|x| x.unwrap_or(f64::NAN)).collect());
    }
    if let Some(a) = c.as_any().downcast_ref::<Int64Array>() {
        return Ok(a.iter().map(|x| x.map_or(f64::NAN, |v| v as f64)).collect());
    }
    if let Some(a) = c.as_any().downcast_ref::<UInt64Array>() {
        return Ok(a.iter().map(|x| x.map_or(f64::NAN, |v| v as f64)).collect());
    }
    if let Some(a) = c.as_any().downcast_ref::<UInt32Array>() {
        return Ok(a.iter().map(|x| x.map_or(f64::NAN, |v| v as f64)).collect());
    }
    Err(format!("column `{name}` is {}, not numeric", c.data_type()))
}

pub fn column_str(b: &RecordBatch, name: &str) -> Result<Vec<String>, String> {
    let c = b.column_by_name(name).ok_or_else(|| format!("no column `{name}`"))?;
    let a = c
        .as_any()
        .downcast_ref::<StringArray>()
        .ok_or_else(|| format!("column `{name}` is not a string"))?;
    Ok((0..a.len())
        .map(|i| {
            if a.is_null(i) {
                String::new()
            } else {
                a.value(i).to_string()
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::{Array, ArrayRef, Float64Array, StringArray};
    use std::sync::Arc;

    fn batch(cols: Vec<(&str, ArrayRef)>) -> RecordBatch {
        RecordBatch::try_from_iter(cols).unwrap()
    }

    /// A record written before a column existed joins the table with nulls there; a
    /// column whose type changed is refused by name.
    #[test]
    fn parts_of_two_versions_align_on_the_union_of_their_columns() {
        let old = batch(vec![
            ("run_id", Arc::new(StringArray::from(vec!["a"])) as ArrayRef),
            ("phi", Arc::new(Float64Array::from(vec![0.9]))),
        ]);
        let new = batch(vec![
            ("run_id", Arc::new(StringArray::from(vec!["b"])) as ArrayRef),
            ("phi", Arc::new(Float64Array::from(vec![0.91]))),
            ("balance", Arc::new(StringArray::from(vec!["lbfgs"]))),
        ]);
        let (schema, parts) = align(&[old.clone(), new]).unwrap();
        let all = arrow_select::concat::concat_batches(&schema, &parts).unwrap();
        assert_eq!(all.num_rows(), 2);
        let balance = all.column_by_name("balance").unwrap();
        assert!(balance.is_null(0) && !balance.is_null(1));
        assert_eq!(column_str(&all, "run_id").unwrap(), vec!["a", "b"]);
        let retyped = batch(vec![
            ("run_id", Arc::new(StringArray::from(vec!["c"])) as ArrayRef),
            ("phi", Arc::new(StringArray::from(vec!["0.9"]))),
        ]);
        let e = align(&[old, retyped]).unwrap_err().to_string();
        assert!(e.contains("column `phi`"), "{e}");
    }
}
