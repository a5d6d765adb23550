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
            std::fs::create_dir_all(&dir)?;
            for (name, text) in pages {
                std::fs::write(dir.join(format!("{name}.md")), text)?;
            }
        }
        None => {
            for (_, text) in pages {
                println!("{text}");
            }
        }
    }
    Ok(Exit::Success)
}
