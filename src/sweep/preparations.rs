//! The preparation cache of a sweep: each prepared packing is computed once and reused by
//! every replica that shares it (the paired replicas of a κ or ε_K axis).
//!
//! ```text
//! <dir>/preparations/<key>.prep    the packing at t* = 0 and what the preparation did,
//!                                  in the checkpoint file format (checksummed)
//! <dir>/preparations/<key>.lock    held while one process prepares that packing
//! ```
//! The key hashes what the preparation reads and the seed; the file also names the build
//! that wrote it, and one from another build is prepared again (its bits could differ).
//! Writers hold the key's file lock, so shards running at once prepare each packing once;
//! the kernel drops the lock of a killed process, and the atomic write leaves either the
//! whole file or a temporary that nothing reads.

use super::checkpointed::program;
use crate::engine::foam::Foam;
use crate::engine::params::ModelParams;
use crate::engine::prepare::{Preparation, prepare_until};
use crate::store::atomic::io_error as io;
use crate::store::{StoreError, checkpoint};
use std::path::{Path, PathBuf};

pub struct PreparationCache {
    dir: PathBuf,
}

/// A packing from the cache, and whether it was there already.
pub struct Prepared {
    pub foam: Foam,
    pub preparation: Preparation,
    pub reused: bool,
}

/// What a cached packing depends on: the parameters the preparation reads and the seed.
pub fn key(p: &ModelParams) -> String {
    let text = format!("wetfoam-preparation-v1\n{}seed={}\n", p.preparation_toml(), p.seed);
    blake3::hash(text.as_bytes()).to_hex()[..16].to_string()
}

impl PreparationCache {
    pub fn new(results: &Path) -> Result<Self, StoreError> {
        let dir = results.join(crate::store::dataset::PREPARATIONS);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        Ok(PreparationCache { dir })
    }

    pub fn path(&self, p: &ModelParams) -> PathBuf {
        self.dir.join(format!("{}.prep", key(p)))
    }

    /// The packing of `p`, from the cache or prepared now and stored. None when the
    /// preparation fails: the replica then prepares itself and records why it failed.
    /// `discard` hears why an unusable cached file was replaced.
    /// `stopped` is asked while it prepares (a stop leaves nothing in the cache).
    pub fn get(
        &self,
        p: &ModelParams,
        stopped: &dyn Fn() -> bool,
        discard: &mut dyn FnMut(String),
    ) -> Result<Option<Prepared>, StoreError> {
        let k = key(p);
        let lock_path = self.dir.join(format!("{k}.lock"));
        let lock = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io(&lock_path))?;
        // blocks while another thread or process prepares the same packing
        lock.lock().map_err(io(&lock_path))?;
        let path = self.path(p);
        if path.exists() {
            match checkpoint::read::<(Foam, Preparation)>(&path) {
                Ok((h, (foam, preparation))) if h.run_id == k && h.program == program() && foam.len() == p.n => {
                    return Ok(Some(Prepared {
                        foam,
                        preparation,
                        reused: true,
                    }));
                }
                Ok((h, _)) => discard(format!(
                    "{}: written by {} for {}, prepared again",
                    path.display(),
                    h.program,
                    h.run_id
                )),
                Err(e) => discard(format!("{e}; prepared again")),
            }
        }
        let Ok((foam, preparation)) = prepare_until(p, stopped) else {
            return Ok(None);
        };
        let header = checkpoint::Header {
            run_id: k.clone(),
            program: program(),
            spec_hash: k,
            t_star: 0.0,
            bubbles: foam.len() as u64,
            written_unix: checkpoint::unix_now(),
        };
        checkpoint::write(&path, &header, &(&foam, &preparation))?;
        Ok(Some(Prepared {
            foam,
            preparation,
            reused: false,
        }))
    }
}
