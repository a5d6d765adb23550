//! Writing tables as zstd-compressed Parquet, atomically (temporary name, then rename).

use super::error::StoreError;
use super::table::Table;
use arrow_array::RecordBatch;
use arrow_schema::{Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::path::Path;
use std::sync::Arc;

/// The Arrow schema of a table, with each column's unit and meaning as field metadata.
pub fn arrow_schema(t: &Table) -> Schema {
    let fields: Vec<Field> = t
        .columns
        .iter()
        .map(|c| {
            let md = [
                ("unit".to_string(), c.unit.to_string()),
                ("description".to_string(), c.doc.to_string()),
            ];
            Field::new(c.name, c.data.data_type().clone(), c.nullable)
                .with_metadata(md.into_iter().collect::<std::collections::HashMap<_, _>>())
        })
        .collect();
    Schema::new(fields)
}

/// Write `t` to `path` atomically (`store::atomic`) with the given key-value metadata.
pub fn write_table(t: &Table, path: &Path, metadata: &[(String, String)]) -> Result<(), StoreError> {
    let schema = Arc::new(arrow_schema(t));
    let batch = RecordBatch::try_new(schema, t.columns.iter().map(|c| c.data.clone()).collect()).map_err(|cause| {
        StoreError::Arrow {
            table: t.name.to_string(),
            cause,
        }
    })?;
    write_batch(&batch, path, metadata)
}

/// Write one batch atomically as zstd Parquet.
pub fn write_batch(batch: &RecordBatch, path: &Path, metadata: &[(String, String)]) -> Result<(), StoreError> {
    let kv = metadata
        .iter()
        .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
        .collect();
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).expect("valid zstd level")))
        .set_key_value_metadata(Some(kv))
        .build();
    super::atomic::write(path, |file, tmp| {
        let pq = |cause| StoreError::Parquet {
            path: tmp.display().to_string(),
            cause,
        };
        let mut w = ArrowWriter::try_new(file, batch.schema(), Some(props)).map_err(pq)?;
        w.write(batch).map_err(pq)?;
        w.close().map(|_| ()).map_err(pq)
    })
}
