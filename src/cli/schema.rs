//! `wetfoam schema`: print (or write) the published description of every table.

use crate::Exit;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SchemaArgs {
    /// Write one Markdown file per table into this directory instead of printing.
    #[arg(long)]
    pub write: Option<PathBuf>,
}

pub fn main(a: SchemaArgs) -> Result<Exit> {
    let pages = wetfoam::store::tables::schema_pages();
    match a.write {
        Some(dir) => {
            // only into an empty folder or one of schema pages wetfoam wrote (its ledger)
            let mut ledger =
                wetfoam::store::owned::Ledger::claim(&dir, "schema", &[], &[]).map_err(anyhow::Error::msg)?;
            for (name, text) in pages {
                ledger
                    .write(&format!("{name}.md"), text.as_bytes())
                    .map_err(anyhow::Error::msg)?;
            }
        }
        None => {
            for (_, text) in pages {
                wetfoam::outln!("{text}");
            }
        }
    }
    Ok(Exit::Success)
}
