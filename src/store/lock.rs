//! An exclusive lock on a results directory for local orchestrators (`sweep`, `merge`): an
//! advisory file lock on `.wetfoam.lock`, which names the holder's pid and host. The kernel
//! releases it when its process ends, so a crashed sweep leaves nothing to take over, and
//! taking it is atomic: of two processes at once, one gets it and the other an error naming
//! the holder.

use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error(
        "results directory {dir} is locked by pid {pid} on host {host} (lock file {file}); wait for it or remove the file if that process is gone"
    )]
    Held {
        dir: String,
        pid: u32,
        host: String,
        file: String,
    },
    #[error("{path}: {cause}")]
    Io { path: String, cause: std::io::Error },
}

pub struct DirLock {
    path: PathBuf,
    /// Holds the advisory lock (`File::try_lock`) for as long as it is open: the kernel
    /// releases it when the process ends, however it ends, so a lock is never stale and two
    /// processes can never both hold it.
    _file: std::fs::File,
}

pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

impl DirLock {
    /// Take the directory's lock, or say who holds it.
    pub fn acquire(dir: &Path) -> Result<DirLock, LockError> {
        use std::os::unix::fs::MetadataExt;
        let path = dir.join(".wetfoam.lock");
        let io = |cause| LockError::Io {
            path: path.display().to_string(),
            cause,
        };
        for _ in 0..100 {
            let mut f = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io)?;
            match f.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    let mut it = text.split_whitespace();
                    let pid: u32 = it.next().and_then(|p| p.parse().ok()).unwrap_or(0);
                    let host = it.next().unwrap_or("unknown").to_string();
                    return Err(LockError::Held {
                        dir: dir.display().to_string(),
                        pid,
                        host,
                        file: path.display().to_string(),
                    });
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
            }
            // the holder that released it may have removed the file meanwhile: a lock on a
            // removed file locks nothing, so take the one now at the path
            let same = std::fs::metadata(&path)
                .ok()
                .zip(f.metadata().ok())
                .is_some_and(|(a, b)| a.ino() == b.ino() && a.dev() == b.dev());
            if !same {
                continue;
            }
            f.set_len(0).map_err(io)?;
            writeln!(f, "{} {}", std::process::id(), hostname()).map_err(io)?;
            return Ok(DirLock { path, _file: f });
        }
        Err(LockError::Io {
            path: path.display().to_string(),
            cause: std::io::Error::other("the lock file kept being replaced"),
        })
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // removed while still held (the file closes after this), so that no one can lock
        // the removed file and believe they hold the directory
        let _ = std::fs::remove_file(&self.path);
    }
}
