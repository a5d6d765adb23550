//! Sweeps: manifests (TOML) that expand into seeded replicas, run in parallel, and land as
//! a directory of Parquet tables. The engine sees only `ModelParams`; the store sees only
//! tables and paths.

pub mod checkpointed;
pub mod exec;
pub mod expand;
pub mod manifest;
pub mod preparations;
pub mod select;
pub mod sets;
pub mod shard;
pub mod slurm;
pub mod watch;
