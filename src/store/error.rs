//! The one error of the store: a file that could not be written or read, named.

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error("{path}: parquet: {cause}")]
    Parquet {
        path: String,
        cause: parquet::errors::ParquetError,
    },
    #[error("table {table}: {cause}")]
    Arrow {
        table: String,
        cause: arrow_schema::ArrowError,
    },
}
