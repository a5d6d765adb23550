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
        "results directory {dir} is locked by pid {pid} on host {host} (lock file {file}); wait for it to end. Remove the file only once that process is gone (`ps -p {pid}` on {host} prints nothing): while it runs, removing the file lets a second sweep write into the same directory"
    )]
    Held {
        dir: String,
        pid: u32,
        host: String,
        file: String,
    },
    #[error(
        "the lock file {path} was removed or replaced while this process held it: stopping, so that two processes never write into one results directory (rerun once the other is done)"
    )]
    Lost { path: String },
    #[error("{path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    /// The lock path is a symlink, a hard link or not a regular file: writing the holder
    /// into it would write into a file wetfoam does not own.
    #[error("{path} is {what}, not a lock file wetfoam wrote; remove it (it is not followed)")]
    NotALockFile { path: String, what: String },
}

pub struct DirLock {
    path: PathBuf,
    /// Holds the advisory lock (`File::try_lock`) for as long as it is open: the kernel
    /// releases it when the process ends, however it ends, so a lock is never stale and two
    /// processes can never both hold it.
    _file: std::fs::File,
}

/// Who last held a directory's lock, as its lock file names them.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Holder {
    pub pid: u32,
    pub host: String,
    /// Whether that process still runs: known only on its own host (`/proc/<pid>`).
    pub alive: Option<bool>,
}

/// The last holder of `dir`'s lock (None when no sweep has written one). This only reads
/// the file and never takes the lock, so a sweep starting at the same moment is not
/// disturbed; the file outlives its holder, hence `alive`.
pub fn holder(dir: &Path) -> Option<Holder> {
    let text = std::fs::read_to_string(dir.join(LOCK_FILE)).ok()?;
    let mut it = text.split_whitespace();
    let pid: u32 = it.next()?.parse().ok()?;
    let host = it.next().unwrap_or("unknown").to_string();
    let alive = (host == hostname()).then(|| Path::new(&format!("/proc/{pid}")).exists());
    Some(Holder { pid, host, alive })
}

/// The directory's lock file.
pub const LOCK_FILE: &str = ".wetfoam.lock";

/// The lock file of shard `i` of `n`.
pub fn shard_lock_file(i: usize, n: usize) -> String {
    format!(".wetfoam.shard-{i}-of-{n}.lock")
}

/// Whether `name` is a shard's lock file.
pub fn is_shard_lock_file(name: &str) -> bool {
    name.strip_prefix(".wetfoam.shard-")
        .and_then(|r| r.strip_suffix(".lock"))
        .and_then(|r| r.split_once("-of-"))
        .is_some_and(|(i, n)| i.parse::<usize>().is_ok() && n.parse::<usize>().is_ok())
}

pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

impl DirLock {
    /// Take the directory's lock, or say who holds it.
    pub fn acquire(dir: &Path) -> Result<DirLock, LockError> {
        Self::acquire_file(dir, LOCK_FILE)
    }

    /// Take the lock of one shard `i` of `n` of the directory's plan: shards of one plan run
    /// side by side (job-array tasks), but the same shard twice (a requeue race, a task
    /// started by hand) would write the same replicas' temporaries.
    pub fn acquire_shard(dir: &Path, i: usize, n: usize) -> Result<DirLock, LockError> {
        Self::acquire_file(dir, &shard_lock_file(i, n))
    }

    fn acquire_file(dir: &Path, name: &str) -> Result<DirLock, LockError> {
        use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
        let path = dir.join(name);
        let io = |cause| LockError::Io {
            path: path.display().to_string(),
            cause,
        };
        for _ in 0..100 {
            // never through a link: a symlink fails to open (ELOOP), a hard link is refused
            // below, before anything is written
            let mut f = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .custom_flags(libc::O_NOFOLLOW)
                .open(&path)
                .map_err(|cause| match std::fs::symlink_metadata(&path) {
                    Ok(m) if m.file_type().is_symlink() => LockError::NotALockFile {
                        path: path.display().to_string(),
                        what: "a symbolic link".into(),
                    },
                    _ => io(cause),
                })?;
            let m = f.metadata().map_err(io)?;
            if !m.file_type().is_file() || m.nlink() != 1 {
                return Err(LockError::NotALockFile {
                    path: path.display().to_string(),
                    what: if m.file_type().is_file() {
                        format!("a file with {} hard links", m.nlink())
                    } else {
                        "not a regular file".into()
                    },
                });
            }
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

impl DirLock {
    /// Whether the file at the lock's path is still the one this process locked: removing
    /// it by hand while a sweep runs would let a second sweep take a new one.
    pub fn still_held(&self) -> Result<(), LockError> {
        use std::os::unix::fs::MetadataExt;
        let same = std::fs::symlink_metadata(&self.path)
            .ok()
            .zip(self._file.metadata().ok())
            .is_some_and(|(a, b)| a.ino() == b.ino() && a.dev() == b.dev());
        if same {
            Ok(())
        } else {
            Err(LockError::Lost {
                path: self.path.display().to_string(),
            })
        }
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // removed while still held (the file closes after this), so that no one can lock
        // the removed file and believe they hold the directory
        // and only if it is still this process's file: a lock file someone removed and another
        // process then took is that process's
        if self.still_held().is_ok() {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}
