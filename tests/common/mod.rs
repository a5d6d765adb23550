//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test crate uses a subset

use std::path::Path;

/// Every per-replica part file of the long tables, by name, with its bytes (sorted).
pub fn part_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = vec![];
    for sub in ["timeseries", "distributions", "snapshots"] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap() {
            let p = e.unwrap().path();
            out.push((
                format!("{sub}/{}", p.file_name().unwrap().to_string_lossy()),
                std::fs::read(&p).unwrap(),
            ));
        }
    }
    out.sort();
    out
}

/// `wetfoam sweep --quiet EXTRA… MANIFEST --out OUT`.
pub fn sweep_output(manifest: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_wetfoam"))
        .args(["sweep", "--quiet"])
        .args(extra)
        .arg(manifest)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// The same, asserting success.
pub fn sweep_ok(manifest: &Path, out: &Path, extra: &[&str]) {
    let o = sweep_output(manifest, out, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
