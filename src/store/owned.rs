//! Folders and files wetfoam writes outside a sweep's part folders (the report, the schema
//! pages, Slurm scripts, a reference): wetfoam replaces only what it wrote itself.
//!
//! A folder wetfoam writes into carries a ledger, `.wetfoam-written`: its first line names
//! the layout (`report`, `schema`, `slurm`), then one line `<blake3> <file>` per file
//! written. The folder may take the layout's files only when it is absent or empty, or
//! when its ledger names the same layout and every file in it is listed with its current
//! content: a file the user added or edited there is never replaced, and a folder of
//! another layout (a sweep's table folder, the results directory itself) is never written
//! into. Writes are atomic (`atomic::write_bytes`), so a link in the folder is replaced,
//! never followed.

use super::atomic::{TEMPORARY_SUFFIX, write_bytes};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The ledger's name in a folder wetfoam writes.
pub const LEDGER: &str = ".wetfoam-written";

/// A folder claimed for one layout.
#[derive(Debug)]
pub struct Ledger {
    dir: PathBuf,
    layout: &'static str,
    files: BTreeMap<String, String>,
}

fn hash(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

/// The first `n` characters of `s`, for echoing input into a message.
pub fn shorten(s: &str, n: usize) -> String {
    match s.char_indices().nth(n) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

impl Ledger {
    /// Claim `dir` for `layout`, or say why it may not take it. `legacy` lists file names
    /// that a folder without a ledger may hold when it lies where wetfoam itself puts this
    /// layout (a results directory's `report/` written before ledgers existed). Files whose
    /// names end with one of `alongside` belong to others who share the folder by design
    /// (Slurm's job logs beside the scripts) and are left alone.
    pub fn claim(dir: &Path, layout: &'static str, legacy: &[&str], alongside: &[&str]) -> Result<Ledger, String> {
        let mut l = Ledger {
            dir: dir.to_path_buf(),
            layout,
            files: BTreeMap::new(),
        };
        let Ok(rd) = std::fs::read_dir(dir) else {
            if dir.exists() {
                return Err(format!("{} exists and is not a folder", dir.display()));
            }
            return Ok(l);
        };
        let names: Vec<String> = rd
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.ends_with(TEMPORARY_SUFFIX) && !alongside.iter().any(|s| n.ends_with(s)))
            .collect();
        let ledger = dir.join(LEDGER);
        let has_ledger = names.iter().any(|n| n == LEDGER);
        if has_ledger {
            let text = read_capped(&ledger)?;
            let mut lines = text.lines();
            let head = lines.next().unwrap_or_default();
            if head != format!("wetfoam {layout}") {
                return Err(format!(
                    "{} holds wetfoam's {} (its {LEDGER}), not a {layout}",
                    dir.display(),
                    shorten(head.trim_start_matches("wetfoam "), 40)
                ));
            }
            for line in lines {
                let (h, f) = line
                    .split_once(' ')
                    .ok_or_else(|| format!("{}: a damaged line `{}`", ledger.display(), shorten(line, 60)))?;
                l.files.insert(f.to_string(), h.to_string());
            }
        }
        for n in names.iter().filter(|n| *n != LEDGER) {
            let listed = l.files.contains_key(n) || (!has_ledger && legacy.contains(&n.as_str()));
            if !listed {
                return Err(format!(
                    "{} holds `{}`, which wetfoam did not write there; choose another folder or move that file",
                    dir.display(),
                    shorten(n, 80)
                ));
            }
        }
        if !has_ledger {
            // legacy files are wetfoam's own by their place and name: taken over as they are
            for n in names.iter() {
                let bytes = std::fs::read(dir.join(n)).map_err(|e| format!("{}: {e}", dir.join(n).display()))?;
                l.files.insert(n.clone(), hash(&bytes));
            }
        }
        Ok(l)
    }

    /// Write `name` into the claimed folder, replacing an earlier version only if it is
    /// unchanged since wetfoam wrote it; the ledger is rewritten after every file.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), String> {
        let path = self.dir.join(name);
        if let Some(h) = self.files.get(name) {
            match std::fs::symlink_metadata(&path) {
                Ok(m) if m.file_type().is_symlink() || !m.is_file() => {
                    return Err(format!(
                        "{} is not a file wetfoam wrote (a link or a folder); move it",
                        path.display()
                    ));
                }
                Ok(_) => {
                    let now = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
                    if hash(&now) != *h {
                        return Err(format!(
                            "{} was edited since wetfoam wrote it; move it to keep it, and run again",
                            path.display()
                        ));
                    }
                }
                Err(_) => {}
            }
        }
        std::fs::create_dir_all(&self.dir).map_err(|e| format!("{}: {e}", self.dir.display()))?;
        write_bytes(&path, bytes).map_err(|e| e.to_string())?;
        self.files.insert(name.to_string(), hash(bytes));
        let mut text = format!("wetfoam {}\n", self.layout);
        for (f, h) in &self.files {
            text.push_str(&format!("{h} {f}\n"));
        }
        write_bytes(&self.dir.join(LEDGER), text.as_bytes()).map_err(|e| e.to_string())
    }
}

/// The largest text file wetfoam reads as input (a manifest, a reference, a preamble, a
/// ledger): far above any real one, far below what would exhaust memory.
pub const TEXT_CAP: u64 = 16 << 20;

/// Read a text file of at most `TEXT_CAP` bytes (`/dev/zero` or a mistaken path to a data
/// file is refused, not read to the end).
pub fn read_capped(path: &Path) -> Result<String, String> {
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut buf = vec![];
    f.take(TEXT_CAP + 1)
        .read_to_end(&mut buf)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if buf.len() as u64 > TEXT_CAP {
        return Err(format!(
            "{}: larger than {} MiB, not a file wetfoam reads",
            path.display(),
            TEXT_CAP >> 20
        ));
    }
    String::from_utf8(buf).map_err(|_| format!("{}: not UTF-8 text", path.display()))
}

/// Whether `path` may be replaced by a file of wetfoam's: absent, or a regular file of one
/// link whose text `is_ours` recognises (a single output file such as a stored reference).
pub fn may_replace(path: &Path, is_ours: impl Fn(&str) -> bool) -> Result<(), String> {
    use std::os::unix::fs::MetadataExt;
    let Ok(m) = std::fs::symlink_metadata(path) else {
        return Ok(());
    };
    if !m.is_file() || m.nlink() != 1 {
        return Err(format!(
            "{} is a link or not a regular file; wetfoam replaces only files it wrote",
            path.display()
        ));
    }
    let text = read_capped(path)?;
    if is_ours(&text) {
        Ok(())
    } else {
        Err(format!(
            "{} exists and is not a file wetfoam wrote; choose another path or move it",
            path.display()
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_is_claimed_only_when_empty_or_its_own() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("rep");
        let mut l = Ledger::claim(&d, "report", &[], &[]).unwrap();
        l.write("index.html", b"one").unwrap();
        // its own folder again: the file is replaced
        let mut l = Ledger::claim(&d, "report", &[], &[]).unwrap();
        l.write("index.html", b"two").unwrap();
        assert_eq!(std::fs::read(d.join("index.html")).unwrap(), b"two");
        // another layout may not take it
        assert!(
            Ledger::claim(&d, "schema", &[], &[])
                .unwrap_err()
                .contains("not a schema")
        );
        // an edited file is kept
        std::fs::write(d.join("index.html"), b"mine").unwrap();
        let mut l = Ledger::claim(&d, "report", &[], &[]).unwrap();
        assert!(l.write("index.html", b"three").unwrap_err().contains("edited"));
        assert_eq!(std::fs::read(d.join("index.html")).unwrap(), b"mine");
        // a file wetfoam did not write refuses the folder
        std::fs::write(d.join("notes.txt"), b"x").unwrap();
        assert!(Ledger::claim(&d, "report", &[], &[]).unwrap_err().contains("notes.txt"));
    }

    #[test]
    fn a_foreign_folder_without_ledger_is_refused_unless_legacy() {
        let t = tempfile::tempdir().unwrap();
        std::fs::write(t.path().join("index.html"), b"user's page").unwrap();
        assert!(Ledger::claim(t.path(), "report", &[], &[]).is_err());
        assert!(Ledger::claim(t.path(), "report", &["index.html"], &[]).is_ok());
    }

    #[test]
    fn capped_reads_refuse_huge_and_binary_input() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("big");
        std::fs::write(&p, vec![b'a'; (TEXT_CAP + 1) as usize]).unwrap();
        assert!(read_capped(&p).unwrap_err().contains("larger than"));
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert!(read_capped(&p).unwrap_err().contains("UTF-8"));
        assert_eq!(shorten("abcdef", 3), "abc…");
    }
}
