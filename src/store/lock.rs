//! An exclusive lock on a results directory for local orchestrators: a lock file created
//! with `create_new` that holds the owner's pid and host. A lock left by a dead process on
//! this host is taken over; any other held lock is an error naming its holder.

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
}

pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

impl DirLock {
    pub fn acquire(dir: &Path) -> Result<DirLock, LockError> {
        let path = dir.join(".wetfoam.lock");
        let io = |cause| LockError::Io {
            path: path.display().to_string(),
            cause,
        };
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    writeln!(f, "{} {}", std::process::id(), hostname()).map_err(io)?;
                    return Ok(DirLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    let mut it = text.split_whitespace();
                    let pid: u32 = it.next().and_then(|p| p.parse().ok()).unwrap_or(0);
                    let host = it.next().unwrap_or("unknown").to_string();
                    if host == hostname() && !alive(pid) {
                        // stale: its owner is gone
                        std::fs::remove_file(&path).map_err(io)?;
                        continue;
                    }
                    return Err(LockError::Held {
                        dir: dir.display().to_string(),
                        pid,
                        host,
                        file: path.display().to_string(),
                    });
                }
                Err(e) => return Err(io(e)),
            }
        }
        Err(LockError::Io {
            path: path.display().to_string(),
            cause: std::io::Error::other("could not take over a stale lock"),
        })
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
