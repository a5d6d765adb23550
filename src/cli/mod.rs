//! The command line: one file per subcommand.

pub mod bench;
pub mod check;
pub mod fit;
pub mod merge;
pub mod moduli;
pub mod plan;
pub mod run;
pub mod schema;
pub mod slurm;
pub mod status;
pub mod sweep;
