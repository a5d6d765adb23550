// Records the git commit of the build (provenance for the `runs` table), when known, and
// the engine's fingerprint: what a checkpoint or cached preparation must share with the
// build that resumes it for the result to stay bit-identical.
use std::hash::{DefaultHasher, Hasher};
use std::path::Path;

/// Every file under `dir`, in name order, with its path and contents.
fn hash_tree(dir: &Path, h: &mut DefaultHasher) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut paths: Vec<_> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            hash_tree(&p, h);
        } else if let Ok(bytes) = std::fs::read(&p) {
            h.write(p.to_string_lossy().as_bytes());
            h.write(&bytes);
        }
    }
}

/// The engine's source, the serialized form of its state, the locked crate versions and
/// the compiler with its target and settings: a commit that changes none of them (docs,
/// the command line, fits, the report) keeps every checkpoint resumable, and a build with
/// uncommitted engine changes does not pass for the commit it started from.
fn engine_fingerprint() -> String {
    let mut h = DefaultHasher::new();
    hash_tree(Path::new("src/engine"), &mut h);
    for f in ["src/store/checkpoint.rs", "Cargo.lock"] {
        h.write(f.as_bytes());
        h.write(&std::fs::read(f).unwrap_or_default());
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(rustc)
        .arg("-vV")
        .output()
        .map(|o| o.stdout)
        .unwrap_or_default();
    h.write(&version);
    for key in [
        "TARGET",
        "PROFILE",
        "OPT_LEVEL",
        "DEBUG",
        "CARGO_CFG_TARGET_FEATURE",
        "CARGO_ENCODED_RUSTFLAGS",
    ] {
        h.write(key.as_bytes());
        h.write(std::env::var(key).unwrap_or_default().as_bytes());
    }
    format!("{:016x}", h.finish())
}

fn main() {
    let engine = engine_fingerprint();
    println!("cargo:rustc-env=WETFOAM_ENGINE={engine}");
    for watched in ["src/engine", "src/store/checkpoint.rs", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={watched}");
    }
    println!("cargo:rerun-if-env-changed=RUSTFLAGS");
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=WETFOAM_GIT_COMMIT={commit}");
    // whether the code had uncommitted changes when built (the paths watched below: a
    // change to docs does not rebuild, so it does not count)
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no", "--"])
        .args(CODE)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| !o.stdout.is_empty());
    println!(
        "cargo:rustc-env=WETFOAM_GIT_DIRTY={}",
        dirty.map_or("", |d| if d { "true" } else { "false" })
    );
    // `wetfoam --version`: the package version with the commit it was built from
    let short = if commit.len() >= 12 { &commit[..12] } else { "unknown" };
    let mark = if dirty == Some(true) {
        ", with uncommitted changes"
    } else {
        ""
    };
    println!(
        "cargo:rustc-env=WETFOAM_VERSION={} (commit {short}{mark}; engine {engine})",
        std::env::var("CARGO_PKG_VERSION").unwrap_or_default()
    );
    // the commit: HEAD and the branch refs, never .git/index, which `git status` (above, and
    // in every shell prompt) rewrites, so that watching it rebuilt the crate after any git
    // command, and a fresh clone compiled twice
    // (only paths that exist: cargo reruns a build script for ever on a missing one, and a
    // clone may have no packed-refs, a tarball no .git at all)
    for watched in CODE.iter().chain(&[".git/HEAD", ".git/refs/heads", ".git/packed-refs"]) {
        if Path::new(watched).exists() {
            println!("cargo:rerun-if-changed={watched}");
        }
    }
}

/// The paths whose uncommitted changes mark a build as dirty.
const CODE: &[&str] = &["src", "build.rs", "Cargo.toml", "Cargo.lock"];
