//! `--set key.path=value` on a manifest: applying it, and tracing every later error back to
//! what the user wrote. The effective manifest (the file with the values set) is the one
//! recorded, hashed and parsed, but its text is re-serialised, so its line numbers mean
//! nothing to the user: an error in a value they set names the `--set`, an error elsewhere
//! the line of their file.

use super::manifest::{Manifest, ManifestError, parse, read};
use std::collections::BTreeMap;
use toml::Value;

/// The value of a `--set KEY=VALUE`: TOML, or a bare word read as a string (so that
/// `balance=lbfgs` needs no quotes). `wetfoam sweep`, `plan` and `run` read it alike.
pub fn set_value(raw: &str) -> Value {
    format!("v = {}", raw.trim())
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(raw.trim().to_string()))
}

/// Apply `--set key.path=value` overrides to a manifest's text: the value is read as a TOML
/// value (`500`, `[0, 0.1]`, `"fire"`), or as a string when it is not one (`fire`). Returns
/// the effective manifest, which is what is recorded and hashed.
pub fn apply_sets(file: &str, src: &str, sets: &[String]) -> Result<String, ManifestError> {
    if sets.is_empty() {
        return Ok(src.to_string());
    }
    let err = |message: String| ManifestError {
        file: file.to_string(),
        line: 0,
        message,
    };
    let mut doc: toml::Table = src.parse().map_err(|e: toml::de::Error| {
        err(format!(
            "cannot apply --set to a manifest that does not parse: {}",
            e.message()
        ))
    })?;
    for s in sets {
        let (path, raw) = s
            .split_once('=')
            .ok_or_else(|| err(format!("--set {s:?}: expected KEY.PATH=VALUE, e.g. model.n=500")))?;
        let keys: Vec<&str> = path.trim().split('.').collect();
        if keys.iter().any(|k| k.is_empty()) {
            return Err(err(format!("--set {s:?}: empty key in {path:?}")));
        }
        let value = set_value(raw);
        if keys.len() == 2 && keys[0] == "model" && doc.get("grid").and_then(|g| g.get(keys[1])).is_some() {
            return Err(err(format!(
                "--set {}: `{}` is a grid axis of this manifest, so [model] does not set it; set the axis instead, e.g. --set 'grid.{}=[…]'",
                crate::store::owned::shorten(s, 80),
                keys[1],
                keys[1]
            )));
        }
        let mut table = &mut doc;
        for k in &keys[..keys.len() - 1] {
            let next = table
                .entry(k.to_string())
                .or_insert_with(|| Value::Table(toml::Table::new()));
            table = next
                .as_table_mut()
                .ok_or_else(|| err(format!("--set {s:?}: `{k}` is not a section")))?;
        }
        table.insert(keys[keys.len() - 1].to_string(), value);
    }
    Ok(toml::to_string(&doc).expect("a table serialises"))
}

/// Where a line of the effective manifest came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// This line of the user's file.
    File(usize),
    /// This `--set` argument (shortened for echoing).
    Set(String),
    /// Nowhere the user can look (a section the serialiser made up).
    Unknown,
}

/// The line map between the user's file and the effective manifest.
pub struct Origins {
    effective: Vec<Origin>,
}

/// `(section, key)` of every line: the section is the last header above (the k-th
/// `[[override]]` and its sub-tables are `override#k`), the key what stands before `=`.
fn outline(text: &str) -> Vec<(String, Option<String>)> {
    let mut section = String::new();
    let mut overrides = 0usize;
    text.lines()
        .map(|l| {
            let t = l.trim();
            if let Some(h) = t.strip_prefix("[[").and_then(|h| h.split("]]").next()) {
                if h.trim() == "override" {
                    overrides += 1;
                    section = format!("override#{overrides}");
                } else {
                    section = h.trim().to_string();
                }
                return (section.clone(), None);
            }
            if let Some(h) = t.strip_prefix('[').and_then(|h| h.split(']').next()) {
                let h = h.trim();
                section = if h.starts_with("override.") && overrides > 0 {
                    format!("override#{overrides}")
                } else {
                    h.to_string()
                };
                return (section.clone(), None);
            }
            let key = (!t.starts_with('#'))
                .then(|| t.split_once('='))
                .flatten()
                .map(|(k, _)| k.trim().trim_matches('"').to_string());
            (section.clone(), key)
        })
        .collect()
}

impl Origins {
    pub fn new(src: &str, effective: &str, sets: &[String]) -> Origins {
        let by_path: BTreeMap<String, String> = sets
            .iter()
            .filter_map(|s| {
                let (p, _) = s.split_once('=')?;
                Some((p.trim().to_string(), crate::store::owned::shorten(s, 80)))
            })
            .collect();
        let mut in_file: BTreeMap<(String, Option<String>), usize> = BTreeMap::new();
        for (i, entry) in outline(src).into_iter().enumerate() {
            in_file.entry(entry).or_insert(i + 1);
        }
        let effective = outline(effective)
            .into_iter()
            .map(|(section, key)| {
                if let Some(k) = &key
                    && let Some(s) = by_path.get(&format!("{section}.{k}"))
                {
                    return Origin::Set(s.clone());
                }
                let found = in_file
                    .get(&(section.clone(), key.clone()))
                    .or_else(|| in_file.get(&(section.clone(), None)));
                match found {
                    Some(&l) => Origin::File(l),
                    None => Origin::Unknown,
                }
            })
            .collect();
        Origins { effective }
    }

    /// The origin of a line (1-based) of the effective manifest; 0 has none.
    pub fn of(&self, line: usize) -> Origin {
        line.checked_sub(1)
            .and_then(|i| self.effective.get(i))
            .cloned()
            .unwrap_or(Origin::Unknown)
    }

    /// An error found in the effective manifest, told in the user's terms.
    pub fn relocate(&self, mut e: ManifestError) -> ManifestError {
        match self.of(e.line) {
            Origin::File(l) => e.line = l,
            Origin::Set(s) => {
                e.line = 0;
                e.message = format!("{} (from --set {s})", e.message);
            }
            Origin::Unknown => e.line = 0,
        }
        e
    }
}

/// Read and parse a manifest file, with `--set` overrides (none: the file as it is).
pub fn load_with_sets(path: &std::path::Path, sets: &[String]) -> Result<(Manifest, String), ManifestError> {
    let (file, src) = read(path)?;
    let effective = apply_sets(&file, &src, sets)?;
    if sets.is_empty() {
        return Ok((parse(&file, &effective)?, effective));
    }
    // lines of the effective text mean nothing to the user: map them back
    let origins = Origins::new(&src, &effective, sets);
    let mut m = parse(&file, &effective).map_err(|e| origins.relocate(e))?;
    for (key, line) in m.lines.iter_mut() {
        match origins.of(*line) {
            Origin::File(l) => *line = l,
            Origin::Set(s) => {
                *line = 0;
                m.set_by.insert(key.clone(), s);
            }
            Origin::Unknown => *line = 0,
        }
    }
    for o in &mut m.overrides {
        o.line = match origins.of(o.line) {
            Origin::File(l) => l,
            _ => 0,
        };
    }
    Ok((m, effective))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_of_the_effective_manifest_map_to_the_file_or_to_the_set() {
        let src = "schema_version = 1\n\n[sweep]\nname = \"a\"\nseed = 1\n\n[model]\n# a comment\nn = 100\nt_end = 5.0\n\n[grid]\nphi = [0.9]\nreplicas = 1\n\n[[override]]\nwhere = { phi = 0.9 }\nset = { n = 50 }\n";
        let sets = vec!["model.eps_k=-1".to_string()];
        let eff = apply_sets("f", src, &sets).unwrap();
        let o = Origins::new(src, &eff, &sets);
        let find = |needle: &str| eff.lines().position(|l| l.trim_start().starts_with(needle)).unwrap() + 1;
        assert_eq!(o.of(find("eps_k")), Origin::Set("model.eps_k=-1".into()));
        assert_eq!(o.of(find("t_end")), Origin::File(10));
        assert_eq!(o.of(find("n =")), Origin::File(9));
        assert_eq!(o.of(find("replicas")), Origin::File(14));
        assert_eq!(o.of(find("[[override]]")), Origin::File(16));
        assert_eq!(o.of(0), Origin::Unknown);
    }
}
