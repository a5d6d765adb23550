//! Store: engine output as Parquet tables (results-schema/ describes them). Knows the schema,
//! not the physics.

pub mod atomic;
pub mod checkpoint;
pub mod dataset;
pub mod error;
pub mod fits;
pub mod lock;
pub mod owned;
pub mod parquet;
pub mod results;
pub mod table;
pub mod tables;

pub use error::StoreError;
pub use parquet::write_table;
pub use tables::SCHEMA_VERSION;
