//! Atomic file writes: the content goes to `<path>.wetfoam.tmp`, is synced, and is renamed over
//! `path`, so that a reader (or a process killed at any moment) never sees a partial file.
//! A failed write removes its temporary: a full disk leaves nothing behind and the previous
//! file, if any, stands.

use super::error::StoreError;
use std::fs::File;
use std::path::{Path, PathBuf};

/// What ends the name of every temporary file wetfoam writes: the only files it ever
/// deletes without being asked (`Dataset::clean_temporaries`).
pub const TEMPORARY_SUFFIX: &str = ".wetfoam.tmp";

/// The temporary name of `path` (`<path>.wetfoam.tmp`).
pub fn temporary(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(TEMPORARY_SUFFIX);
    PathBuf::from(name)
}

pub fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |cause| StoreError::Io {
        path: path.display().to_string(),
        cause,
    }
}

/// Write `path` atomically; `fill` writes the content into the temporary file (its errors
/// name the temporary, which is the file that failed).
pub fn write(path: &Path, fill: impl FnOnce(&mut File, &Path) -> Result<(), StoreError>) -> Result<(), StoreError> {
    let tmp = temporary(path);
    let written = create_unlinked(&tmp).map_err(io_error(&tmp)).and_then(|mut f| {
        fill(&mut f, &tmp)?;
        f.sync_all().map_err(io_error(&tmp))
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path).map_err(io_error(path))
}

/// Open `tmp` for writing, empty, as a regular file of one link: never through a symlink
/// or into a file that another name shares (a link planted at the temporary's name is
/// removed, not followed). The rename that follows replaces the name `path`, never the file
/// a link there points to.
fn create_unlinked(tmp: &Path) -> std::io::Result<File> {
    use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
    let open = || {
        std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(libc::O_NOFOLLOW)
            .open(tmp)
    };
    let f = match open() {
        Ok(f) => {
            let m = f.metadata()?;
            if m.file_type().is_file() && m.nlink() == 1 {
                f
            } else {
                drop(f);
                std::fs::remove_file(tmp)?;
                open()?
            }
        }
        // ELOOP: a symlink at the temporary's name
        Err(_) if std::fs::symlink_metadata(tmp).is_ok_and(|m| m.file_type().is_symlink()) => {
            std::fs::remove_file(tmp)?;
            open()?
        }
        Err(e) => return Err(e),
    };
    f.set_len(0)?;
    Ok(f)
}

/// Write `bytes` to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    write(path, |f, tmp| {
        std::io::Write::write_all(f, bytes).map_err(io_error(tmp))
    })
}

/// Remove a file if it is there (absent is fine).
pub fn remove_if_present(path: &Path) -> Result<(), StoreError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io_error(path)(e)),
        _ => Ok(()),
    }
}
