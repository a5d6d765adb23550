//! The command line: one file per subcommand.

pub mod bench;
pub mod run;
pub mod schema;
