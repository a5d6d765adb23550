//! The catalogue of malformed manifests in tests/manifests/bad/: each file's first lines
//! say the error it must produce (`# expect: …`) and the line it must name (`# line: N`).
//! Each must be refused by `plan` with that message, naming the file and line.

mod common;

use std::path::Path;
use std::process::Command;
use wetfoam::sweep::{expand, manifest};

#[test]
fn every_malformed_manifest_gives_its_error() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/manifests/bad");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert!(files.len() >= 15, "catalogue has {} entries", files.len());
    for f in &files {
        let src = std::fs::read_to_string(f).unwrap();
        let header = |key: &str| {
            src.lines()
                .find_map(|l| l.strip_prefix(&format!("# {key}: ")))
                .unwrap_or_else(|| panic!("{}: no `# {key}:` header", f.display()))
                .to_string()
        };
        let (expect, line) = (header("expect"), header("line").parse::<usize>().unwrap());
        let name = f.display().to_string();
        let err = match manifest::parse(&name, &src) {
            Err(e) => e,
            Ok(m) => expand::expand(&m).expect_err(&format!("{name} must be refused")),
        };
        assert!(
            err.message.contains(&expect),
            "{name}: `{}` should contain `{expect}`",
            err.message
        );
        assert_eq!(err.line, line, "{name}: {err}");
        assert!(err.to_string().starts_with(&format!("{name}:{line}: ")), "{err}");
    }
}

#[test]
fn the_binary_refuses_them_and_writes_nothing() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/manifests/bad");
    let scratch = common::scratch("bad");
    let out = scratch.join("out");
    for f in std::fs::read_dir(&dir).unwrap() {
        let f = f.unwrap().path();
        let o = Command::new(env!("CARGO_BIN_EXE_wetfoam"))
            .arg("sweep")
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", f.display());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&f.display().to_string()), "{err}");
        assert!(!out.exists(), "{}: nothing may be written", f.display());
    }
}

#[test]
fn every_shipped_manifest_expands() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut n = 0;
    for f in std::fs::read_dir(&dir).unwrap() {
        let f = f.unwrap().path();
        if f.extension().is_some_and(|x| x == "toml") {
            let (m, _) = manifest::load(&f).unwrap_or_else(|e| panic!("{e}"));
            let plan = expand::expand(&m).unwrap_or_else(|e| panic!("{e}"));
            assert!(!plan.is_empty());
            n += 1;
        }
    }
    assert!(n >= 6, "{n} manifests in sweeps/");
}
